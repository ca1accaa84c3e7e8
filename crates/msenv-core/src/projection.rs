//! Disk projections of the sphere: the one place where their pixels become
//! directions, and back, with each pixel's exact solid angle.
//!
//! Every projection here draws one or two *disks* (lens circles) in an
//! image. A disk has a centre `(cx, cy)` and a radius `R` in pixels (pixel
//! (x, y) spans `[x, x+1] × [y, y+1]`, its centre is `(x+½, y+½)`), a camera
//! frame (`right`, `up`, `axis` = the direction at the disk's centre) and a
//! *radial law* `θ(ρ)`: the point at normalised offset `(a, b) = ρ (cos ψ, sin ψ)`
//! from the centre, `a = (px − cx)/R` to the right and `b = (cy − py)/R` up,
//! looks in the direction
//!
//! ```text
//! ω = sin θ(ρ) cos ψ · right + sin θ(ρ) sin ψ · up + cos θ(ρ) · axis
//! ```
//!
//! | projection     | θ(ρ)                | axis            | covers                     |
//! |----------------|---------------------|-----------------|----------------------------|
//! | `angular`      | `π ρ` (Debevec)     | view (def. −Z)  | the whole sphere, ρ ≤ 1    |
//! | `mirrorball`   | `2 asin ρ`          | −view           | `θ ≤ fov/2` (rim cut)      |
//! | `fisheye`      | `ρ · fov/2` (r = fθ)| view            | `θ ≤ fov/2`, ρ ≤ 1         |
//! | `dual-fisheye` | two equidistant disks back to back, left half looks along view, right half along −view |
//!
//! The view direction `view` (default −Z, the lat-long centre of DESIGN §2)
//! is where the camera looks; `right = view × up_ref`, `up = right × view`
//! with `up_ref = +Y`, or `±Z` (the sign of `view.y`) when the view is vertical.
//! The default frame is right = +X, up = +Y, so an angular map or a fisheye
//! frame, like the lat-long centre, shows the world unmirrored.
//!
//! **Mirror ball.** An orthographic camera looking along `view` sees the
//! ball's normal `n = a·right + b·up + √(1−ρ²)·(−view)`; the reflected ray
//! `view − 2(view·n) n` makes the angle `θ = 2 asin ρ` with `−view`: the ball's
//! centre shows what is behind the camera, its rim (ρ → 1) the direction the
//! camera looks, hidden by the ball itself. There `dθ/dρ = 2/√(1−ρ²)` blows up:
//! one pixel of error in the ball's radius or centre moves the rim's
//! directions by tens of degrees, and the ball's grazing reflection there is
//! dim (Fresnel), blurred and shows the camera and its stand. So the rim is
//! cut: only `θ ≤ fov/2` is read, default fov = 320°, which leaves out the
//! 20° cone around `view` (ρ > sin 80° = 0.985; 2π(1 − cos 20°) = 0.379 sr,
//! 3.0 % of the sphere). Those directions hold zero radiance.
//!
//! **Dual fisheye.** The left half of the frame is the front lens (axis
//! `view`), the right half the back lens (axis `−view`, its right `−right`: a
//! lens turned half a turn about `up`), each equidistant with its own fov.
//! When `fov_front/2 + fov_back/2 > 180°` both see the band of directions
//! `cos(fov_f/2) ≤ z ≤ −cos(fov_b/2)`, `z = ω·view`; there the front lens's
//! weight is `S(t)`, `t = (z − cos(fov_f/2)) / (−cos(fov_b/2) − cos(fov_f/2))`,
//! `S(t) = 3t² − 2t³`, and the back lens's `1 − S(t)`: the two weights sum to 1
//! at every direction and fall smoothly (C¹) to 0 at each lens's edge.
//!
//! **Solid angles, exactly.** A pixel's weight in the exact reference is
//! `ΔΩ = ∫_pixel w(ω) dω`. For a radially symmetric law with weight `w(z)`,
//! `z = cos θ`, the plane density is `g(ρ) = w · sin θ θ'(ρ) / ρ` and
//! `∫_{disk ρ} g dA = 2π q(ρ)`, `q(ρ) = ∫_{cos θ(ρ)}^1 w(z) dz`
//! (`= 1 − cos θ` where `w = 1`). The field `F = q(ρ)/ρ² · (a, b)` has
//! `div F = g`, so by the divergence theorem
//!
//! ```text
//! ΔΩ = ∮_∂pixel q(ρ)/ρ² (a db − b da)
//! ```
//!
//! a sum of four edge integrals, each shared by two pixels. Along a straight
//! edge `a db − b da` is constant and `q(ρ)/ρ²` is analytic in the edge's
//! parameter between the radii where `w` or the disk's edge has a kink; the
//! edges are split there. Inside the disk each piece is integrated by
//! 8-point Gauss-Legendre (exact for polynomials of degree 15; 4 points on
//! short pieces of full weight, `ℓ θ' < 0.02`, where both agree; the tests
//! find it within 3e-16 sr per pixel of the same rule on 64 pieces per edge,
//! i.e. at rounding, and the sums within 1e-12 of the closed forms); outside, `q` is the
//! constant `q(ρ_max)` and the integral is `q(ρ_max) · Δψ`, the angle the piece
//! subtends. Pixels wholly outside the disk have ΔΩ = 0 and are not counted;
//! the sum over a disk inside its image is the closed form `2π q(ρ_max)`
//! (4π for angular, `2π(1 − cos(fov/2))` for a fisheye). Note the mirror ball
//! is an equal-area map: `q = 2ρ²`, `ΔΩ = 4 · area / R²`.

use crate::image::Image;
use glam::DVec3;
use std::f64::consts::PI;

/// Which disk projection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Debevec's light-probe angular map: ρ = θ/π, the whole sphere.
    Angular,
    /// A chrome ball photographed orthographically, rim cut.
    MirrorBall,
    /// One equidistant lens (r = f θ).
    Fisheye,
    /// Two equidistant lenses back to back, side by side in one frame.
    DualFisheye,
}

impl Kind {
    pub const ALL: [Kind; 4] = [Kind::Angular, Kind::MirrorBall, Kind::Fisheye, Kind::DualFisheye];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Angular => "angular",
            Kind::MirrorBall => "mirrorball",
            Kind::Fisheye => "fisheye",
            Kind::DualFisheye => "dual-fisheye",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Kind::ALL.into_iter().find(|k| k.name() == s)
    }

    /// Lens circles in the image.
    pub fn disks(self) -> usize {
        if self == Kind::DualFisheye { 2 } else { 1 }
    }

    /// The field of view used when none is given, degrees: a fisheye's
    /// 180°, a 360° camera's 190° per lens, the mirror ball's rim cut (320°:
    /// the 20° cone behind the ball left out).
    pub fn default_fov_deg(self) -> f64 {
        match self {
            Kind::Angular => 360.0,
            Kind::MirrorBall => 320.0,
            Kind::Fisheye => 180.0,
            Kind::DualFisheye => 190.0,
        }
    }
}

/// A projection's parameters as a user gives them; empty / `None` = default.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LensParams {
    /// Field of view in degrees: one value for every disk, or one per disk
    /// (dual: front, back). Not for angular maps (always 360°).
    pub fov_deg: Vec<f64>,
    /// Disk centres in pixels, one per disk (default: the image's centre; for
    /// dual, the centres of its halves).
    pub center: Vec<[f64; 2]>,
    /// Disk radii in pixels (ρ = 1), one for all or one per disk (default:
    /// half the shorter side of the image, or of its half for dual).
    pub radius: Vec<f64>,
    /// Where the camera looks (default −Z).
    pub view: Option<DVec3>,
}

impl LensParams {
    pub fn is_empty(&self) -> bool {
        *self == LensParams::default()
    }
}

/// A projection's parameters that cannot work, said in words.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectionError(pub String);

impl std::fmt::Display for ProjectionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ProjectionError {}

/// Angle θ from a disk's axis as a function of the normalised radius ρ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RadialLaw {
    /// `θ = π ρ`.
    Angular,
    /// `θ = 2 asin ρ`.
    MirrorBall,
    /// `θ = k ρ`, `k` = half the field of view (radians).
    Equidistant(f64),
}

impl RadialLaw {
    #[inline]
    pub fn theta(self, rho: f64) -> f64 {
        match self {
            RadialLaw::Angular => PI * rho,
            RadialLaw::MirrorBall => 2.0 * rho.min(1.0).asin(),
            RadialLaw::Equidistant(k) => k * rho,
        }
    }

    /// The inverse of [`theta`](Self::theta) on its range.
    #[inline]
    pub fn rho(self, theta: f64) -> f64 {
        match self {
            RadialLaw::Angular => theta / PI,
            RadialLaw::MirrorBall => (0.5 * theta).sin(),
            RadialLaw::Equidistant(k) => theta / k,
        }
    }

    /// `sin(θ(ρ)/2) / ρ`, continuous at ρ = 0 (where it is θ'(0)/2).
    #[inline]
    fn half_sin_over_rho(self, rho: f64) -> f64 {
        let slope = match self {
            RadialLaw::Angular => PI,
            RadialLaw::MirrorBall => return 1.0, // sin(asin ρ)/ρ
            RadialLaw::Equidistant(k) => k,
        };
        let x = 0.5 * slope * rho;
        if x.abs() < 1e-8 { 0.5 * slope } else { x.sin() / rho }
    }

    /// θ'(ρ) (the mirror ball's grows without bound at its rim; capped).
    pub fn dtheta(self, rho: f64) -> f64 {
        match self {
            RadialLaw::Angular => PI,
            RadialLaw::MirrorBall => 2.0 / (1.0 - rho * rho).max(1e-12).sqrt(),
            RadialLaw::Equidistant(k) => k,
        }
    }

    /// θ'(0): radians per unit ρ at the disk's centre.
    pub fn slope_at_centre(self) -> f64 {
        match self {
            RadialLaw::Angular => PI,
            RadialLaw::MirrorBall => 2.0,
            RadialLaw::Equidistant(k) => k,
        }
    }
}

/// One lens circle of an image (see the module text).
#[derive(Clone, Debug, PartialEq)]
pub struct Disk {
    pub law: RadialLaw,
    /// Centre in pixels.
    pub center: [f64; 2],
    /// Pixels per unit ρ.
    pub radius: f64,
    pub right: DVec3,
    pub up: DVec3,
    /// The direction at the disk's centre.
    pub axis: DVec3,
    /// Directions with `θ ≤ theta_max` are read from this disk.
    pub theta_max: f64,
    /// The blend: the weight is 1 for `z = cos θ ≥ z_full`, falls as `S` to 0
    /// at `z_edge = cos theta_max`. `z_full == z_edge`: no blend.
    pub z_full: f64,
    /// The image columns `[x0, x1)` that belong to this disk.
    pub columns: (usize, usize),
}

/// `S(t) = 3t² − 2t³` and `P(t) = ∫₀ᵗ S = t³ − t⁴/2`.
#[inline]
fn smoothstep(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

impl Disk {
    #[inline]
    fn z_edge(&self) -> f64 {
        self.theta_max.cos()
    }

    /// ρ where the disk stops covering.
    pub fn rho_max(&self) -> f64 {
        self.law.rho(self.theta_max)
    }

    /// This disk's weight for a direction at `z = ω·axis`.
    #[inline]
    pub fn weight(&self, z: f64) -> f64 {
        let ze = self.z_edge();
        if z >= self.z_full {
            1.0
        } else if z < ze {
            0.0
        } else {
            smoothstep((z - ze) / (self.z_full - ze))
        }
    }

    /// `q(ρ) = ∫_{cos θ(ρ)}^1 w(z) dz`, closed form; constant beyond ρ_max.
    fn q_over_rho2(&self, rho: f64) -> f64 {
        let rho = rho.min(self.rho_max());
        let z = self.law.theta(rho).cos();
        if z >= self.z_full {
            // 1 − cos θ = 2 sin²(θ/2), divided by ρ² without cancellation.
            let s = self.law.half_sin_over_rho(rho);
            2.0 * s * s
        } else {
            let ze = self.z_edge();
            let d = self.z_full - ze;
            let t = ((z - ze) / d).clamp(0.0, 1.0);
            let p = |t: f64| t * t * t * (1.0 - 0.5 * t);
            ((1.0 - self.z_full) + d * (0.5 - p(t))) / (rho * rho)
        }
    }

    /// The disk's total weighted solid angle, `2π q(ρ_max)` (all of it, as if
    /// the image held the whole disk).
    pub fn cap_solid_angle(&self) -> f64 {
        let r = self.rho_max();
        2.0 * PI * self.q_over_rho2(r) * r * r
    }

    /// Normalised plane offset (a right, b up) of a pixel position.
    #[inline]
    fn ab(&self, px: f64, py: f64) -> (f64, f64) {
        ((px - self.center[0]) / self.radius, (self.center[1] - py) / self.radius)
    }

    /// The direction at pixel position (px, py), with ρ clamped to the
    /// covered disk (a rim pixel whose centre lies outside looks along the
    /// rim); `None` when ρ is past the covered disk by more than `slack`.
    pub fn dir_at(&self, px: f64, py: f64, slack: f64) -> Option<DVec3> {
        let (a, b) = self.ab(px, py);
        let rho = (a * a + b * b).sqrt();
        let rmax = self.rho_max();
        if rho > rmax + slack {
            return None;
        }
        let theta = self.law.theta(rho.min(rmax));
        let (st, ct) = theta.sin_cos();
        let (c, s) = if rho > 0.0 { (a / rho, b / rho) } else { (1.0, 0.0) };
        Some(st * c * self.right + st * s * self.up + ct * self.axis)
    }

    /// The pixel position (pixel centres at +½) of direction `d` (need not be
    /// unit), `None` where the disk does not cover it. At θ = π (an angular
    /// map's back pole, a whole circle of the image) it answers ψ = 0.
    pub fn pixel_of(&self, d: DVec3) -> Option<[f64; 2]> {
        let (x, y, z) = (d.dot(self.right), d.dot(self.up), d.dot(self.axis));
        let s = (x * x + y * y).sqrt();
        let theta = s.atan2(z);
        if theta > self.theta_max {
            return None;
        }
        let rho = self.law.rho(theta);
        let (c, sn) = if s > 0.0 { (x / s, y / s) } else { (1.0, 0.0) };
        Some([self.center[0] + self.radius * rho * c, self.center[1] - self.radius * rho * sn])
    }

    /// Weighted solid angle per square pixel at pixel position (px, py):
    /// `w · sin θ θ'(ρ) / (ρ R²)`; zero outside the covered disk.
    pub fn density(&self, px: f64, py: f64) -> f64 {
        let (a, b) = self.ab(px, py);
        let rho = a.hypot(b);
        if rho > self.rho_max() {
            return 0.0;
        }
        let theta = self.law.theta(rho);
        let j = if rho < 1e-12 { self.law.slope_at_centre().powi(2) } else { theta.sin() * self.law.dtheta(rho) / rho };
        self.weight(theta.cos()) * j / (self.radius * self.radius)
    }

    /// The larger of a pixel's radial and tangential angular extents at
    /// (px, py), radians.
    pub fn pixel_angle(&self, px: f64, py: f64) -> f64 {
        let (a, b) = self.ab(px, py);
        let rho = a.hypot(b).min(self.rho_max());
        let tangential = if rho < 1e-12 { self.law.slope_at_centre() } else { self.law.theta(rho).sin() / rho };
        self.law.dtheta(rho).max(tangential) / self.radius
    }

    /// Radii (normalised) where the edge integrand has a kink.
    fn breaks(&self) -> [f64; 2] {
        let rmax = self.rho_max();
        let rfull = if self.z_full > self.z_edge() { self.law.rho(self.z_full.clamp(-1.0, 1.0).acos()) } else { rmax };
        [rfull, rmax]
    }

    /// `∫ q(ρ)/ρ² (a db − b da)` along the segment p0 → p1 (normalised plane
    /// coordinates, any consistent orientation).
    fn edge(&self, p0: [f64; 2], p1: [f64; 2]) -> f64 {
        let d = [p1[0] - p0[0], p1[1] - p0[1]];
        let cross = p0[0] * d[1] - p0[1] * d[0];
        if cross == 0.0 {
            return 0.0; // a radial segment: no flux
        }
        let (aa, bb, cc) = (d[0] * d[0] + d[1] * d[1], p0[0] * d[0] + p0[1] * d[1], p0[0] * p0[0] + p0[1] * p0[1]);
        let mut ts = [0.0f64; 6];
        let mut n = 0;
        ts[n] = 0.0;
        n += 1;
        for r in self.breaks() {
            let disc = bb * bb - aa * (cc - r * r);
            if disc > 0.0 {
                let sq = disc.sqrt();
                for t in [(-bb - sq) / aa, (-bb + sq) / aa] {
                    if t > 0.0 && t < 1.0 {
                        ts[n] = t;
                        n += 1;
                    }
                }
            }
        }
        ts[n] = 1.0;
        n += 1;
        let ts = &mut ts[..n];
        ts.sort_by(f64::total_cmp);
        let at = |t: f64| [p0[0] + t * d[0], p0[1] + t * d[1]];
        let rmax = self.rho_max();
        let mut sum = 0.0;
        for w in ts.windows(2) {
            let (ta, tb) = (w[0], w[1]);
            if tb <= ta {
                continue;
            }
            let m = at(0.5 * (ta + tb));
            if (m[0] * m[0] + m[1] * m[1]).sqrt() >= rmax {
                // q is constant: q(ρmax)/ρ² (a db − b da) = q(ρmax) dψ.
                let (pa, pb) = (at(ta), at(tb));
                let dpsi = (pa[0] * pb[1] - pa[1] * pb[0]).atan2(pa[0] * pb[0] + pa[1] * pb[1]);
                sum += self.q_over_rho2(rmax) * rmax * rmax * dpsi;
            } else {
                let (half, mid) = (0.5 * (tb - ta), 0.5 * (ta + tb));
                // A short piece where the weight is 1 (the integrand varies on
                // the scale 1/θ'): 4 points are as exact as 8 — their error,
                // ~(ℓθ'/2)⁸/8!, is below 1e-20 when ℓθ' < 0.02.
                let (pa, pb) = (at(ta), at(tb));
                let r_end = pa[0].hypot(pa[1]).max(pb[0].hypot(pb[1])).min(rmax);
                let len = (tb - ta) * aa.sqrt();
                let short = r_end <= self.breaks()[0] && len * self.law.dtheta(r_end) < 0.02;
                let rule: &[(f64, f64)] = if short { &GL4 } else { &GL8 };
                let mut acc = 0.0;
                for &(x, wt) in rule {
                    let p = at(mid + half * x);
                    acc += wt * self.q_over_rho2((p[0] * p[0] + p[1] * p[1]).sqrt());
                }
                sum += cross * half * acc;
            }
        }
        sum
    }

    /// Exact weighted solid angle of every pixel of this disk's columns,
    /// row-major over `columns × 0..height` (see the module text).
    fn solid_angles(&self, height: usize) -> Vec<f64> {
        let (x0, x1) = self.columns;
        let w = x1 - x0;
        let p = |x: usize, y: usize| {
            let (a, b) = self.ab(x as f64, y as f64);
            // (X, Y) = (a, −b): image axes, where the traversal below is positive.
            [a, -b]
        };
        let rmax = self.rho_max();
        // Edges: horizontal h[j][i] = (x0+i, j) → (x0+i+1, j); vertical v[j][i] = (x0+i, j) → (x0+i, j+1).
        use rayon::prelude::*;
        let hz: Vec<f64> = (0..=height)
            .into_par_iter()
            .map(|j| (0..w).map(|i| self.edge(p(x0 + i, j), p(x0 + i + 1, j))).collect::<Vec<_>>())
            .collect::<Vec<_>>()
            .concat();
        let vt: Vec<f64> = (0..height)
            .into_par_iter()
            .map(|j| (0..=w).map(|i| self.edge(p(x0 + i, j), p(x0 + i, j + 1))).collect::<Vec<_>>())
            .collect::<Vec<_>>()
            .concat();
        let mut out = vec![0.0; w * height];
        for j in 0..height {
            for i in 0..w {
                // Nearest point of the pixel to the centre: wholly outside → 0.
                let (cx, cy) = (self.center[0], self.center[1]);
                let nx = cx.clamp((x0 + i) as f64, (x0 + i + 1) as f64) - cx;
                let ny = cy.clamp(j as f64, (j + 1) as f64) - cy;
                if (nx * nx + ny * ny).sqrt() / self.radius >= rmax {
                    continue;
                }
                let s = hz[j * w + i] + vt[j * (w + 1) + i + 1] - hz[(j + 1) * w + i] - vt[j * (w + 1) + i];
                out[j * w + i] = s.max(0.0);
            }
        }
        out
    }
}

/// 4-point Gauss-Legendre nodes and weights on [−1, 1].
const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// 8-point Gauss-Legendre nodes and weights on [−1, 1].
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_2, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_2, 0.101_228_536_290_376_26),
];

/// The camera frame (right, up) of a view direction (see the module text).
pub fn view_frame(view: DVec3) -> (DVec3, DVec3, DVec3) {
    let v = view.normalize();
    let up_ref = if v.cross(DVec3::Y).length() < 1e-9 { DVec3::Z * v.y.signum() } else { DVec3::Y };
    let right = v.cross(up_ref).normalize();
    let up = right.cross(v);
    (right, up, v)
}

/// A projection laid over a W×H image: its disks, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Mapping {
    pub kind: Kind,
    pub width: usize,
    pub height: usize,
    pub disks: Vec<Disk>,
}

fn fov_radians(kind: Kind, deg: f64) -> Result<f64, ProjectionError> {
    if !(deg.is_finite() && deg > 0.0 && deg <= 360.0) {
        return Err(ProjectionError(format!(
            "--fov {deg}: a {} field of view is in degrees, above 0 and at most 360",
            kind.name()
        )));
    }
    Ok(deg.to_radians())
}

impl Mapping {
    /// The projection `kind` over a `width × height` image with the given
    /// parameters (defaults where empty); an error names what cannot work.
    pub fn new(kind: Kind, lens: &LensParams, width: usize, height: usize) -> Result<Self, ProjectionError> {
        let n = kind.disks();
        let err = |m: String| Err(ProjectionError(m));
        if width == 0 || height == 0 || (n == 2 && width < 2) {
            return err(format!("a {width}×{height} image is too small for a {} projection", kind.name()));
        }
        let per_disk = |what: &str, len: usize, allow_one: bool| -> Result<(), ProjectionError> {
            if len == 0 || len == n || (allow_one && len == 1) {
                Ok(())
            } else {
                Err(ProjectionError(format!(
                    "{what}: {len} values given; {} takes {}",
                    kind.name(),
                    if n == 1 { "one".to_string() } else { "one for both lenses or two (front, back)".to_string() }
                )))
            }
        };
        per_disk("--fov", lens.fov_deg.len(), true)?;
        per_disk("--lens-radius", lens.radius.len(), true)?;
        if !lens.center.is_empty() && lens.center.len() != n {
            return err(format!(
                "--lens-center: {} points given; {} takes {}",
                lens.center.len(),
                kind.name(),
                if n == 1 { "one (X,Y)" } else { "two (X1,Y1,X2,Y2: front, back)" }
            ));
        }
        if kind == Kind::Angular && !lens.fov_deg.is_empty() {
            return err("--fov does not apply to an angular map: it covers the whole sphere (ρ = θ/π)".into());
        }
        let view = lens.view.unwrap_or(DVec3::NEG_Z);
        if !(view.is_finite() && view.length() > 0.0) {
            return err(format!("--view-dir {view}: must be finite and non-zero"));
        }
        let (right, up, v) = view_frame(view);
        let fov = |i: usize| -> Result<f64, ProjectionError> {
            let deg = match lens.fov_deg.len() {
                0 => kind.default_fov_deg(),
                1 => lens.fov_deg[0],
                _ => lens.fov_deg[i],
            };
            fov_radians(kind, deg)
        };
        let half_w = if n == 2 { width / 2 } else { width };
        let columns = |i: usize| if n == 2 { if i == 0 { (0, half_w) } else { (half_w, width) } } else { (0, width) };
        let mut disks = vec![];
        for i in 0..n {
            let (c0, c1) = columns(i);
            let center = lens.center.get(i).copied().unwrap_or([(c0 + c1) as f64 / 2.0, height as f64 / 2.0]);
            if !(center[0].is_finite() && center[1].is_finite())
                || center[0] < 0.0
                || center[1] < 0.0
                || center[0] > width as f64
                || center[1] > height as f64
            {
                return err(format!(
                    "--lens-center {},{}: outside the {width}×{height} image (pixels from its top-left corner)",
                    center[0], center[1]
                ));
            }
            let radius = match lens.radius.len() {
                0 => ((c1 - c0).min(height)) as f64 / 2.0,
                1 => lens.radius[0],
                _ => lens.radius[i],
            };
            if !(radius.is_finite() && radius > 0.0) {
                return err(format!("--lens-radius {radius}: a disk's radius is in pixels, above 0"));
            }
            let (law, theta_max, right, up, axis) = match kind {
                Kind::Angular => (RadialLaw::Angular, PI, right, up, v),
                Kind::MirrorBall => (RadialLaw::MirrorBall, 0.5 * fov(0)?, right, up, -v),
                Kind::Fisheye => {
                    let h = 0.5 * fov(0)?;
                    (RadialLaw::Equidistant(h), h, right, up, v)
                }
                Kind::DualFisheye => {
                    let h = 0.5 * fov(i)?;
                    if i == 0 { (RadialLaw::Equidistant(h), h, right, up, v) } else { (RadialLaw::Equidistant(h), h, -right, up, -v) }
                }
            };
            disks.push(Disk { law, center, radius, right, up, axis, theta_max, z_full: theta_max.cos(), columns: (c0, c1) });
        }
        if n == 2 {
            // The overlap band, in each lens's own z: full weight where the
            // other lens no longer sees.
            let (zf, zb) = (disks[0].theta_max.cos(), disks[1].theta_max.cos());
            if -zb > zf {
                disks[0].z_full = -zb;
                disks[1].z_full = -zf;
            }
        }
        Ok(Mapping { kind, width, height, disks })
    }

    /// The disk pixel column `x` belongs to.
    #[inline]
    pub fn disk_of(&self, x: usize) -> &Disk {
        if self.disks.len() == 2 && x >= self.disks[1].columns.0 { &self.disks[1] } else { &self.disks[0] }
    }

    /// Centre direction of pixel (x, y), clamped to its disk's covered part
    /// (the direction the exact reference gives it); `None` for a pixel
    /// wholly outside (its solid angle is zero).
    pub fn texel_dir(&self, x: usize, y: usize) -> Option<DVec3> {
        let d = self.disk_of(x);
        d.dir_at(x as f64 + 0.5, y as f64 + 0.5, std::f64::consts::FRAC_1_SQRT_2 / d.radius)
    }

    /// The exact weighted solid angle of every pixel, row-major; zero
    /// outside the disks. The sum is [`covered_solid_angle`](Self::covered_solid_angle)
    /// when the disks lie inside their parts of the image.
    pub fn solid_angles(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.width * self.height];
        for d in &self.disks {
            let (x0, x1) = d.columns;
            let part = d.solid_angles(self.height);
            for y in 0..self.height {
                out[y * self.width + x0..y * self.width + x1].copy_from_slice(&part[y * (x1 - x0)..(y + 1) * (x1 - x0)]);
            }
        }
        out
    }

    /// Closed form of the covered solid angle if every disk lies wholly in
    /// its part of the image: `Σ 2π q(ρ_max)` — the blend weights of two
    /// lenses sum to 1, so their overlap counts once.
    pub fn covered_solid_angle(&self) -> f64 {
        self.disks.iter().map(|d| d.cap_solid_angle()).sum()
    }

    /// The weights and pixel positions of direction `d` in each disk that
    /// sees it (at most two; weights sum to 1 where covered).
    pub fn pixels_of(&self, d: DVec3) -> impl Iterator<Item = (&Disk, f64, [f64; 2])> {
        let d = d.normalize();
        self.disks.iter().filter_map(move |k| {
            let w = k.weight(d.dot(k.axis));
            if w <= 0.0 { None } else { k.pixel_of(d).map(|p| (k, w, p)) }
        })
    }

    /// A lat-long size that keeps the finest detail this mapping holds: the
    /// lat-long's 2π/W radians per texel no coarser than the disks' centre
    /// pixels, θ'(0)/R.
    pub fn latlong_size(&self) -> (usize, usize) {
        let step = self.disks.iter().map(|d| d.law.slope_at_centre() / d.radius).fold(f64::INFINITY, f64::min);
        let h = ((PI / step).ceil() as usize).clamp(2, 16384);
        (2 * h, h)
    }
}

/// An image in a disk projection with its exact solid angles: what an
/// `Environment` (module `env`) holds for such an input.
#[derive(Clone, Debug)]
pub struct Projected {
    image: Image,
    mapping: Mapping,
    solid_angle: Vec<f64>,
}

impl Projected {
    /// `image` read through `mapping` (its size must match).
    pub fn new(image: Image, mapping: Mapping) -> Result<Self, ProjectionError> {
        if (image.width, image.height) != (mapping.width, mapping.height) {
            return Err(ProjectionError(format!(
                "the image is {}×{} but the projection was laid over {}×{}",
                image.width, image.height, mapping.width, mapping.height
            )));
        }
        let solid_angle = mapping.solid_angles();
        Ok(Self { image, mapping, solid_angle })
    }

    pub fn image(&self) -> &Image {
        &self.image
    }

    pub fn mapping(&self) -> &Mapping {
        &self.mapping
    }

    /// Replaces NaN, ±Inf and negatives by 0 (the geometry is untouched);
    /// returns the count of such pixels.
    pub fn sanitize(&mut self) -> usize {
        self.image.sanitize()
    }

    /// The exact weighted solid angle of pixel (x, y) (zero outside the disks).
    #[inline]
    pub fn solid_angle(&self, x: usize, y: usize) -> f64 {
        self.solid_angle[y * self.image.width + x]
    }

    /// Σ ΔΩ over the pixels: the part of 4π this image covers.
    pub fn covered_solid_angle(&self) -> f64 {
        self.solid_angle.iter().sum()
    }

    /// Calls `f(ω, ΔΩ, L)` for every pixel with ΔΩ > 0.
    pub fn for_each_texel(&self, mut f: impl FnMut(DVec3, f64, [f32; 3])) {
        let w = self.image.width;
        for (i, (&da, &l)) in self.solid_angle.iter().zip(&self.image.data).enumerate() {
            if da > 0.0
                && let Some(d) = self.mapping.texel_dir(i % w, i / w)
            {
                f(d, da, l);
            }
        }
    }

    /// Bilinear radiance in direction `d` from the covered pixels of each
    /// disk that sees it, blended by the disks' weights; zero where no disk sees.
    pub fn sample(&self, d: DVec3) -> [f32; 3] {
        let mut out = [0.0f64; 3];
        for (disk, w, p) in self.mapping.pixels_of(d) {
            let v = self.bilinear(disk, p);
            for c in 0..3 {
                out[c] += w * v[c];
            }
        }
        out.map(|v| v as f32)
    }

    fn bilinear(&self, disk: &Disk, p: [f64; 2]) -> [f64; 3] {
        let (x, y) = (p[0] - 0.5, p[1] - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (mut acc, mut wsum) = ([0.0f64; 3], 0.0);
        for (dx, dy, w) in [(0, 0, (1.0 - fx) * (1.0 - fy)), (1, 0, fx * (1.0 - fy)), (0, 1, (1.0 - fx) * fy), (1, 1, fx * fy)] {
            let (xi, yi) = (x0 as i64 + dx, y0 as i64 + dy);
            if xi < disk.columns.0 as i64 || xi >= disk.columns.1 as i64 || yi < 0 || yi >= self.image.height as i64 || w <= 0.0 {
                continue;
            }
            let (xi, yi) = (xi as usize, yi as usize);
            if self.solid_angle(xi, yi) <= 0.0 {
                continue;
            }
            let l = self.image.get(xi, yi);
            for c in 0..3 {
                acc[c] += w * l[c] as f64;
            }
            wsum += w;
        }
        if wsum > 0.0 { acc.map(|v| v / wsum) } else { [0.0; 3] }
    }

    /// Nearest-pixel radiance: the pixel under `d` in the disk with the
    /// largest weight; zero where no disk sees.
    pub fn radiance_nearest(&self, d: DVec3) -> [f32; 3] {
        let best = self.mapping.pixels_of(d).max_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((disk, _, p)) => {
                let x = (p[0].floor().max(disk.columns.0 as f64) as usize).min(disk.columns.1 - 1);
                let y = (p[1].floor().max(0.0) as usize).min(self.image.height - 1);
                self.image.get(x, y)
            }
            None => [0.0; 3],
        }
    }

    /// A lat-long resampling ([`Mapping::latlong_size`]) by [`sample`](Self::sample).
    pub fn to_latlong(&self) -> Image {
        use rayon::prelude::*;
        let (w, h) = self.mapping.latlong_size();
        let mut out = Image::new(w, h);
        out.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                *px = self.sample(crate::dir::latlong_texel_dir(x, y, w, h));
            }
        });
        out
    }
}

/// Bilinear sample of a lat-long image in direction `d` (wrapping in
/// azimuth, clamped in latitude): convex weights, so the value is within
/// `K · δ` of a K-Lipschitz field, δ the distance to the farthest tap.
pub fn sample_latlong_bilinear(im: &Image, d: DVec3) -> [f32; 3] {
    let (u, v) = crate::dir::latlong_uv(d);
    let x = u * im.width as f64 - 0.5;
    let y = (v * im.height as f64 - 0.5).clamp(0.0, (im.height - 1) as f64);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (w, h) = (im.width as i64, im.height as i64);
    let tap = |xi: i64, yi: i64| im.data[(yi.min(h - 1) * w + xi.rem_euclid(w)) as usize];
    let (xi, yi) = (x0 as i64, y0 as i64);
    let mut out = [0.0f32; 3];
    for (dx, dy, wt) in [(0, 0, (1.0 - fx) * (1.0 - fy)), (1, 0, fx * (1.0 - fy)), (0, 1, (1.0 - fx) * fy), (1, 1, fx * fy)] {
        let t = tap(xi + dx, yi + dy);
        for c in 0..3 {
            out[c] += wt as f32 * t[c];
        }
    }
    out
}

/// A lat-long panorama drawn in a disk projection: each covered pixel takes
/// the mean of bilinear samples on an n×n grid over its footprint, weighted
/// by each sample's solid angle (and blend weight) — the pixel's average
/// radiance, so a source much finer than the pixel (a sun) keeps its energy
/// — with n chosen so the samples are as fine as the lat-long's texels
/// (1 … 8). Pixels outside the disks are black. What `msenv project`
/// writes, and how the tests make inputs.
pub fn from_latlong(ll: &Image, mapping: &Mapping) -> Image {
    use rayon::prelude::*;
    let sa = mapping.solid_angles();
    let w = mapping.width;
    let step = PI / ll.height as f64;
    let mut out = Image::new(w, mapping.height);
    out.data.par_iter_mut().enumerate().for_each(|(i, px)| {
        let (x, y) = (i % w, i / w);
        let Some(centre) = (sa[i] > 0.0).then(|| mapping.texel_dir(x, y)).flatten() else { return };
        let disk = mapping.disk_of(x);
        let n = ((disk.pixel_angle(x as f64 + 0.5, y as f64 + 0.5) / step).ceil() as usize).clamp(1, 8);
        let (mut acc, mut wsum) = ([0.0f64; 3], 0.0);
        if n > 1 {
            for k in 0..n * n {
                let (sx, sy) = (x as f64 + ((k % n) as f64 + 0.5) / n as f64, y as f64 + ((k / n) as f64 + 0.5) / n as f64);
                let g = disk.density(sx, sy);
                if g > 0.0
                    && let Some(d) = disk.dir_at(sx, sy, 0.0)
                {
                    let v = sample_latlong_bilinear(ll, d);
                    for c in 0..3 {
                        acc[c] += g * v[c] as f64;
                    }
                    wsum += g;
                }
            }
        }
        *px = if wsum > 0.0 { acc.map(|v| (v / wsum) as f32) } else { sample_latlong_bilinear(ll, centre) };
    });
    out
}

/// The image of a radiance function `L(ω)` in a projection (covered pixels
/// at their centre direction, the rest black).
pub fn from_fn(mapping: &Mapping, f: impl Fn(DVec3) -> [f32; 3] + Sync) -> Image {
    use rayon::prelude::*;
    let sa = mapping.solid_angles();
    let w = mapping.width;
    let mut out = Image::new(w, mapping.height);
    out.data.par_iter_mut().enumerate().for_each(|(i, px)| {
        if sa[i] > 0.0
            && let Some(d) = mapping.texel_dir(i % w, i / w)
        {
            *px = f(d);
        }
    });
    out
}

/// Whether a square image looks like a disk projection: everything
/// outside the inscribed circle (with a margin of 2 % of the radius plus a
/// pixel, for lens blur and JPEG ringing) is black — no channel above 2 % of
/// the disk's mean — while the disk is not. What auto-detection reads as an
/// angular map.
pub fn corners_are_black(im: &Image) -> bool {
    let n = im.width;
    if n != im.height || n < 8 {
        return false;
    }
    let (c, r) = (n as f64 / 2.0, n as f64 / 2.0);
    let (mut inside, mut count) = (0.0f64, 0usize);
    let mut corner_max = 0.0f32;
    for y in 0..n {
        for x in 0..n {
            // Nearest and farthest points of the pixel from the centre.
            let near = |p: usize| (c.clamp(p as f64, p as f64 + 1.0) - c).abs();
            let far = |p: usize| (p as f64 - c).abs().max((p as f64 + 1.0 - c).abs());
            let v = im.get(x, y);
            let m = v[0].max(v[1]).max(v[2]);
            if near(x).hypot(near(y)) > 1.02 * r + 1.0 {
                corner_max = corner_max.max(m);
            } else if far(x).hypot(far(y)) < r {
                inside += m as f64;
                count += 1;
            }
        }
    }
    let mean = inside / count.max(1) as f64;
    mean > 0.0 && (corner_max as f64) <= 0.02 * mean
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(kind: Kind, lens: &LensParams, w: usize, h: usize) -> Mapping {
        Mapping::new(kind, lens, w, h).unwrap()
    }

    fn fov(v: &[f64]) -> LensParams {
        LensParams { fov_deg: v.to_vec(), ..Default::default() }
    }

    fn angle(a: DVec3, b: DVec3) -> f64 {
        a.normalize().cross(b.normalize()).length().atan2(a.normalize().dot(b.normalize()))
    }

    /// Directions on a Fibonacci sphere (no two alike, poles included).
    fn sphere(n: usize) -> Vec<DVec3> {
        let mut v: Vec<DVec3> = (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let phi = i as f64 * PI * (3.0 - 5f64.sqrt());
                DVec3::new(r * phi.cos(), z, r * phi.sin())
            })
            .collect();
        v.extend([DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z]);
        v
    }

    fn all_mappings() -> Vec<(String, Mapping)> {
        let tilted = LensParams { view: Some(DVec3::new(0.3, -0.4, -0.8)), ..Default::default() };
        vec![
            ("angular".into(), map(Kind::Angular, &LensParams::default(), 64, 64)),
            ("angular tilted".into(), map(Kind::Angular, &tilted, 65, 65)),
            ("mirrorball".into(), map(Kind::MirrorBall, &LensParams::default(), 64, 64)),
            ("mirrorball 360".into(), map(Kind::MirrorBall, &fov(&[360.0]), 64, 64)),
            ("mirrorball looking down".into(), map(Kind::MirrorBall, &LensParams { view: Some(DVec3::NEG_Y), ..Default::default() }, 48, 48)),
            ("fisheye 180".into(), map(Kind::Fisheye, &LensParams::default(), 64, 48)),
            ("fisheye 220 tilted".into(), map(Kind::Fisheye, &LensParams { fov_deg: vec![220.0], ..tilted.clone() }, 50, 50)),
            ("fisheye 90 off-centre".into(), map(Kind::Fisheye, &LensParams { fov_deg: vec![90.0], center: vec![[30.0, 20.0]], radius: vec![15.0], view: None }, 64, 48)),
            ("dual 190".into(), map(Kind::DualFisheye, &LensParams::default(), 128, 64)),
            ("dual 200,185".into(), map(Kind::DualFisheye, &fov(&[200.0, 185.0]), 96, 48)),
            ("dual 170 (gap)".into(), map(Kind::DualFisheye, &fov(&[170.0]), 96, 48)),
            ("dual 180 (touching)".into(), map(Kind::DualFisheye, &fov(&[180.0]), 96, 48)),
            // Fine enough that the 4-point rule does most edges.
            ("angular 512".into(), map(Kind::Angular, &LensParams::default(), 512, 512)),
            ("dual 200,185 at 1024".into(), map(Kind::DualFisheye, &fov(&[200.0, 185.0]), 1024, 512)),
        ]
    }

    #[test]
    fn default_frame_is_the_latlong_centre() {
        let (r, u, v) = view_frame(DVec3::NEG_Z);
        assert_eq!((r, u, v), (DVec3::X, DVec3::Y, DVec3::NEG_Z));
        // Vertical views get a frame too, continuous with tilting the camera.
        for v in [DVec3::Y, DVec3::NEG_Y] {
            let (r, u, f) = view_frame(v);
            assert!((r.length() - 1.0).abs() < 1e-15 && r.dot(u).abs() < 1e-15 && r.dot(f).abs() < 1e-15);
            let near = view_frame(DVec3::new(0.0, v.y, -1e-7)).1;
            assert!(angle(near, u) < 1e-6, "{v}: {near} vs {u}");
        }
        // The angular map: centre −Z, right +X, top +Y, rim +Z.
        let m = map(Kind::Angular, &LensParams::default(), 100, 100);
        let d = &m.disks[0];
        assert!(angle(d.dir_at(50.0, 50.0, 0.0).unwrap(), DVec3::NEG_Z) < 1e-15);
        assert!(angle(d.dir_at(75.0, 50.0, 0.0).unwrap(), DVec3::X) < 1e-15);
        assert!(angle(d.dir_at(50.0, 25.0, 0.0).unwrap(), DVec3::Y) < 1e-15);
        assert!(angle(d.dir_at(100.0, 50.0, 0.0).unwrap(), DVec3::Z) < 1e-15);
        // The mirror ball: centre shows behind the camera (+Z), the right edge +X.
        let m = map(Kind::MirrorBall, &fov(&[360.0]), 100, 100);
        let d = &m.disks[0];
        assert!(angle(d.dir_at(50.0, 50.0, 0.0).unwrap(), DVec3::Z) < 1e-15);
        let r = std::f64::consts::FRAC_1_SQRT_2 * 50.0; // ρ = 1/√2: the reflection is at 90°
        assert!(angle(d.dir_at(50.0 + r, 50.0, 0.0).unwrap(), DVec3::X) < 1e-14);
        assert!(angle(d.dir_at(50.0, 50.0 - r, 0.0).unwrap(), DVec3::Y) < 1e-14);
        // The reflection law itself: R = v − 2(v·n)n for n on the ball.
        for (a, b) in [(0.3, 0.1), (-0.5, 0.7), (0.9, -0.2)] {
            let n = DVec3::new(a, b, (1.0f64 - a * a - b * b).sqrt());
            let v = DVec3::NEG_Z;
            let r = v - 2.0 * v.dot(n) * n;
            let got = d.dir_at(50.0 + 50.0 * a, 50.0 - 50.0 * b, 0.0).unwrap();
            assert!(angle(got, r) < 1e-14, "{a},{b}");
        }
        // Dual fisheye: the left disk looks along −Z, the right along +Z with +X on its left.
        let m = map(Kind::DualFisheye, &LensParams::default(), 200, 100);
        assert!(angle(m.disks[0].dir_at(50.0, 50.0, 0.0).unwrap(), DVec3::NEG_Z) < 1e-15);
        assert!(angle(m.disks[1].dir_at(150.0, 50.0, 0.0).unwrap(), DVec3::Z) < 1e-15);
        let left_of_back = m.disks[1].dir_at(100.0, 50.0, 0.0).unwrap();
        assert!(left_of_back.x > 0.99, "{left_of_back}");
    }

    #[test]
    fn round_trips_direction_pixel_direction_at_poles_rims_and_seams() {
        for (name, m) in all_mappings() {
            let mut worst: f64 = 0.0;
            let mut dirs = sphere(4000);
            for d in &m.disks {
                // Axis, back pole, the rim and the seam band's edges, around the circle.
                dirs.push(d.axis);
                dirs.push(-d.axis);
                for k in 0..16 {
                    let psi = 2.0 * PI * k as f64 / 16.0;
                    let ring = |t: f64| t.sin() * (psi.cos() * d.right + psi.sin() * d.up) + t.cos() * d.axis;
                    for t in [d.theta_max, d.theta_max - 1e-9, d.z_full.clamp(-1.0, 1.0).acos(), 0.5 * PI, 1e-9] {
                        dirs.push(ring(t));
                    }
                }
            }
            for w in dirs {
                let mut seen = 0.0;
                for (disk, wt, p) in m.pixels_of(w) {
                    seen += wt;
                    let back = disk.dir_at(p[0], p[1], 1e-9).unwrap();
                    // The back pole of a full-sphere disk is a whole circle: any ψ is right.
                    worst = worst.max(angle(back, w));
                }
                // Weights: 1 where covered (both lenses in the band), 0 elsewhere.
                // (Exactly on a disk's edge, rounding may say either.)
                if m.disks.iter().any(|d| (angle(w, d.axis) - d.theta_max).abs() < 1e-9) {
                    continue;
                }
                let covered = m.disks.iter().any(|d| angle(w, d.axis) <= d.theta_max);
                let want = if covered { 1.0 } else { 0.0 };
                assert!((seen - want).abs() < 1e-12, "{name}: weights sum {seen} at {w}");
            }
            assert!(worst < 1e-7, "{name}: round trip off by {worst:e} rad");
            // Pixel → direction → pixel for every covered pixel centre.
            let mut worst_px: f64 = 0.0;
            for y in 0..m.height {
                for x in 0..m.width {
                    let d = m.disk_of(x);
                    if let Some(w) = d.dir_at(x as f64 + 0.5, y as f64 + 0.5, 0.0) {
                        let p = d.pixel_of(w).unwrap();
                        let rho = ((p[0] - d.center[0]).hypot(p[1] - d.center[1])) / d.radius;
                        if d.law.theta(rho) < PI - 1e-6 {
                            worst_px = worst_px.max((p[0] - x as f64 - 0.5).hypot(p[1] - y as f64 - 0.5));
                        }
                    }
                }
            }
            assert!(worst_px < 1e-9, "{name}: pixel round trip off by {worst_px:e} px");
        }
    }

    #[test]
    fn solid_angles_sum_to_the_closed_form_of_the_covered_part() {
        let cap = |deg: f64| 2.0 * PI * (1.0 - (deg.to_radians() / 2.0).cos());
        let want = [
            4.0 * PI,
            4.0 * PI,
            cap(320.0),
            4.0 * PI,
            cap(320.0),
            cap(180.0),
            cap(220.0),
            cap(90.0),
            4.0 * PI,
            4.0 * PI,
            2.0 * cap(170.0),
            4.0 * PI,
            4.0 * PI,
            4.0 * PI,
        ];
        for ((name, m), want) in all_mappings().into_iter().zip(want) {
            let sa = m.solid_angles();
            let sum: f64 = sa.iter().sum();
            assert!((m.covered_solid_angle() - want).abs() < 1e-13 * want, "{name}: closed form {} vs {want}", m.covered_solid_angle());
            assert!((sum - want).abs() < 1e-12 * want, "{name}: Σ ΔΩ = {sum} vs {want}, off by {:e}", (sum - want) / want);
            assert!(sa.iter().all(|&v| v >= 0.0));
            // Zero exactly for pixels wholly outside: the corners of a square angular map.
            if m.kind == Kind::Angular && name == "angular" {
                assert_eq!(sa[0], 0.0);
                assert_eq!(sa[m.width - 1], 0.0);
            }
        }
        // The rim cut's size, as the docs state it: 20° cone, 0.379 sr, 3.0 %.
        let cut = 4.0 * PI - cap(320.0);
        assert!((cut - 0.3789).abs() < 1e-4 && (cut / (4.0 * PI) - 0.0302).abs() < 1e-4, "{cut}");
    }

    /// Reference for one pixel: the same edge integrals with each edge cut
    /// into 64 pieces (GL8 on each), and for pixels wholly inside the disk
    /// the plane density g(ρ) integrated by 2-D Gauss-Legendre on 8×8 cells.
    #[test]
    fn pixel_solid_angles_match_finer_quadratures() {
        for (name, m) in all_mappings() {
            let sa = m.solid_angles();
            let mut worst_edge: f64 = 0.0;
            let mut worst_abs: f64 = 0.0;
            let mut worst_area: f64 = 0.0;
            for y in (0..m.height).step_by((m.height / 48).max(3)) {
                for x in (0..m.width).step_by((m.width / 48).max(2)) {
                    let d = m.disk_of(x);
                    let p = |x: f64, y: f64| [(x - d.center[0]) / d.radius, (y - d.center[1]) / d.radius];
                    let corners = [p(x as f64, y as f64), p(x as f64 + 1.0, y as f64), p(x as f64 + 1.0, y as f64 + 1.0), p(x as f64, y as f64 + 1.0)];
                    let mut fine = 0.0;
                    for k in 0..4 {
                        let (a, b) = (corners[k], corners[(k + 1) % 4]);
                        for s in 0..64 {
                            let at = |t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                            fine += d.edge(at(s as f64 / 64.0), at((s + 1) as f64 / 64.0));
                        }
                    }
                    let got = sa[y * m.width + x];
                    if got == 0.0 {
                        assert!(fine.abs() < 1e-15, "{name} ({x},{y}): zero but {fine:e}");
                        continue;
                    }
                    // Relative, except for slivers at the rim, where the four
                    // edges (each ~ q Δψ ~ 1/R) cancel to ΔΩ ≪ 1/R²: there the
                    // absolute rounding, ~1e-16 sr, is what is left.
                    let diff = (got - fine.max(0.0)).abs();
                    worst_abs = worst_abs.max(diff);
                    if diff > 1e-15 {
                        worst_edge = worst_edge.max(diff / got);
                    }
                    // Wholly inside, no blend: ∫∫ (1/ρ) sin θ θ'(ρ) dA directly.
                    let far = corners.iter().map(|c| c[0].hypot(c[1])).fold(0.0, f64::max);
                    let rf = d.breaks()[0];
                    if far < rf.min(d.rho_max()) && !(d.law == RadialLaw::MirrorBall && far > 0.999) {
                        let g = |a: f64, b: f64| {
                            let r = a.hypot(b);
                            let h = 1e-6;
                            let dth = (d.law.theta(r + h) - d.law.theta((r - h).max(0.0))) / (r + h - (r - h).max(0.0));
                            if r < 1e-9 { d.law.slope_at_centre().powi(2) } else { d.law.theta(r).sin() * dth / r }
                        };
                        let mut area = 0.0;
                        let n = 8;
                        let (ax, ay) = (corners[0][0], corners[0][1]);
                        let cell = 1.0 / d.radius / n as f64;
                        for i in 0..n {
                            for j in 0..n {
                                for (u, wu) in GL8 {
                                    for (v, wv) in GL8 {
                                        let a = ax + cell * (i as f64 + 0.5 + 0.5 * u);
                                        let b = ay + cell * (j as f64 + 0.5 + 0.5 * v);
                                        area += wu * wv * 0.25 * cell * cell * g(a, b);
                                    }
                                }
                            }
                        }
                        worst_area = worst_area.max((got - area).abs() / got);
                    }
                }
            }
            println!("{name}: GL8 vs 64×GL8 edges: worst relative {worst_edge:.1e}, worst absolute {worst_abs:.1e} sr; 2-D check {worst_area:.1e}");
            assert!(worst_edge < 1e-12, "{name}: edge quadrature differs by {worst_edge:e}");
            // The 2-D check carries the finite difference's ~1e-9 error in θ'.
            assert!(worst_area < 1e-7, "{name}: area quadrature differs by {worst_area:e}");
        }
        // The mirror ball is equal-area: ΔΩ = 4 / R² for a pixel inside.
        let m = map(Kind::MirrorBall, &fov(&[360.0]), 64, 64);
        let sa = m.solid_angles();
        let want = 4.0 / (32.0 * 32.0);
        assert!((sa[32 * 64 + 32] - want).abs() < 1e-15 && (sa[10 * 64 + 30] - want).abs() < 1e-15);
    }

    #[test]
    fn bad_parameters_are_errors_that_say_why() {
        let e = |k: Kind, l: LensParams, w: usize, h: usize| Mapping::new(k, &l, w, h).unwrap_err().0;
        assert!(e(Kind::Angular, fov(&[180.0]), 64, 64).contains("does not apply"));
        for bad in [0.0, -10.0, 361.0, f64::NAN] {
            assert!(e(Kind::Fisheye, fov(&[bad]), 64, 64).contains("at most 360"), "{bad}");
        }
        assert!(e(Kind::Fisheye, fov(&[180.0, 190.0]), 64, 64).contains("takes one"));
        assert!(e(Kind::DualFisheye, fov(&[180.0, 190.0, 200.0]), 128, 64).contains("two (front, back)"));
        assert!(e(Kind::Fisheye, LensParams { center: vec![[70.0, 10.0]], ..Default::default() }, 64, 64).contains("outside"));
        assert!(e(Kind::DualFisheye, LensParams { center: vec![[10.0, 10.0]], ..Default::default() }, 128, 64).contains("X1,Y1,X2,Y2"));
        assert!(e(Kind::MirrorBall, LensParams { radius: vec![0.0], ..Default::default() }, 64, 64).contains("above 0"));
        assert!(e(Kind::MirrorBall, LensParams { view: Some(DVec3::ZERO), ..Default::default() }, 64, 64).contains("non-zero"));
        assert!(e(Kind::DualFisheye, LensParams::default(), 1, 64).contains("too small"));
        let img = Image::new(10, 10);
        assert!(Projected::new(img, map(Kind::Angular, &LensParams::default(), 12, 12)).is_err());
    }

    #[test]
    fn blend_weights_sum_to_one_and_are_smooth_across_the_seam() {
        let m = map(Kind::DualFisheye, &fov(&[200.0, 185.0]), 96, 48);
        let (f, b) = (&m.disks[0], &m.disks[1]);
        let (lo, hi) = ((100f64).to_radians().cos(), -(92.5f64).to_radians().cos());
        assert!((f.z_full - hi).abs() < 1e-15 && (f.z_edge() - lo).abs() < 1e-15);
        let mut last = 1.0;
        for i in 0..=200 {
            let z = -1.0 + 2.0 * i as f64 / 200.0;
            let (wf, wb) = (f.weight(z), b.weight(-z));
            assert!((wf + wb - 1.0).abs() < 1e-15, "z {z}: {wf} + {wb}");
            if z > 0.0 {
                assert!(wf >= last - 1e-15 || i == 0);
            }
            last = wf;
        }
        // C¹: the slope is 0 at both ends of the band.
        let h = 1e-7;
        assert!((f.weight(lo + h) - f.weight(lo)) / h < 1e-5);
        assert!((f.weight(hi) - f.weight(hi - h)) / h < 1e-5);
    }
}

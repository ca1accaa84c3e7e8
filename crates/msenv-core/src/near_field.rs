//! Lobes narrower than the environment's texels, integrated over its
//! bilinear reconstruction (the references' near field).
//!
//! The references sum a lobe over texel centres, `Σⱼ Lⱼ ΔΩⱼ w(ωⱼ)` (DESIGN
//! §2). That point sum is the integral of the lobe over the environment
//! only while the lobe spans a few texels: a GGX lobe of `α = 10⁻⁴` (r =
//! 0.01) on a 1024×512 panorama, whose texels are 6·10⁻³ rad apart, weighs
//! the texel nearest its peak by anything from 0.006 to 150 times its
//! normalisation (sunset, 60 directions, msenv-io's `examples/sharp_band`;
//! `tests::the_point_sum_aliases_narrow_lobes` shows it on a constant).
//!
//! The environment a renderer shows is the panorama's **bilinear
//! reconstruction** `L̃` (the background and the mirror are read bilinearly,
//! as a GPU reads a texture), and a lobe as wide as several texels gives the
//! same value over `L̃` as over the texel centres (to 10⁻⁴ relative at
//! `σ ≥ 2h`, measured). So for a narrow GGX lobe (`σ = α < NARROW·h`, `h`
//! the texel pitch; `peak_sigma` says which kernels) the references split the integral around the lobe's axis
//! `d` with a smooth partition of unity `χ`, 1 out to `θₐ = RAMP·h` and
//! falling to 0 at the cap's edge `θₙ = CAP·h` (a smoothstep in `d·ω`):
//!
//! ```text
//! ∫ w L̃ dω  ≈  Σ_{nodes in the cap} χ(ωₖ) w(ωₖ) L̃(ωₖ) ΔΩₖ  +  Σ_{texels} (1 − χ(ωⱼ)) w(ωⱼ) Lⱼ ΔΩⱼ
//! ```
//!
//! - **Inside the cap**, a product rule in the lobe's polar frame: in θ,
//!   4-point Gauss–Legendre panels, one on `[0, θ₀]` (`θ₀ = min(σ, h)/8`),
//!   then panels growing by `GROWTH` up to `h` (the lobe's own scale, when
//!   it is below a texel), then panels `h/2` wide out to `θₙ`; in φ, `M`
//!   equally spaced nodes, at most `h/PHI_PER_TEXEL` apart along the ring
//!   (at least `MIN_RING_NODES`; near a lat-long's pole, `PHI_PER_TEXEL`
//!   per column the ring crosses; for the full GGX lobe about R, which a
//!   grazing view makes `1/N·V` times narrower across the plane of
//!   incidence, `MIN_RING_NODES/N·V`, [`min_nodes_for_view`]). Each node's weight is
//!   `w_GL · sin θ · 2π/M`, so the nodes' weights sum to the cap's solid
//!   angle `2π(1 − cos θₙ)` (tested to 10⁻¹⁰, the rounding of a million
//!   terms).
//! - **Outside `θₐ`**, the texel sum as before, weighted by `1 − χ`. There
//!   the lobe is down to its tail (GGX: `∝ θ⁻⁴`, which changes by `4h/θ`
//!   per texel: 20–33 % across the ramp), and the ramp spreads the
//!   hand-over over `CAP − RAMP` texels, so the point sum's error is second
//!   order in `h` (a hard edge at texel centres leaves a first-order sliver
//!   of the texels that straddle it: 1.3·10⁻⁴ of a white furnace at
//!   `σ = 2.9h`).
//!
//! Tested against analytic truths: the white furnace (a constant
//! environment gives 1 to 10⁻⁴ at every α down to 10⁻⁴, where the point
//! sum is off by up to 150×), a lobe far narrower than a texel returns
//! `L̃(d)`, and the split agrees with the point sum of an 8× bilinear
//! upsampling where that converges (to 5·10⁻⁴ where the coarse point sum
//! misses by more than 5·10⁻³). Within a few texels of a lat-long's pole
//! it is 10⁻² (measured 7.7·10⁻³ beside a bright texel of the last row):
//! there the first and last rows' texels meet in wedges that the rings'
//! nodes, spaced evenly in their own azimuth, resolve only on average.
//!
//! Why this is written here: it is the reference's own quadrature, of a
//! reconstruction the renderer defines; no library integrates a kernel
//! over a bilinear spherical image.

use crate::env::Environment;
use crate::filter::Kernel;
use glam::DVec3;

/// A lobe of scale `σ` is narrow (gets the near field) below `NARROW`
/// texel pitches: the point sum over texel centres matches the bilinear
/// reconstruction to ~10⁻⁴ at `σ = 2h` (sunset, 60 directions: 0.010 %
/// at σ = 2h, 0.022 % at 1.3h, 0.063 % at 0.8h, 45 % at 0.15h).
pub const NARROW: f64 = 3.0;
/// The cap's radius in texel pitches.
pub const CAP: f64 = 20.0;
/// Where the hand-over from the near field to the texel sum begins, in
/// texel pitches.
pub const RAMP: f64 = 12.0;
/// Growth of the θ panels between the lobe's scale and the texel pitch.
pub const GROWTH: f64 = 1.25;
/// φ nodes per texel pitch along a ring.
pub const PHI_PER_TEXEL: f64 = 8.0;
/// The fewest nodes on a ring: the full GGX lobe around R is elliptical
/// (its axes 2α and 2α·N·V, roughly), so even the rings inside a texel
/// vary in φ (8 nodes left 1.1·10⁻³ of a white furnace at r = 0.01).
pub const MIN_RING_NODES: usize = 32;
/// The most nodes a ring gets for a lobe's own shape
/// ([`NearField::for_each_node_at_least`]).
pub const MAX_RING_NODES: usize = 8192;

/// The fewest nodes a ring needs for the full GGX lobe about R at `N·V`:
/// `MIN_RING_NODES / N·V`, the lobe being `1/N·V` times narrower across
/// the plane of incidence than along it. At `N·V < MIN_RING_NODES /
/// MAX_RING_NODES ≈ 0.004` the rings stay at `MAX_RING_NODES`, short of it.
pub fn min_nodes_for_view(n_dot_v: f64) -> usize {
    (MIN_RING_NODES as f64 / n_dot_v.max(1e-6)).ceil().min(MAX_RING_NODES as f64) as usize
}

/// 4-point Gauss–Legendre on [−1, 1].
const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
];

/// One ring of nodes at polar angle θ around the lobe's axis.
#[derive(Clone, Copy, Debug)]
struct Ring {
    theta: f64,
    cos: f64,
    sin: f64,
    /// The ring's solid angle over 2π: `w_GL · (panel half-width) · sin θ`.
    weight: f64,
    /// Nodes on the ring away from a lat-long's poles.
    m: usize,
}

/// The near field of one lobe width on one environment: the cap and its nodes.
#[derive(Clone, Debug)]
pub struct NearField {
    grid: Grid,
    /// `cos θₙ`: the near field ends there.
    pub cos_cap: f64,
    /// `cos θₐ`: the near field's share `χ` falls from 1 there.
    pub cos_ramp: f64,
    rings: Vec<Ring>,
    /// Nodes per texel pitch along a ring (`PHI_PER_TEXEL`, or fewer: `with_cap`).
    phi_per_texel: f64,
}

/// What the near field needs of the environment's texel grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// The angle between neighbouring texel centres where it is largest:
    /// a lat-long's rows are `π/h` apart (its columns `2π/w · sin θ ≤` that
    /// at 2:1); a cube's face-centre texels `tan⁻¹(2/n)`; a disk
    /// projection's as the lat-long it resamples to.
    pub pitch: f64,
    /// A lat-long's column count: its columns meet at the poles (±y), where
    /// the reconstruction varies with azimuth within a texel's distance, so
    /// a ring that passes near a pole gets `PHI_PER_TEXEL` nodes per column
    /// it crosses.
    pub latlong_columns: Option<usize>,
}

impl Grid {
    pub fn of(env: &Environment) -> Self {
        let latlong = |w: usize, h: usize| (std::f64::consts::PI / h as f64).max(std::f64::consts::TAU / w as f64);
        match env {
            Environment::LatLong(im) => Grid { pitch: latlong(im.width, im.height), latlong_columns: Some(im.width) },
            Environment::Cube(c) => Grid { pitch: (2.0 / c.size as f64).atan(), latlong_columns: None },
            Environment::Projected(p) => {
                let (w, h) = p.mapping().latlong_size();
                Grid { pitch: latlong(w, h), latlong_columns: None }
            }
        }
    }
}

/// The angular scale of a GGX kernel, `None` for the others, which keep
/// the point sum: Phong by DESIGN §2's definition (its sharpest default
/// lobe spans 3.6 texels of a 1024×512 panorama), Charlie because its
/// weight lies along the horizon, not at its axis, Lambert because it is
/// broad.
pub fn peak_sigma(kernel: &Kernel) -> Option<f64> {
    match kernel {
        Kernel::Ggx(_) => Some(kernel.sigma()),
        Kernel::Phong { .. } | Kernel::Charlie(_) | Kernel::Lambert => None,
    }
}

impl NearField {
    /// The near field for a lobe of scale `sigma` on `grid`, or `None`
    /// when the lobe is wide enough for the point sum.
    pub fn for_lobe(sigma: f64, grid: Grid) -> Option<Self> {
        (sigma.is_finite() && sigma < NARROW * grid.pitch).then(|| Self::new(sigma, grid))
    }

    /// [`for_lobe`](Self::for_lobe) of a kernel (its [`peak_sigma`]).
    pub fn for_kernel(kernel: &Kernel, grid: Grid) -> Option<Self> {
        peak_sigma(kernel).and_then(|s| Self::for_lobe(s, grid))
    }

    /// The cap and rings for scale `sigma` on `grid` (module notes).
    pub fn new(sigma: f64, grid: Grid) -> Self {
        Self::with_cap(sigma, grid, CAP, 1.0)
    }

    /// [`new`](Self::new) with a cap of `cap_texels` texel pitches (the
    /// hand-over [`share`](Self::share) keeps `RAMP/CAP` of it) and the
    /// nodes' density scaled by `density` (in (0, 1]: `PHI_PER_TEXEL·density`
    /// per texel along a ring, the panels past a texel `h/(2·density)`
    /// wide): the sharp ladder's bake (`sharp`) takes nodes out to a few
    /// texels only, at half the density (its error is tested there;
    /// fewer than `MIN_RING_NODES` on the rings inside a texel cost 4× in
    /// its error at texel centres, measured).
    pub fn with_cap(sigma: f64, grid: Grid, cap_texels: f64, density: f64) -> Self {
        assert!(density > 0.0 && density <= 1.0, "near field density {density}");
        let phi_per_texel = PHI_PER_TEXEL * density;

        let h = grid.pitch;
        assert!(sigma > 0.0 && h > 0.0 && cap_texels > 0.0, "near field of σ {sigma}, pitch {h}, cap {cap_texels}");
        let cap = (cap_texels * h).min(std::f64::consts::FRAC_PI_2);
        let theta0 = sigma.min(h) / 8.0;
        let mut edges = vec![0.0, theta0];
        let mut t = theta0;
        while t * GROWTH < h.min(cap) {
            t *= GROWTH;
            edges.push(t);
        }
        let mut t = h.min(cap);
        edges.push(t);
        while t < cap {
            t = (t + 0.5 * h / density).min(cap);
            edges.push(t);
        }
        edges.dedup();
        let mut rings = Vec::with_capacity(4 * edges.len());
        for p in edges.windows(2) {
            let (mid, half) = (0.5 * (p[0] + p[1]), 0.5 * (p[1] - p[0]));
            for (x, w) in GL4 {
                let theta = mid + half * x;
                let (sin, cos) = theta.sin_cos();
                let m = ((std::f64::consts::TAU * sin * phi_per_texel / h).ceil() as usize).max(MIN_RING_NODES);
                rings.push(Ring { theta, cos, sin, weight: w * half * sin, m });
            }
        }
        Self { grid, cos_cap: cap.cos(), cos_ramp: (RAMP / CAP * cap).cos(), rings, phi_per_texel }
    }

    /// Nodes on `ring` around an axis `beta` from the nearest lat-long pole:
    /// its own `m`, or `PHI_PER_TEXEL` per column it crosses if more (all
    /// `W` when it circles the pole, `2W·asin(sin θ / sin β)/π` else).
    fn nodes_on(&self, ring: &Ring, beta: f64) -> usize {
        let Some(w) = self.grid.latlong_columns else { return ring.m };
        let crossings = if ring.theta >= beta { w as f64 } else { 2.0 * w as f64 * (ring.sin / beta.sin()).min(1.0).asin() / std::f64::consts::PI };
        ring.m.max((self.phi_per_texel * crossings).ceil() as usize)
    }

    /// `χ`, the near field's share of a direction at `x = d·ω` from the
    /// axis: 1 inside `θₐ`, 0 outside `θₙ`, a smoothstep in `x` between.
    /// The texel sum takes `1 − χ`.
    #[inline]
    pub fn share(&self, x: f64) -> f64 {
        let t = ((x - self.cos_cap) / (self.cos_ramp - self.cos_cap)).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    }

    /// Visits every node of the cap around unit `d`: its direction and
    /// solid angle.
    pub fn for_each_node(&self, d: DVec3, f: impl FnMut(DVec3, f64)) {
        self.for_each_node_at_least(d, MIN_RING_NODES, f)
    }

    /// [`for_each_node`](Self::for_each_node) with at least `min_nodes` on
    /// every ring (capped at `MAX_RING_NODES`): for a lobe that is not
    /// round about its axis, such as the full GGX lobe about R at a
    /// grazing view, whose width across the plane of incidence is about
    /// `2α·N·V` ([`min_nodes_for_view`]).
    pub fn for_each_node_at_least(&self, d: DVec3, min_nodes: usize, mut f: impl FnMut(DVec3, f64)) {
        let (t, b) = crate::dir::orthonormal_basis(d);
        let beta = d.y.abs().min(1.0).acos();
        let min_nodes = min_nodes.clamp(MIN_RING_NODES, MAX_RING_NODES);
        for ring in &self.rings {
            let m = self.nodes_on(ring, beta).max(min_nodes);
            let dphi = std::f64::consts::TAU / m as f64;
            let weight = ring.weight * dphi;
            // Half a step off the frame's axes; the rest by rotation.
            let (hs, hc) = (0.5 * dphi).sin_cos();
            let (ss, cs) = dphi.sin_cos();
            let (mut c, mut s) = (hc, hs);
            for _ in 0..m {
                let w = ring.cos * d + ring.sin * (c * t + s * b);
                f(w, weight);
                (c, s) = (c * cs - s * ss, s * cs + c * ss);
            }
        }
    }

    /// `Σₖ χ K(d·ωₖ) L̃(ωₖ) ΔΩₖ` over the cap's nodes, for a kernel of `d·ω`.
    pub fn kernel_sum(&self, d: DVec3, kernel: &Kernel, radiance: impl Fn(DVec3) -> [f32; 3]) -> [f64; 3] {
        let mut acc = [0.0f64; 3];
        self.for_each_node(d, |w, da| {
            let x = d.dot(w);
            let k = kernel.kernel(x) * self.share(x) * da;
            let l = radiance(w);
            for c in 0..3 {
                acc[c] += k * l[c] as f64;
            }
        });
        acc
    }

    /// How many nodes the cap has around `d` (the near field's cost per query).
    pub fn nodes(&self, d: DVec3) -> usize {
        let beta = d.y.abs().min(1.0).acos();
        self.rings.iter().map(|r| self.nodes_on(r, beta)).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Image;
    use crate::microfacet::Alpha;
    use crate::reference::ExactReference;
    use crate::rng::SplitMix64;

    #[test]
    fn the_nodes_tile_the_cap() {
        for (sigma, h, d) in [(1e-4, 6e-3, DVec3::new(0.3, -0.5, 0.8)), (5e-3, 6e-3, DVec3::new(0.01, 1.0, 0.0)), (1.7e-2, 6e-3, DVec3::Y), (0.02, 0.05, -DVec3::Y)] {
            let nf = NearField::new(sigma, Grid { pitch: h, latlong_columns: Some(1024) });
            let mut total = 0.0;
            let d = d.normalize();
            let mut worst: f64 = 1.0;
            nf.for_each_node(d, |w, da| {
                total += da;
                worst = worst.min(w.dot(d));
                assert!((w.length() - 1.0).abs() < 1e-12);
            });
            let cap = 2.0 * std::f64::consts::PI * (1.0 - nf.cos_cap);
            assert!((total - cap).abs() < 1e-10 * cap, "σ {sigma}: {total} against {cap}");
            assert!(worst >= nf.cos_cap - 1e-12);
        }
    }

    /// The point sum of a constant environment is the kernel's own
    /// normalisation only while the lobe spans texels; this shows how far
    /// it is off below, which the near field mends.
    #[test]
    fn the_point_sum_aliases_narrow_lobes() {
        let env = Environment::LatLong(Image::filled(256, 128, [1.0; 3]));
        let ex = ExactReference::new(&env);
        let k = Kernel::ggx(Alpha(1e-4)).unwrap();
        let mut rng = SplitMix64(3);
        let (mut lo, mut hi) = (f64::MAX, 0.0f64);
        for _ in 0..50 {
            let d = rng.unit_vector();
            let v = ex.point_sum_kernel(d, &k)[0];
            lo = lo.min(v);
            hi = hi.max(v);
        }
        assert!(lo < 0.5 || hi > 2.0, "the point sum of a narrow lobe: {lo}..{hi}");
    }

    /// White furnace: near field + far sum of a constant environment is
    /// the normalised kernel's 1, at every GGX width down to α = 10⁻⁴, on a
    /// lat-long (poles included) and a cube.
    #[test]
    fn white_furnace_at_every_width() {
        let envs = [
            Environment::LatLong(Image::filled(128, 64, [1.0; 3])),
            Environment::Cube({
                let mut c = crate::image::CubeFaces::new(32);
                c.data.iter_mut().for_each(|v| *v = [1.0; 3]);
                c
            }),
        ];
        for env in &envs {
            let ex = ExactReference::new(env);
            let grid = Grid::of(env);
            let h = grid.pitch;
            let mut rng = SplitMix64(11);
            let mut dirs: Vec<DVec3> = (0..12).map(|_| rng.unit_vector()).collect();
            dirs.extend([DVec3::Y, -DVec3::Y, DVec3::X, DVec3::new(1.0, 1.0, 1.0).normalize()]);
            for alpha in [1e-4, 1e-3, 0.3 * h, h, 2.0 * h, 2.9 * h] {
                let k = Kernel::ggx(Alpha(alpha)).unwrap();
                assert!(NearField::for_kernel(&k, grid).is_some());
                for &d in &dirs {
                    let v = ex.eval_kernel(d, &k)[0];
                    assert!((v - 1.0).abs() < 1e-4, "{}: α {alpha}, d {d}: {v}", env.kind());
                }
            }
        }
    }

    /// A lat-long with structure at every scale: smooth gradients and
    /// isolated bright texels.
    fn textured(w: usize, h: usize) -> Image {
        let mut rng = SplitMix64(21);
        let mut im = Image::filled(w, h, [0.0; 3]);
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (x as f64 / w as f64, y as f64 / h as f64);
                let base = 1.0 + 0.5 * (6.0 * u * std::f64::consts::TAU).sin() * (3.0 * v * std::f64::consts::PI).cos();
                let spike = if rng.next_f64() < 0.02 { 20.0 * rng.next_f64() } else { 0.0 };
                im.data[y * w + x] = [(base + spike) as f32, (base * 0.5 + spike) as f32, (2.0 - base + 0.3 * spike) as f32];
            }
        }
        im
    }

    /// The split equals the point sum of the bilinear reconstruction
    /// sampled 8× finer, where that converges (σ ≥ 4 fine pitches), and a
    /// lobe far narrower than a texel returns the bilinear value at its axis.
    #[test]
    fn matches_the_upsampled_reconstruction() {
        let coarse = textured(128, 64);
        let up = 8;
        let (fw, fh) = (128 * up, 64 * up);
        let mut fine = Image::filled(fw, fh, [0.0; 3]);
        for y in 0..fh {
            for x in 0..fw {
                fine.data[y * fw + x] = crate::sample::sample_latlong_bilinear(&coarse, crate::dir::latlong_texel_dir(x, y, fw, fh));
            }
        }
        let (ce, fe) = (Environment::LatLong(coarse.clone()), Environment::LatLong(fine));
        let (cr, fr) = (ExactReference::new(&ce), ExactReference::new(&fe));
        let h = Grid::of(&ce).pitch;
        let mut rng = SplitMix64(8);
        let (mut worst, mut worst_point, mut worst_pole) = (0.0f64, 0.0f64, 0.0f64);
        for alpha in [0.5 * h, 1.0 * h, 2.0 * h] {
            let k = Kernel::ggx(Alpha(alpha)).unwrap();
            let mut dirs: Vec<DVec3> = (0..8).map(|_| rng.unit_vector()).collect();
            dirs.extend([DVec3::new(0.1, 0.99, 0.05).normalize(), DVec3::new(-0.05, -0.995, 0.1).normalize()]);
            for d in dirs {
                let (a, b) = (cr.eval_kernel(d, &k), fr.point_sum_kernel(d, &k));
                let e = crate::metrics::relative_error(a, b);
                // Near a pole the lat-long's reconstruction is singular (its
                // first row's texels meet there): both sums converge slowly.
                if d.y.abs() > (10.0 * h).cos() {
                    worst_pole = worst_pole.max(e);
                } else {
                    worst = worst.max(e);
                    worst_point = worst_point.max(crate::metrics::relative_error(cr.point_sum_kernel(d, &k), b));
                }
            }
        }
        assert!(worst < 5e-4, "split against the fine point sum: {worst}");
        assert!(worst_pole < 1e-2, "split against the fine point sum near the poles: {worst_pole}");
        // The test can tell: the coarse point sum misses by far more.
        assert!(worst_point > 5e-3, "the coarse point sum against the fine: {worst_point}");
        // Far below a texel: the mirror.
        let k = Kernel::ggx(Alpha(1e-4)).unwrap();
        for _ in 0..10 {
            let d = rng.unit_vector();
            let (a, m) = (cr.eval_kernel(d, &k), crate::sample::sample_latlong_bilinear(&coarse, d));
            let e = crate::metrics::relative_error(a, m.map(|v| v as f64));
            assert!(e < 2e-3, "α 1e-4 at {d}: {a:?} against the bilinear {m:?}");
        }
    }
}

//! Brute-force references per G-buffer pixel, over every environment texel
//! (DESIGN §2), accumulated in f64:
//!
//! ```text
//! diffuse   D = (1/π) Σⱼ Lⱼ ΔΩⱼ max(0, N·ωⱼ)                  (all models: = S(N,1))
//! exact     P = (s+1)/(2π) Σⱼ Lⱼ ΔΩⱼ max(0, R·ωⱼ)^s            (= S(R,s))
//! phong     P = (s+1)/(2π) Σ_{N·ωⱼ>0} Lⱼ ΔΩⱼ max(0, R·ωⱼ)^s    (horizon-clipped)
//! modified  P = (s+2)/(2π) Σⱼ Lⱼ ΔΩⱼ max(0, R·ωⱼ)^s max(0, N·ωⱼ)
//! L_o = kd·D + ks·P
//! ```
//!
//! and for glTF metallic-roughness materials (`Brdf::Ggx`: kd = c_diff,
//! ks = F0, perceptual roughness r, α = r²):
//!
//! ```text
//! ggx        L_o = kd·D + Σⱼ Lⱼ ΔΩⱼ D(h) V(N·V, N·ωⱼ) F(V·h) max(0, N·ωⱼ)    (the truth)
//! split-sum  L_o = kd·D + P_GGX(R, r) · (ks·A(N·V, r) + B(N·V, r))          (exact parts)
//! ```
//!
//! with `D`, `V`, `F` as `microfacet::reference` defines them, `P_GGX` the
//! exact prefilter integral (the normalised GGX kernel over every texel)
//! and `A`, `B` integrated at the pixel's own (N·V, α), not read from a
//! table. `ggx` against `split-sum` is the split sum's own error; the fast
//! path against `split-sum` is the maps' and the table's. Roughness below
//! [`MIN_ROUGHNESS`] is raised to it.
//!
//! **What is skipped, and why that is still exact.** Texels are grouped in
//! runs of up to 64 neighbours with a bounding cone. A run is skipped when
//! no texel in it can be above the relevant horizon (its terms are exactly
//! 0), or when the cone bounds every lobe factor `(R·ω)^s` below
//! `ε = 2⁻⁶⁰ ≈ 8.7·10⁻¹⁹`. The skipped terms then total at most
//! `ε·(s+2)/(2π)·Σⱼ Lⱼ ΔΩⱼ`, which `Reference::skipped_bound` reports; it is
//! below f32 resolution of any pixel the lobe's peak texels light, and the
//! test suite checks the sum against the unskipped one.
//!
//! **Lobes narrower than the texels.** A GGX lobe (either microfacet
//! model) of `α < 3h`, `h` the texel pitch, is not resolved by texel
//! centres: its near field, a cap around R, is integrated over the
//! environment's bilinear reconstruction and handed over smoothly to the
//! texel sum (`near_field`). On a 1024×512 panorama that is r < 0.136. The
//! Phong models keep the texel sum: their sharpest lobe (s = 2048, σ =
//! 0.022 rad) spans 3.6 texels of a 1024×512 panorama; on coarser ones
//! their sharpest lobes alias as the point sum does.

use super::raster::GBuffer;
use super::scene::{Scene, reflect};
use super::split_sum::MIN_N_DOT_V;
use crate::env::Environment;
use crate::filter::Kernel;
use crate::lobe::pow_unit;
use crate::microfacet::reference::{GgxView, split_sum};
use crate::microfacet::{LobeError, PerceptualRoughness};
use crate::near_field::NearField;
use crate::shininess::MIN_ROUGHNESS;
use crate::progress::Progress;
use glam::DVec3;
use rayon::prelude::*;

/// Which integral the specular term is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    Exact,
    Phong,
    Modified,
    /// The full GGX microfacet integral (glTF metallic-roughness).
    Ggx,
    /// The split sum with exact parts.
    SplitSum,
}

impl Model {
    pub fn name(self) -> &'static str {
        match self {
            Model::Exact => "exact",
            Model::Phong => "phong",
            Model::Modified => "modified",
            Model::Ggx => "ggx",
            Model::SplitSum => "split-sum",
        }
    }
    pub fn from_name(s: &str) -> Option<Model> {
        match s {
            "exact" => Some(Model::Exact),
            "phong" => Some(Model::Phong),
            "modified" => Some(Model::Modified),
            "ggx" => Some(Model::Ggx),
            "split-sum" => Some(Model::SplitSum),
            _ => None,
        }
    }
    /// Whether the model reads the material as glTF metallic-roughness.
    pub fn is_microfacet(self) -> bool {
        matches!(self, Model::Ggx | Model::SplitSum)
    }
    /// The reference a scene of this BRDF is measured against by default.
    pub fn default_for(brdf: crate::render::material::Brdf) -> Model {
        match brdf {
            crate::render::material::Brdf::Phong => Model::Exact,
            crate::render::material::Brdf::Ggx => Model::Ggx,
        }
    }
}



/// `2⁻⁶⁰`: lobe factors below this are skipped (see the module notes).
pub const SKIP_EPSILON: f64 = 8.673617379884035e-19;
const RUN: usize = 64;
const LANES: usize = 4;

struct Run {
    axis: DVec3,
    cos_half: f64,
    sin_half: f64,
    start: usize,
    end: usize,
    /// `Σⱼ Lⱼ ΔΩⱼ ωⱼ` per channel: where every texel of the run has
    /// `d·ω ≥ 0`, `Σⱼ Lⱼ ΔΩⱼ max(0, d·ωⱼ) = d·moment` exactly (the same sum,
    /// reassociated), so a cosine-weighted run costs one dot product.
    moment: [DVec3; 3],
}

/// Consecutive runs under one bounding cone, culled or summed as a whole.
struct Group {
    cone: Run,
    runs: std::ops::Range<usize>,
}

const GROUP: usize = 16;

impl Run {
    /// Lower bound of `d·ω` over the cone: cos(min(π, ∠(d, axis) + half)).
    #[inline]
    fn min_dot(&self, d: DVec3) -> f64 {
        let c = d.dot(self.axis);
        if c <= -self.cos_half {
            return -1.0;
        }
        let s = (1.0 - c * c).max(0.0).sqrt();
        c * self.cos_half - s * self.sin_half
    }

    #[inline]
    fn linear(&self, d: DVec3) -> [f64; 3] {
        [
            d.dot(self.moment[0]),
            d.dot(self.moment[1]),
            d.dot(self.moment[2]),
        ]
    }

    /// Upper bound of `d·ω` over the run's cone: cos(max(0, ∠(d, axis) − half)).
    #[inline]
    fn max_dot(&self, d: DVec3) -> f64 {
        let c = d.dot(self.axis);
        if c >= self.cos_half {
            return 1.0;
        }
        let s = (1.0 - c * c).max(0.0).sqrt();
        c * self.cos_half + s * self.sin_half
    }
}

/// The environment as texel runs, structure of arrays, f64.
pub struct Reference {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// `Lⱼ ΔΩⱼ` per channel.
    r: Vec<f64>,
    g: Vec<f64>,
    b: Vec<f64>,
    runs: Vec<Run>,
    groups: Vec<Group>,
    total: f64,
    /// A lat-long environment's rows, for the diffuse term in closed form.
    rows: Option<LatLongRows>,
    /// Skip nothing (for the test of the skipping).
    pub no_skip: bool,
    /// The environment itself, for the near field of narrow lobes
    /// (`Environment::radiance_bilinear`), and its grid.
    env: Environment,
    grid: crate::near_field::Grid,
}

/// A lat-long environment as rows of constant polar angle, with per-row
/// prefix sums of `L ΔΩ`, `L ΔΩ cos φ` and `L ΔΩ sin φ`, so that the diffuse
/// term's sum over a row's texels above the surface is three differences.
///
/// **Why this is the same sum.** A texel of row θ, column φ has direction
/// `(sin θ sin φ, cos θ, −sin θ cos φ)`, so `N·ω = a + b cos(φ − φ_N)` with
/// `a = N_y cos θ`, `b = sin θ·√(N_x² + N_z²)`, `(cos φ_N, sin φ_N) ∝ (−N_z,
/// N_x)`. The texels with `N·ω > 0` are one cyclic run of columns (all,
/// none, or those within `acos(−a/b)` of φ_N), and over them
/// `Σ L ΔΩ (N·ω) = a·ΣLΔΩ + b·(cos φ_N·ΣLΔΩ cos φ + sin φ_N·ΣLΔΩ sin φ)` —
/// the texel sum reassociated, with the run's ends checked texel by texel
/// against the same predicate. Cost: O(rows) per pixel instead of the
/// texels near the horizon (a fifth of the panorama with 64-texel runs).
/// Memory: 9 f64 per texel beside the runs' 6 (38 MB at 1024×512).
struct LatLongRows {
    width: usize,
    /// `(cos θ, sin θ)` per row.
    theta: Vec<(f64, f64)>,
    /// `(cos φ, sin φ)` per column.
    phi: Vec<(f64, f64)>,
    /// Per row, `width + 1` prefix sums of `[L, L cos φ, L sin φ]` per channel (L·ΔΩ).
    prefix: Vec<[f64; 9]>,
}

impl LatLongRows {
    fn new(im: &crate::image::Image) -> Self {
        let (w, h) = (im.width, im.height);
        let theta = (0..h).map(|y| {
            let t = crate::dir::latlong_row_theta(y, h);
            (t.cos(), t.sin())
        });
        let phi: Vec<(f64, f64)> = (0..w).map(|x| {
            let p = crate::dir::latlong_col_phi(x, w);
            (p.cos(), p.sin())
        }).collect();
        let mut prefix = Vec::with_capacity((w + 1) * h);
        for y in 0..h {
            let da = crate::dir::latlong_texel_solid_angle(y, w, h);
            let mut acc = [0.0f64; 9];
            prefix.push(acc);
            for (x, &(c, s)) in phi.iter().enumerate() {
                let l = im.get(x, y);
                for k in 0..3 {
                    let v = l[k] as f64 * da;
                    acc[k] += v;
                    acc[3 + k] += v * c;
                    acc[6 + k] += v * s;
                }
                prefix.push(acc);
            }
        }
        Self { width: w, theta: theta.collect(), phi, prefix }
    }

    /// `Σ L ΔΩ max(0, N·ω)` over every texel (unit n).
    fn diffuse_sum(&self, n: DVec3) -> [f64; 3] {
        let w = self.width;
        let rho = (n.x * n.x + n.z * n.z).sqrt();
        let (cn, sn) = if rho > 0.0 { (-n.z / rho, n.x / rho) } else { (1.0, 0.0) };
        // φ_N, and the column whose centre is nearest it.
        let phi_n = sn.atan2(cn);
        let step = 2.0 * std::f64::consts::PI / w as f64;
        let mut acc = [0.0f64; 3];
        for (y, &(ct, st)) in self.theta.iter().enumerate() {
            let (a, b) = (n.y * ct, st * rho);
            let x_of = |j: i64| {
                let (c, s) = self.phi[j.rem_euclid(w as i64) as usize];
                a + b * (cn * c + sn * s)
            };
            let row = &self.prefix[y * (w + 1)..(y + 1) * (w + 1)];
            // The cyclic run [lo, hi] of columns with N·ω > 0.
            let (lo, hi) = if a - b > 0.0 {
                (0, w as i64 - 1)
            } else if a + b <= 0.0 {
                continue;
            } else {
                let delta = (-a / b).clamp(-1.0, 1.0).acos();
                let centre = (phi_n + std::f64::consts::PI) / step - 0.5;
                let (mut lo, mut hi) = ((centre - delta / step).ceil() as i64, (centre + delta / step).floor() as i64);
                // The ends by the texel predicate itself (rounding in the
                // estimate moves them by at most one).
                while hi - lo + 1 < w as i64 && x_of(lo - 1) > 0.0 {
                    lo -= 1;
                }
                while lo <= hi && x_of(lo) <= 0.0 {
                    lo += 1;
                }
                while hi - lo + 1 < w as i64 && x_of(hi + 1) > 0.0 {
                    hi += 1;
                }
                while hi >= lo && x_of(hi) <= 0.0 {
                    hi -= 1;
                }
                if hi < lo {
                    continue;
                }
                (lo, hi)
            };
            // Sum of the prefix differences over [lo, hi], wrapping.
            let mut s = [0.0f64; 9];
            let mut add = |from: usize, to: usize| {
                for k in 0..9 {
                    s[k] += row[to][k] - row[from][k];
                }
            };
            let (l0, h0) = (lo.rem_euclid(w as i64) as usize, hi.rem_euclid(w as i64) as usize);
            if hi - lo + 1 >= w as i64 {
                add(0, w);
            } else if l0 <= h0 {
                add(l0, h0 + 1);
            } else {
                add(l0, w);
                add(0, h0 + 1);
            }
            for k in 0..3 {
                acc[k] += a * s[k] + b * (cn * s[3 + k] + sn * s[6 + k]);
            }
        }
        acc
    }
}

impl Reference {
    pub fn new(env: &Environment) -> Self {
        let n = env.texel_count();
        let mut me = Reference {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            z: Vec::with_capacity(n),
            r: Vec::with_capacity(n),
            g: Vec::with_capacity(n),
            b: Vec::with_capacity(n),
            runs: vec![],
            groups: vec![],
            total: 0.0,
            rows: match env {
                Environment::LatLong(im) => Some(LatLongRows::new(im)),
                _ => None,
            },
            no_skip: false,
            env: env.clone(),
            grid: crate::near_field::Grid::of(env),
        };
        // Runs never straddle a row (lat-long) or a face row (cube): both
        // layouts emit texels row by row, so a row's width bounds a run.
        let row = env.width_height().0;
        let mut texels: Vec<(DVec3, [f64; 3])> = Vec::with_capacity(n);
        env.for_each_texel(|w, da, l| texels.push((w, l.map(|v| v as f64 * da))));
        me.total = texels.iter().map(|(_, l)| l[0].max(l[1]).max(l[2])).sum();
        let mut start = 0;
        while start < n {
            let end = (start + RUN).min(n).min((start / row + 1) * row);
            let dir = |j: usize| texels[j].0;
            let axis = (start..end)
                .map(dir)
                .sum::<DVec3>()
                .normalize_or(dir(start));
            let cos_half = (start..end)
                .map(|j| axis.dot(dir(j)))
                .fold(1.0f64, f64::min);
            // Widen by a hair against rounding in the dot products.
            let half = (cos_half.clamp(-1.0, 1.0).acos() + 1e-9).min(std::f64::consts::PI);
            // Each run is stored padded to whole SIMD lanes with texels of
            // zero radiance (they add exactly 0).
            let at = me.x.len();
            for &(w, l) in &texels[start..end] {
                me.push(w, l);
            }
            while !(me.x.len() - at).is_multiple_of(LANES) {
                me.push(dir(end - 1), [0.0; 3]);
            }
            let mut moment = [DVec3::ZERO; 3];
            for &(w, l) in &texels[start..end] {
                for c in 0..3 {
                    moment[c] += w * l[c];
                }
            }
            me.runs.push(Run {
                axis,
                cos_half: half.cos(),
                sin_half: half.sin(),
                start: at,
                end: me.x.len(),
                moment,
            });
            start = end;
        }
        for g0 in (0..me.runs.len()).step_by(GROUP) {
            let rs = &me.runs[g0..(g0 + GROUP).min(me.runs.len())];
            let axis = rs
                .iter()
                .map(|r| r.axis)
                .sum::<DVec3>()
                .normalize_or(rs[0].axis);
            let half = rs
                .iter()
                .map(|r| {
                    axis.dot(r.axis).clamp(-1.0, 1.0).acos()
                        + r.cos_half.clamp(-1.0, 1.0).acos()
                        + 1e-9
                })
                .fold(0.0f64, f64::max)
                .min(std::f64::consts::PI);
            let mut moment = [DVec3::ZERO; 3];
            for r in rs {
                for (m, rm) in moment.iter_mut().zip(r.moment) {
                    *m += rm;
                }
            }
            let cone = Run {
                axis,
                cos_half: half.cos(),
                sin_half: half.sin(),
                start: rs[0].start,
                end: rs[rs.len() - 1].end,
                moment,
            };
            me.groups.push(Group {
                cone,
                runs: g0..g0 + rs.len(),
            });
        }
        me
    }

    /// The `LANES` texels from k on, as fixed-size arrays (one bounds check
    /// per group, none per texel: the loops over them vectorise).
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn lanes(
        &self,
        k: usize,
    ) -> (
        &[f64; LANES],
        &[f64; LANES],
        &[f64; LANES],
        &[f64; LANES],
        &[f64; LANES],
        &[f64; LANES],
    ) {
        fn a(v: &[f64], k: usize) -> &[f64; LANES] {
            v[k..k + LANES].try_into().unwrap()
        }
        (
            a(&self.x, k),
            a(&self.y, k),
            a(&self.z, k),
            a(&self.r, k),
            a(&self.g, k),
            a(&self.b, k),
        )
    }

    fn push(&mut self, w: DVec3, l: [f64; 3]) {
        self.x.push(w.x);
        self.y.push(w.y);
        self.z.push(w.z);
        self.r.push(l[0]);
        self.g.push(l[1]);
        self.b.push(l[2]);
    }

    /// Upper bound of what skipping can drop from a specular term at s.
    pub fn skipped_bound(&self, s: f64) -> f64 {
        SKIP_EPSILON * (s + 2.0) / (2.0 * std::f64::consts::PI) * self.total
    }

    /// `D` (the diffuse integral, = S(N,1)) at unit normal n.
    pub fn diffuse(&self, n: DVec3) -> [f64; 3] {
        if let (Some(rows), false) = (&self.rows, self.no_skip) {
            return rows.diffuse_sum(n).map(|v| v / std::f64::consts::PI);
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { self.diffuse_avx2(n) };
            }
        }
        self.diffuse_impl(n)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn diffuse_avx2(&self, n: DVec3) -> [f64; 3] {
        self.diffuse_impl(n)
    }

    #[inline(always)]
    fn diffuse_impl(&self, n: DVec3) -> [f64; 3] {
        let mut acc = [[0.0f64; LANES]; 3];
        let mut lin = [0.0f64; 3];
        let texels = |run: &Run, acc: &mut [[f64; LANES]; 3]| {
            for k in (run.start..run.end).step_by(LANES) {
                let (x, y, z, lr, lg, lb) = self.lanes(k);
                for l in 0..LANES {
                    let c = (n.x * x[l] + n.y * y[l] + n.z * z[l]).max(0.0);
                    acc[0][l] += c * lr[l];
                    acc[1][l] += c * lg[l];
                    acc[2][l] += c * lb[l];
                }
            }
        };
        for g in &self.groups {
            if self.no_skip {
                for run in &self.runs[g.runs.clone()] {
                    texels(run, &mut acc);
                }
                continue;
            }
            if g.cone.max_dot(n) <= 0.0 {
                continue;
            }
            if g.cone.min_dot(n) >= 0.0 {
                let v = g.cone.linear(n);
                for c in 0..3 {
                    lin[c] += v[c];
                }
                continue;
            }
            for run in &self.runs[g.runs.clone()] {
                if run.max_dot(n) <= 0.0 {
                    continue;
                }
                if run.min_dot(n) >= 0.0 {
                    let v = run.linear(n);
                    for c in 0..3 {
                        lin[c] += v[c];
                    }
                    continue;
                }
                texels(run, &mut acc);
            }
        }
        std::array::from_fn(|c| (acc[c].iter().sum::<f64>() + lin[c]) / std::f64::consts::PI)
    }

    /// The specular integral `P` of `model` at unit normal n, unit
    /// reflection r, shininess s.
    pub fn specular(&self, model: Model, n: DVec3, r: DVec3, s: f64) -> [f64; 3] {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { self.specular_avx2(model, n, r, s) };
            }
        }
        self.specular_impl(model, n, r, s)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn specular_avx2(&self, model: Model, n: DVec3, r: DVec3, s: f64) -> [f64; 3] {
        self.specular_impl(model, n, r, s)
    }

    #[inline(always)]
    fn specular_impl(&self, model: Model, n: DVec3, r: DVec3, s: f64) -> [f64; 3] {
        let mut acc = [[0.0f64; LANES]; 3];
        let ln_eps = SKIP_EPSILON.ln();
        let horizon = model != Model::Exact;
        let modified = model == Model::Modified;
        let mut lin = [0.0f64; 3];
        // A cone is dropped when every lobe factor in it is < ε (or ≤ 0), or
        // it lies below the horizon; at s = 1 (exact and Phong) a cone
        // wholly in front of R (and above the horizon) is linear in ω.
        let skip = |c: &Run| {
            let m = c.max_dot(r);
            m <= 0.0 || s * m.ln() < ln_eps || (horizon && c.max_dot(n) <= 0.0)
        };
        let linear = |c: &Run| {
            s == 1.0 && !modified && c.min_dot(r) >= 0.0 && (!horizon || c.min_dot(n) >= 0.0)
        };
        for g in &self.groups {
            if !self.no_skip {
                if skip(&g.cone) {
                    continue;
                }
                if linear(&g.cone) {
                    let v = g.cone.linear(r);
                    for c in 0..3 {
                        lin[c] += v[c];
                    }
                    continue;
                }
            }
            for run in &self.runs[g.runs.clone()] {
                if !self.no_skip {
                    if skip(run) {
                        continue;
                    }
                    if linear(run) {
                        let v = run.linear(r);
                        for c in 0..3 {
                            lin[c] += v[c];
                        }
                        continue;
                    }
                }
                for k in (run.start..run.end).step_by(LANES) {
                    let (x, y, z, lr, lg, lb) = self.lanes(k);
                    for l in 0..LANES {
                        let cr = r.x * x[l] + r.y * y[l] + r.z * z[l];
                        let cn = n.x * x[l] + n.y * y[l] + n.z * z[l];
                        // Branch-free so that it vectorises: the weight is
                        // computed for every lane and masked.
                        let p = pow_unit(cr.max(1e-300), s);
                        let mut w = if cr > 0.0 { p } else { 0.0 };
                        if horizon {
                            w = if cn > 0.0 { w } else { 0.0 };
                        }
                        if modified {
                            w *= cn.max(0.0);
                        }
                        acc[0][l] += w * lr[l];
                        acc[1][l] += w * lg[l];
                        acc[2][l] += w * lb[l];
                    }
                }
            }
        }
        let k = match model {
            Model::Modified => (s + 2.0) / (2.0 * std::f64::consts::PI),
            _ => (s + 1.0) / (2.0 * std::f64::consts::PI),
        };
        std::array::from_fn(|c| (acc[c].iter().sum::<f64>() + lin[c]) * k)
    }

    /// The full GGX specular radiance (module notes) at unit normal n,
    /// unit view v (`N·V > 0`), perceptual roughness r, Schlick F0. Runs
    /// below the surface (every `N·ω ≤ 0`) add exactly 0 and are skipped.
    pub fn ggx_specular(&self, n: DVec3, v: DVec3, r: PerceptualRoughness, f0: [f64; 3]) -> Result<[f64; 3], LobeError> {
        let g = GgxView::new(n, v, r)?;
        if let Some(near) = NearField::for_lobe(r.alpha().0, self.grid) {
            let axis = reflect(n, v).normalize();
            let (a, b) = self.ggx_sums_dispatch::<true>(&g, n, v, axis, Some(&near));
            let (na, nb) = self.ggx_near(&g, n, v, axis, &near);
            return Ok(GgxView::combine([0, 1, 2].map(|c| a[c] + na[c]), [0, 1, 2].map(|c| b[c] + nb[c]), f0));
        }
        let (a, b) = self.ggx_sums_dispatch::<false>(&g, n, v, DVec3::ZERO, None);
        Ok(GgxView::combine(a, b, f0))
    }

    /// `ggx_sums`, compiled for AVX2 and FMA where the CPU has them.
    fn ggx_sums_dispatch<const CAP: bool>(&self, g: &GgxView, n: DVec3, v: DVec3, axis: DVec3, near: Option<&NearField>) -> ([f64; 3], [f64; 3]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU supports AVX2 and FMA, checked just above.
                return unsafe { self.ggx_sums_avx2::<CAP>(g, n, v, axis, near) };
            }
        }
        self.ggx_sums::<CAP>(g, n, v, axis, near)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn ggx_sums_avx2<const CAP: bool>(&self, g: &GgxView, n: DVec3, v: DVec3, axis: DVec3, near: Option<&NearField>) -> ([f64; 3], [f64; 3]) {
        self.ggx_sums::<CAP>(g, n, v, axis, near)
    }

    /// `A = Σ L dv (1 − fc)` and `B = Σ L dv fc` over the runs above the
    /// surface, lane by lane (the terms of `GgxView::term`); with `CAP`,
    /// each texel weighted by `1 − χ(axis·ω)`, the share the near field
    /// leaves it.
    #[inline(always)]
    fn ggx_sums<const CAP: bool>(&self, g: &GgxView, n: DVec3, v: DVec3, axis: DVec3, near: Option<&NearField>) -> ([f64; 3], [f64; 3]) {
        let (mut a, mut b) = ([[0.0f64; LANES]; 3], [[0.0f64; LANES]; 3]);
        for run in self.runs_facing(n) {
            for k in (run.start..run.end).step_by(LANES) {
                let (x, y, z, lr, lg, lb) = self.lanes(k);
                for l in 0..LANES {
                    let nl = n.x * x[l] + n.y * y[l] + n.z * z[l];
                    let vw = v.x * x[l] + v.y * y[l] + v.z * z[l];
                    let (mut dv, fc) = g.term(nl, vw);
                    if CAP && let Some(near) = near {
                        dv *= 1.0 - near.share(axis.x * x[l] + axis.y * y[l] + axis.z * z[l]);
                    }
                    let (wa, wb) = (dv * (1.0 - fc), dv * fc);
                    a[0][l] += wa * lr[l];
                    a[1][l] += wa * lg[l];
                    a[2][l] += wa * lb[l];
                    b[0][l] += wb * lr[l];
                    b[1][l] += wb * lg[l];
                    b[2][l] += wb * lb[l];
                }
            }
        }
        let sum = |m: [[f64; LANES]; 3]| m.map(|c| c.iter().sum::<f64>());
        (sum(a), sum(b))
    }

    /// The full GGX integral's near field around R (`axis`): `A` and `B`
    /// over the cap's nodes, `χ`-weighted, radiance bilinear.
    fn ggx_near(&self, g: &GgxView, n: DVec3, v: DVec3, axis: DVec3, near: &NearField) -> ([f64; 3], [f64; 3]) {
        let (mut a, mut b) = ([0.0f64; 3], [0.0f64; 3]);
        near.for_each_node_at_least(axis, crate::near_field::min_nodes_for_view(n.dot(v)), |w, da| {
            let (dv, fc) = g.term(n.dot(w), v.dot(w));
            if dv == 0.0 {
                return;
            }
            let k = dv * near.share(axis.dot(w)) * da;
            let l = self.env.radiance_bilinear(w);
            for c in 0..3 {
                a[c] += k * (1.0 - fc) * l[c] as f64;
                b[c] += k * fc * l[c] as f64;
            }
        });
        (a, b)
    }

    /// `P(d) = Σⱼ Lⱼ ΔΩⱼ K(d·ωⱼ)` for a kernel that is 0 at `d·ω ≤ 0` (GGX,
    /// Charlie, Lambert: `Kernel::kernel`); runs wholly behind d skipped.
    pub fn prefiltered(&self, d: DVec3, kernel: &Kernel) -> [f64; 3] {
        let Some(near) = NearField::for_kernel(kernel, self.grid) else {
            return self.prefiltered_far(d, kernel, None);
        };
        let d = d.normalize();
        let far = self.prefiltered_far(d, kernel, Some(&near));
        let inner = near.kernel_sum(d, kernel, |w| self.env.radiance_bilinear(w));
        [0, 1, 2].map(|c| far[c] + inner[c])
    }

    /// The texel sum of `prefiltered`, each texel weighted by the share
    /// `1 − χ(d·ω)` a near field leaves it.
    fn prefiltered_far(&self, d: DVec3, kernel: &Kernel, near: Option<&NearField>) -> [f64; 3] {
        let mut acc = [0.0f64; 3];
        for run in self.runs_facing(d) {
            for k in run.start..run.end {
                let x = d.x * self.x[k] + d.y * self.y[k] + d.z * self.z[k];
                if x > 0.0 {
                    let w = kernel.kernel(x) * near.map_or(1.0, |nf| 1.0 - nf.share(x));
                    acc[0] += w * self.r[k];
                    acc[1] += w * self.g[k];
                    acc[2] += w * self.b[k];
                }
            }
        }
        acc
    }

    /// The runs with a texel in front of `d` (`d·ω > 0`; every run with
    /// `no_skip`): the others add exactly 0 to a sum whose weights vanish
    /// behind d, so the groups and runs wholly behind are skipped.
    fn runs_facing(&self, d: DVec3) -> impl Iterator<Item = &Run> {
        let facing = move |c: &Run| self.no_skip || c.max_dot(d) > 0.0;
        self.groups.iter().filter(move |g| facing(&g.cone)).flat_map(move |g| self.runs[g.runs.clone()].iter().filter(move |r| facing(r)))
    }

    /// The microfacet specular term of `model` (`Ggx` or `SplitSum`) at one
    /// surface point (n, v unit, environment frame), F0 = `ks`.
    pub fn microfacet_specular(&self, model: Model, n: DVec3, v: DVec3, r: f64, ks: [f32; 3]) -> [f64; 3] {
        let r = PerceptualRoughness(r.clamp(MIN_ROUGHNESS, 1.0));
        let f0 = ks.map(|k| k as f64);
        // Silhouette pixels can have N·V → 0: read them just above it.
        let nv = n.dot(v);
        let v = if nv < MIN_N_DOT_V { (v + (MIN_N_DOT_V - nv) * n).normalize() } else { v };
        let nv = n.dot(v).clamp(MIN_N_DOT_V, 1.0);
        let out = match model {
            Model::SplitSum => {
                let kernel = Kernel::ggx(r.alpha()).expect("roughness clamped to (0, 1]");
                split_sum(self.prefiltered(reflect(n, v).normalize(), &kernel), nv, r, f0)
            }
            _ => self.ggx_specular(n, v, r, f0),
        };
        out.expect("roughness and N·V clamped into range")
    }

    /// `(D, P)` at one surface point; n, v unit, environment frame.
    pub fn point(&self, model: Model, n: DVec3, v: DVec3, s: f64) -> ([f64; 3], [f64; 3]) {
        let r = reflect(n, v).normalize();
        (self.diffuse(n), self.specular(model, n, r, s))
    }
}

/// Renders the reference image from a G-buffer: `kd·D + ks·P` inside the
/// mask, `background` elsewhere. All cores; `progress` counts rows.
pub fn render_reference(
    scene: &Scene,
    g: &GBuffer,
    reference: &Reference,
    model: Model,
    background: &(dyn Fn(DVec3) -> [f32; 3] + Sync),
    progress: &dyn Progress,
) -> crate::image::Image {
    let rot = scene.env_from_world();
    let mut data = vec![[0.0f32; 3]; g.width * g.height];
    data.par_chunks_mut(g.width)
        .enumerate()
        .for_each(|(y, row)| {
            // A progress that can stop the work (Python's Ctrl-C) sees each
            // row start too: a row of a reference can take a second.
            progress.inc(0);
            for (x, px) in row.iter_mut().enumerate() {
                let i = y * g.width + x;
                *px = if g.mask[i] > 0.5 {
                    let (n, v, p) = g.point(i);
                    let (n, v) = (rot * n, rot * v);
                    if model.is_microfacet() {
                        let d = reference.diffuse(n);
                        let sp = reference.microfacet_specular(model, n, v, p.r, p.ks);
                        std::array::from_fn(|c| (p.kd[c] as f64 * d[c] + sp[c]) as f32)
                    } else {
                        let (d, sp) = reference.point(model, n, v, p.s);
                        std::array::from_fn(|c| (p.kd[c] as f64 * d[c] + p.ks[c] as f64 * sp[c]) as f32)
                    }
                } else {
                    let r = g.ray[i];
                    background(rot * DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64))
                };
            }
            progress.inc(1);
        });
    crate::image::Image {
        width: g.width,
        height: g.height,
        data,
    }
}

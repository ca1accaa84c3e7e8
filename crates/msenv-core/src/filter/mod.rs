//! The bake's filter core: `S(d, s)` from the pyramid, over the truncated
//! lobe, with vectorised weights (DESIGN §1.3–1.4, §2).
//!
//! For a lat-long level, a texel of row r, column c has direction
//! `ω = (sin θr sin φc, cos θr, −sin θr cos φc)`, so
//!
//! ```text
//! d·ω = cos θd cos θr + sin θd sin θr cos(φc − φd)
//!     = A_r + B_r cos φd · cos φc + B_r sin φd · sin φc
//! ```
//!
//! Per row the cap `d·ω ≥ x_min` is one azimuth interval (two at the seam),
//! found in closed form; per texel the weight costs two multiply-adds plus
//! `x^s` (see `lobe::fast_pow`), and the row's solid angle multiplies the
//! row's sum once. The kept weights are renormalised (`Σ w ΔΩ`), so a constant
//! environment gives exactly that constant (white furnace) at every level.
//!
//! Two evaluators, one file each: `texel` (S at one direction, the
//! reference evaluator, vectorised per row span) and `rows` (S on a whole
//! lat-long grid by tabulated row kernels, portable and register-blocked
//! AVX2; its polar rows by FFT, `polar_rows`, and Phong's other rows where
//! it pays by a separable kernel of low rank, `separable`). Domes are
//! `crate::dome`.

use crate::image::Image;
use crate::lobe;
use crate::pyramid::Pyramid;
use glam::DVec3;
use std::f64::consts::PI;

pub mod harmonics;
mod kernel;
mod kernel_map;
mod polar_rows;
mod rows;
mod separable;
mod texel;

pub use kernel::{Kernel, BROAD_SIGMA, RING_TEXELS_PER_K};
pub use kernel_map::{map_weight, KernelMap};
pub use rows::LatLongMap;
pub use texel::{eval_level, level_sums, normalise, Window};

/// The revision of what a bake computes from the same input and options,
/// bumped by every change that alters baked values: `bake-seq` fingerprints
/// its frames with it, so a resumed sequence rebakes the frames an older
/// filter made instead of mixing them with new ones. 1: broad Phong lobes
/// read finer levels (`lobe::LEVEL_SIGMA_MAX`, 2026-12-21). 2: cube levels
/// of 32² and less are fitted to the fetch (`cube_fit`, 2026-12-21). 3:
/// Phong row maps compute most rows by a separable kernel of low rank,
/// within the truncation's bound, on CPUs with AVX2 and FMA (elsewhere the
/// direct kernel, within that bound of them; `separable`, 2026-12-22). 4:
/// Phong row maps read levels splatted onto their texel centres with the
/// lobe sharpened by the splat's spread (`Pyramid::centred`,
/// `lobe::deblurred`), the volume by rows interpolates its shells by a
/// cubic in the lobe width, and every Phong volume is sharpened for its
/// trilinear fetch (`Volume::sharpen_for_trilinear`; 2026-12-23). 5: the
/// volume is evaluated by spherical harmonics by default (`harmonics`),
/// sharpened by `layout::SHARPEN_EXACT`, and a volume's voxel sums its
/// shells' samples before clamping at 0, not each (2026-12-23). 6: the
/// harmonics' shells of one grid are synthesised together
/// (`Harmonics::convolve_many`: the same sums in another order, within f32
/// rounding), and the GGX volume is sharpened for its trilinear fetch
/// (`ibl::GGX_VOLUME_SHARPEN`, 2026-12-24). 7: the GGX volume's default
/// r_min is 0.1486, the Phong volume's s_max as roughness (2026-12-24).
pub const FILTER_REVISION: u32 = 7;

/// How hard the filter works; the defaults come from measurement
/// (docs/PERFORMANCE.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterParams {
    /// Source texels per lobe standard deviation `σ = 1/√s`: the pyramid
    /// level read for shininess s is the coarsest with `π/H ≤ σ/k`, σ
    /// capped at `lobe::LEVEL_SIGMA_MAX` (`lobe::level_sigma`).
    pub texels_per_sigma: f64,
    /// Relative error budget for truncation; ε = tolerance·L_median/L_max.
    pub truncation_tolerance: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quality {
    Draft,
    Default,
    High,
}

impl Quality {
    pub fn params(self) -> FilterParams {
        match self {
            Quality::Draft => FilterParams { texels_per_sigma: 1.5, truncation_tolerance: 1e-2 },
            Quality::Default => FilterParams { texels_per_sigma: 2.5, truncation_tolerance: 1e-2 },
            Quality::High => FilterParams { texels_per_sigma: 4.0, truncation_tolerance: 1e-3 },
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Quality::Draft => "draft",
            Quality::Default => "default",
            Quality::High => "high",
        }
    }
}

/// The pyramid level read for shininess s, given the levels' heights
/// (finest first): the coarsest whose row spacing π/H is at most
/// σ(s)/k, k = `texels_per_sigma` — the lobe spans at least k texels —
/// with σ capped for broad lobes (`lobe::level_sigma`).
pub fn level_for(heights: impl IntoIterator<Item = usize>, texels_per_sigma: f64, s: f64) -> usize {
    level_for_sigma(heights, texels_per_sigma, lobe::level_sigma(s))
}

/// The pyramid level read for a lobe of angular width `sigma`
/// ([`Kernel::sigma`]): the coarsest whose row spacing is at most σ/k.
pub fn level_for_sigma(heights: impl IntoIterator<Item = usize>, texels_per_sigma: f64, sigma: f64) -> usize {
    let h_max = sigma / texels_per_sigma;
    let mut best = 0;
    for (i, h) in heights.into_iter().enumerate() {
        if PI / h as f64 <= h_max {
            best = i;
        }
    }
    best
}

/// Evaluates `S(d, s)` for any direction and shininess.
pub struct Filter {
    pub pyramid: Pyramid,
    pub params: FilterParams,
    /// Energy fraction ε dropped by truncation (chosen from the environment).
    pub energy_dropped: f64,
    /// Level 0's spherical-harmonic coefficients (`harmonics`), to the
    /// highest degree asked for yet; made on first use.
    harmonics: std::sync::Mutex<Option<std::sync::Arc<harmonics::Harmonics>>>,
}

/// Where the filter evaluates `S`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Evaluation {
    /// Directly at every output texel / voxel centre (power-centroid pyramid).
    TexelCentres,
    /// On the lat-long grid of the chosen pyramid level by tabulated row
    /// kernels, then resampled (Catmull-Rom) into the layout.
    RowKernels,
    /// At the vertices of a geodesic dome per level (vertex spacing σ/k),
    /// then interpolated linearly over the dome's triangles.
    Domes,
    /// On a lat-long grid per shininess by spherical harmonics
    /// (`harmonics`): the reference's own sum over level 0's texels, the
    /// lobe cut at a degree that holds it to 1e-7 of its peak (broad lobes
    /// to 1.5e-5 at s = 2, 2.5e-3 at s = 1: `harmonics::BROAD_DEGREE`);
    /// then resampled (Catmull-Rom) into the layout. Lobes the series
    /// cannot hold (s ≳ 2000, or a degree past a small source's width) by
    /// row kernels.
    Harmonics,
}

impl Evaluation {
    pub fn name(self) -> &'static str {
        match self {
            Evaluation::TexelCentres => "texel",
            Evaluation::RowKernels => "rows",
            Evaluation::Domes => "domes",
            Evaluation::Harmonics => "harmonics",
        }
    }
}

impl Filter {
    pub fn new(im: &Image, params: FilterParams) -> Self {
        Self { pyramid: Pyramid::new(im), params, energy_dropped: Self::energy_dropped_for(im, params), harmonics: Default::default() }
    }

    /// The truncation's dropped energy fraction ε for this environment
    /// (from its median and peak luminance), as `new` chooses it.
    pub fn energy_dropped_for(im: &Image, params: FilterParams) -> f64 {
        let mut lum: Vec<f32> = im.data.iter().map(|&c| crate::image::luminance(c)).collect();
        let l_max = lum.iter().cloned().fold(0.0f32, f32::max) as f64;
        let mid = lum.len() / 2;
        let l_median = if lum.is_empty() { 0.0 } else { *lum.select_nth_unstable_by(mid, f32::total_cmp).1 as f64 };
        lobe::energy_bound_for(params.truncation_tolerance, l_median, l_max)
    }

    /// Level 0's spherical-harmonic coefficients to at least `degree`
    /// (kept: a bake that will ask for several degrees asks for the highest
    /// first). Not computed under the lock: the analysis is a rayon job,
    /// and a worker waiting for the lock could steal a task that takes it
    /// (rayon#1251; `shared.rs`). Two threads asking at once both compute.
    pub fn harmonics(&self, degree: usize) -> std::sync::Arc<harmonics::Harmonics> {
        let lock = || self.harmonics.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(h) = lock().as_ref().filter(|h| h.l_max() >= degree) {
            return h.clone();
        }
        let h = std::sync::Arc::new(harmonics::Harmonics::new(&self.pyramid.levels[0], degree));
        let mut cell = lock();
        if cell.as_ref().is_none_or(|old| old.l_max() < degree) {
            *cell = Some(h.clone());
        }
        h
    }

    /// `S(·, s)` on a lat-long grid by spherical harmonics
    /// (`harmonics::Plan::phong`: the grid's size is the plan's); `None`
    /// for a lobe too sharp for `harmonics::MAX_DEGREE`, or whose degree
    /// reaches level 0's width (a small source: orders m ≥ W alias onto
    /// the constant's, and the discrete furnace would need them too).
    pub fn harmonics_map(&self, s: f64) -> Option<LatLongMap> {
        let plan = self.harmonics_plan(s)?;
        let sh = self.harmonics(plan.degree());
        Some(LatLongMap { image: sh.convolve(&plan.zonal, plan.width, plan.height) })
    }

    /// [`Filter::harmonics_map`] of each of `shininesses`, the lobes
    /// that share a grid synthesised together
    /// ([`harmonics::Harmonics::convolve_many`]), as many at a time as keep
    /// the products' sums (`2 · 6 · rows/2 · orders` numbers per lobe:
    /// 0.8 MB at 256×128 to degree 127, 2.2 MB at 512×256 to degree 181)
    /// within `HARMONICS_BATCH_BYTES`, at least one.
    pub fn harmonics_maps(&self, shininesses: &[f64]) -> Vec<Option<LatLongMap>> {
        const HARMONICS_BATCH_BYTES: usize = 4 << 20;
        let plans: Vec<Option<harmonics::Plan>> = shininesses.iter().map(|&s| self.harmonics_plan(s)).collect();
        let mut maps: Vec<Option<LatLongMap>> = plans.iter().map(|_| None).collect();
        let Some(degree) = plans.iter().flatten().map(|p| p.degree()).max() else {
            return maps;
        };
        let sh = self.harmonics(degree);
        let mut i = 0;
        while i < plans.len() {
            let Some(first) = &plans[i] else {
                i += 1;
                continue;
            };
            let size = (first.width, first.height);
            let mut j = i + 1;
            let bytes = |degree: usize| 2 * 6 * first.height.div_ceil(2) * (degree + 1) * std::mem::size_of::<f64>();
            let mut batch_degree = first.degree();
            while let Some(p) = plans.get(j).and_then(|p| p.as_ref()).filter(|p| (p.width, p.height) == size) {
                let top = batch_degree.max(p.degree());
                if (j + 1 - i) * bytes(top) > HARMONICS_BATCH_BYTES {
                    break;
                }
                batch_degree = top;
                j += 1;
            }
            let zonals: Vec<&[f64]> = plans[i..j].iter().flatten().map(|p| p.zonal.as_slice()).collect();
            for (map, image) in maps[i..j].iter_mut().zip(sh.convolve_many(&zonals, size.0, size.1)) {
                *map = Some(LatLongMap { image });
            }
            i = j;
        }
        maps
    }

    fn harmonics_plan(&self, s: f64) -> Option<harmonics::Plan> {
        harmonics::Plan::phong(s, harmonics::GRID_TEXELS_PER_SIGMA).filter(|p| p.degree() < self.pyramid.levels[0].width)
    }

    /// The highest degree `harmonics_map` reads for any of `shininesses`
    /// (to analyse once, before the maps); `None` if it reads none.
    pub fn harmonics_degree(&self, shininesses: impl IntoIterator<Item = f64>) -> Option<usize> {
        shininesses.into_iter().filter_map(|s| self.harmonics_plan(s)).map(|p| p.degree()).max()
    }

    /// The pyramid level read for shininess s.
    pub fn level_for(&self, s: f64) -> usize {
        level_for(self.pyramid.levels.iter().map(|l| l.height), self.params.texels_per_sigma, s)
    }

    /// `S(d, s)`; `d` need not be unit.
    pub fn eval(&self, d: DVec3, s: f64) -> [f32; 3] {
        let level = &self.pyramid.levels[self.level_for(s)];
        let x_min = lobe::truncation_cos(s, self.energy_dropped);
        eval_level(level, d.normalize(), s, x_min)
    }

    /// `P(d) = ∫ L(ω) K(d·ω) dω` for any [`Kernel`] (Phong's is `S(d, s)`,
    /// and gives the same bits as [`Filter::eval`]); `d` need not be unit.
    ///
    /// A kernel without a long tail is read from one level over its
    /// truncation cap. GGX is read whole (no truncation) as a disk at the
    /// level its width asks for and rings of doubling radius at ever
    /// coarser levels ([`Kernel::ring_texels`]), the levels' shares a soft
    /// partition of the kernel ([`Window`]: linear ramps in `1 − d·ω`, so
    /// a coarse texel straddling a ring's edge is weighted smoothly, not
    /// counted whole or dropped); the weights of every ring are summed
    /// before the one normalisation, so a constant environment stays exact.
    pub fn eval_kernel(&self, d: DVec3, kernel: &Kernel) -> [f32; 3] {
        self.eval_kernel_cut(d, kernel, self.truncation_cos(kernel))
    }

    /// The cosine below which `eval_kernel` drops texels for this filter's
    /// ε (`Kernel::truncation_cos`; Charlie's and Lambert's bisect their
    /// closed-form energy, so a bake computes it once per level).
    pub fn truncation_cos(&self, kernel: &Kernel) -> f64 {
        kernel.truncation_cos(self.energy_dropped)
    }

    /// `eval_kernel` with the truncation cosine given (from
    /// [`Filter::truncation_cos`] for the same kernel).
    pub fn eval_kernel_cut(&self, d: DVec3, kernel: &Kernel, x_min: f64) -> [f32; 3] {
        let d = d.normalize();
        let levels = &self.pyramid.levels;
        let parts = self.kernel_parts(kernel, x_min);
        let mut acc = [0.0f64; 4];
        for &(l, window) in &parts {
            let part = level_sums(&levels[l], d, kernel, x_min, &window);
            for (a, p) in acc.iter_mut().zip(part) {
                *a += p;
            }
        }
        texel::normalise(&levels[parts[0].0], d, acc)
    }

    /// The pyramid levels `eval_kernel` reads a kernel from, finest first,
    /// each with its share of the kernel (see there): one level over the
    /// whole cap, or for a kernel with rings ([`Kernel::ring_texels`]) a
    /// disk and rings of doubling radius at ever coarser levels. The GPU
    /// bake computes the same parts in WGSL (msenv-gpu's `bake.wgsl`,
    /// checked against this by its tests).
    pub fn kernel_parts(&self, kernel: &Kernel, x_min: f64) -> Vec<(usize, Window)> {
        let levels = &self.pyramid.levels;
        let k = self.params.texels_per_sigma;
        let l0 = level_for_sigma(levels.iter().map(|l| l.height), k, kernel.sigma());
        let Some(reach) = kernel.ring_texels(k) else {
            return vec![(l0, Window::WHOLE)];
        };
        // Level l reads out to T_l = reach·π/H_l; its share falls to 0 over
        // [T_l/2, T_l], where the next (twice coarser) level's rises to 1.
        let theta_c = x_min.clamp(-1.0, 1.0).acos();
        let broad_h = kernel::BROAD_SIGMA / k;
        let q_of = |theta: f64| 1.0 - theta.min(PI).cos();
        let mut parts = vec![];
        let mut rise = None;
        for (l, level) in levels.iter().enumerate().skip(l0) {
            let t = reach * PI / level.height as f64;
            // Rings stop coarsening at the level a broad lobe reads
            // (`kernel::BROAD_SIGMA`): coarser texels straddle the horizon's
            // kink in the weight.
            let coarsest = l + 1 == levels.len() || PI / levels[l + 1].height as f64 > broad_h;
            let last = coarsest || 0.5 * t >= theta_c;
            let fall = (!last).then(|| (q_of(0.5 * t), q_of(t)));
            parts.push((l, Window { rise, fall }));
            if last {
                break;
            }
            rise = fall;
        }
        parts
    }
}

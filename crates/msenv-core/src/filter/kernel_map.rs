//! A kernel's prefilter `P(d) = ∫ L(ω) K(d·ω) dω` on lat-long grids by row
//! kernels: the fast path of the microfacet maps, as `latlong_map` is
//! Phong's.
//!
//! `Filter::eval_kernel` reads a kernel from one pyramid level or, for GGX,
//! from a disk and rings at ever coarser levels, each level's share a
//! window of the kernel (`Filter::kernel_parts`). Each share is a radial
//! filter of `x = d·ω` alone, so on its level's lat-long grid it is a sum
//! of circular convolutions along rows (`rows`): computed once for the whole
//! grid, by the direct row kernels where the cap is small and by FFT along
//! the row where it covers whole rows (the hemisphere GGX's last ring reads,
//! Charlie's horizon band, the cosine). A texel of the map then reads each
//! share's grid (Catmull-Rom) and normalises by the interpolated weights.
//!
//! **Exactness kept.** Each grid holds the un-normalised sums `Σ w ΔΩ L`
//! beside `Σ w ΔΩ` (the row's, the same along it); both are interpolated
//! with the same weights and summed over the shares before the one
//! division, so a constant environment comes back that constant to f32
//! rounding (white furnace) at any direction, as from `eval_kernel`.
//!
//! **What it gives up.** `eval_kernel` reads coarse levels at their texels'
//! power centroids; a grid must use texel centres (a centroid per texel
//! breaks the shift invariance the row kernels rest on), so a bright source
//! smaller than a texel is placed at its texel's centre, and the map is
//! resampled rather than evaluated where the output texel is. Both are
//! measured against the exact prefilter integral (docs/PERFORMANCE.md,
//! "GGX by row kernels"); the texel evaluation stays the reference.

use super::rows::{is_polar_row, polar_band, row_map, Radial, Rows};
use super::texel::Window;
use super::{Filter, Kernel};
use crate::pyramid::Level;
use crate::sample::sample_latlong_uv;
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;

/// A kernel's prefilter on the lat-long grids of the levels it reads.
pub struct KernelMap {
    parts: Vec<Part>,
}

/// One level's share of the kernel on that level's grid.
struct Part {
    width: usize,
    height: usize,
    /// Per texel: `Σ w ΔΩ L` (RGB) and the row's `Σ w ΔΩ`.
    data: Vec<[f32; 4]>,
}

impl Filter {
    /// `P(·)` for `kernel` on the grids of the levels `eval_kernel` reads
    /// it from, each share by row kernels (see the module notes).
    pub fn kernel_map(&self, kernel: &Kernel) -> KernelMap {
        let x_min = self.truncation_cos(kernel);
        self.map_of_parts(kernel, x_min, self.kernel_parts(kernel, x_min))
    }

    /// [`kernel_map`](Self::kernel_map) with a hole around the axis: the
    /// first share (the finest level's, which holds the lobe's peak) is
    /// multiplied by a rise from 0 at `q = hole.0` to 1 at `hole.1` (`q = 1 −
    /// d·ω`), the other shares are unchanged. Also returns the first
    /// share's own window: whoever fills the hole weighs it by `(1 −
    /// rise(q))·window(q)` (and the kernel by [`map_weight`]), so the two
    /// together are the kernel (`sharp`'s exact near part).
    /// [`KernelMap::sums_uv`] gives the unnormalised sums to add the hole's to.
    pub fn kernel_map_holed(&self, kernel: &Kernel, hole: (f64, f64)) -> (KernelMap, Window) {
        let x_min = self.truncation_cos(kernel);
        let mut parts = self.kernel_parts(kernel, x_min);
        let first = parts[0].1;
        // The first share never rises (`kernel_parts`); a hole inside a
        // share that did would need the product of the two.
        assert!(first.rise.is_none(), "the finest share has no rise");
        parts[0].1 = Window { rise: Some(hole), ..first };
        (self.map_of_parts(kernel, x_min, parts), first)
    }

    /// The map of `kernel` cut at `x_min` over the given shares.
    fn map_of_parts(&self, kernel: &Kernel, x_min: f64, parts: Vec<(usize, Window)>) -> KernelMap {
        // The shares in parallel (each is parallel over its rows, too): a
        // share's serial set-up then overlaps another's rows.
        let parts = parts
            .into_par_iter()
            .map(|(l, window)| {
                let level = &self.pyramid.levels[l];
                let cap = window.x_min(x_min);
                // The weight with its variant chosen here, not per tap, so
                // the tap loop vectorises (the same as `map_weight`).
                match kernel {
                    Kernel::Ggx(g) => part(level, cap, &window, |x| g.weight(x)),
                    _ => part(level, cap, &window, |x| kernel.kernel(x)),
                }
            })
            .collect();
        KernelMap { parts }
    }

    /// Whether a kernel map costs less than evaluating `texels` directions
    /// one by one (`eval_kernel_cut` with this `x_min`): when the texels
    /// together would read more source texels than the map's grids hold,
    /// `MAP_COST` times over (a map costs about that many texel reads per
    /// grid texel it computes, measured; docs/PERFORMANCE.md).
    pub fn kernel_map_pays(&self, kernel: &Kernel, x_min: f64, texels: usize) -> bool {
        let mut per_texel = 0.0;
        let mut grid = 0.0;
        for (l, window) in self.kernel_parts(kernel, x_min) {
            let level = &self.pyramid.levels[l];
            let cap = window.x_min(x_min).clamp(-1.0, 1.0);
            // Texels in the cap: its solid angle over a texel's.
            let texel_solid_angle = 4.0 * PI / (level.width * level.height) as f64;
            per_texel += 2.0 * PI * (1.0 - cap) / texel_solid_angle;
            grid += (level.width * level.height) as f64;
        }
        texels as f64 * per_texel > MAP_COST * grid
    }
}

/// The weight a kernel map's shares sum at `x = d·ω`: the kernel, GGX's
/// without its constant normalisation (every share drops the same factor,
/// and the sums are normalised by the kept weights). Whoever adds sums to a
/// map's ([`KernelMap::sums_uv`]) weighs by this.
pub fn map_weight(kernel: &Kernel, x: f64) -> f64 {
    match kernel {
        Kernel::Ggx(g) => g.weight(x),
        _ => kernel.kernel(x),
    }
}

/// One share of a kernel (`weight` times `window`, over `x ≥ cap`) on the
/// grid of `level`, by row kernels.
fn part(level: &Level, cap: f64, window: &Window, weight: impl Fn(f64) -> f64 + Sync) -> Part {
    let ramps = window.ramps_f64();
    let radial = Radial::new(|x: f64| if x >= cap { weight(x) * Window::share_at(ramps, 1.0 - x) } else { 0.0 }, cap);
    // Rows near the poles by FFT, or every row for a broad cap.
    let polar = polar_band(radial.theta_c).unwrap_or(PI);
    let (w, h) = (level.width, level.height);
    let (sums, wsums) = row_map(level, &radial, |i| is_polar_row(i, h, polar), |_| false, Rows::Raw, true);
    let data = sums.data.iter().enumerate().map(|(k, p)| [p[0], p[1], p[2], wsums[k / w] as f32]).collect();
    Part { width: w, height: h, data }
}

/// Texel reads a kernel map costs per grid texel (`Filter::kernel_map_pays`):
/// the break-even measured on courtyard (`ggx_rows` example, 2 cores,
/// 2026-12-21): a 16² GGX level (r = 4/7: map 0.008 s, texels 0.023 s,
/// 25 M texel reads over a 32 k-texel grid: ~270) and a 16² Charlie level
/// (map 0.107 s, texels 0.18 s: ~450); 8² levels stay texel by texel.
const MAP_COST: f64 = 400.0;

impl KernelMap {
    /// `P(d)`, `d` any non-zero vector: each share's grid read bicubically
    /// (`sample::sample_latlong_uv`), the sums over the shares divided.
    /// `None` where the interpolated weights vanish (a lobe far sharper than
    /// its level, on images a few texels high): evaluate directly there.
    pub fn sample(&self, d: DVec3) -> Option<[f32; 3]> {
        let (u, v) = crate::dir::latlong_uv(d);
        self.sample_uv(u, v)
    }

    /// `sample` at the lat-long texture coordinates of the direction
    /// (`dir::latlong_uv`), for callers that read several maps in one
    /// direction.
    pub fn sample_uv(&self, u: f64, v: f64) -> Option<[f32; 3]> {
        let acc = self.sums_uv(u, v);
        (acc[3] > 0.0).then(|| {
            let inv = 1.0 / acc[3];
            [acc[0], acc[1], acc[2]].map(|v| (v * inv).max(0.0) as f32)
        })
    }

    /// The sums `sample_uv` divides: `[Σ w ΔΩ L (RGB), Σ w ΔΩ]` over the
    /// shares, each share's grid read bicubically at `(u, v)`.
    pub fn sums_uv(&self, u: f64, v: f64) -> [f64; 4] {
        let mut acc = [0.0f64; 4];
        for p in &self.parts {
            let v = sample_latlong_uv(&p.data, p.width, p.height, u, v);
            for (a, v) in acc.iter_mut().zip(v) {
                *a += v as f64;
            }
        }
        acc
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.parts.iter().map(|p| p.data.len() * 16).sum()
    }
}

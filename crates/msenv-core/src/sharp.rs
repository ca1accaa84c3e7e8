//! The GGX volume's sharp band: lat-long layers prefiltered at the
//! roughness values between the mirror and the volume, for materials the
//! volume's shells are too coarse to hold (issue 12).
//!
//! A 128³ volume's outer shell has about 400 voxels around its equator,
//! 0.9° apart: a lobe narrower than a voxel or two cannot be stored there,
//! so the volume ends at `r_min` (`ibl::RoughnessRadius`) and, until this
//! module, the fast path blended the panorama (the mirror) into that shell.
//! Against the exact prefilter integral that blend was up to 16 % off in
//! median at r = 0.09 under a sun (docs/PERFORMANCE.md, "The references for
//! lobes narrower than a texel"): a blend of a δ and a lobe of α = 0.022
//! stands in for no lobe between them.
//!
//! **The ladder.** `count` layers at the panorama's lat-long resolution
//! (at most `max_width` wide: a coarser grid above that, still baked from
//! the full panorama), layer k
//! the GGX prefilter `P(d) = ∫ L̃ D(h)(d·ω)⁺ dω / ∫ D(h)(d·ω)⁺ dω` at
//! roughness `r_k` ([`RungSchedule::roughness`], geometric from `r_first`
//! to `r_top`), `L̃` the panorama's bilinear reconstruction (what the
//! mirror and the background show; the references' `near_field`). A read
//! at `r` in `[r_first, r_top]` is bilinear in each of the two layers
//! around it and linear in `α² = r⁴` between them ([`RungSchedule::layer`];
//! msenv-gpu's `render.wgsl` reads the same layers by hand, since a GPU
//! filters within an array layer, not between layers). Below
//! `r_first` the split sum blends the mirror into layer 0 (linear in α²,
//! [`blend`]); from `r_top` on it reads the volume.
//!
//! **What it cannot hold.** A layer is exact at its texel centres (to
//! 0.002–0.025 % median on courtyard) and read bilinearly between them. For
//! r ≲ 0.05 on 1024×512 the lobe is a fraction of a texel wide, and what it
//! changes in the reconstruction sits on the reconstruction's kinks along
//! texel edges and in a sun's halo from the lobe's tails. So reads between
//! centres miss by 0.3–0.6 % median there, with p99 of 10–25 % next to the
//! sun (docs/PERFORMANCE.md, "The sharp ladder"; layers twice as fine did
//! little at the lowest rungs, measured there).
//!
//! **The bake of a layer.** The filter's kernel maps sum a lobe over texel
//! centres, which is not its integral once the lobe is narrower than about
//! three texels (`near_field::NARROW`): at r = 0.05 on 1024×512 the texel
//! sum of a constant is 0.94–1.08. So for a narrow rung the kernel is
//! split around its axis by a linear ramp `ρ(q)` in `q = 1 − d·ω`, 0 out to
//! `θ = HOLE_START` texel pitches and 1 from `HOLE_END` on:
//! - the far part `ρ·K`, by the kernel map with a hole
//!   (`Filter::kernel_map_holed`), its sums read at the layer's texel
//!   centres;
//! - the near part `(1 − ρ)·K`, integrated over the bilinear reconstruction
//!   by the near field's polar rule (`NearField::with_cap`, out to
//!   `HOLE_END`). Along a lat-long row every texel's near part is the first
//!   one's turned by whole columns, so the nodes are laid out once per row
//!   as a stencil of texel weights (each node's bilinear weights on the
//!   four texels around it), and the stencil is then run along the row.
//!
//! Both parts' weighted sums and weights are added before the one division,
//! so a constant environment comes back that constant (tested). Why by
//! hand: it is the reference's own quadrature, run as a filter; no library
//! prefilters a bilinear spherical image with a lobe narrower than its
//! texels.

use crate::dir;
use crate::filter::{Filter, Kernel, Window};
use crate::image::Image;
use crate::microfacet::{Alpha, LobeError};
use crate::near_field::{Grid, NearField};
use crate::progress::Progress;
use glam::DVec3;
use rayon::prelude::*;

/// The rungs of the ladder: `count` roughness values geometric from
/// `r_first` to `r_top`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RungSchedule {
    pub count: usize,
    pub r_first: f64,
    pub r_top: f64,
}

/// Where the near part ends and the map's hole begins to close, in texel
/// pitches of the source: the ramp from `HOLE_START` to `HOLE_END`.
pub const HOLE_START: f64 = 3.0;
pub const HOLE_END: f64 = 6.0;
/// The near part's nodes, as a share of the references' density
/// (`NearField::with_cap`): at 0.25 a texel two texels from a 4000× brighter
/// one missed the exact integral by 2·10⁻² (`layers_match_the_exact_integral`),
/// at 0.5 by less than 10⁻³. A hole from 2 to 4 texels was tried too: the
/// point sum then takes a bright texel's share where the lobe's tail is
/// steep (1.5·10⁻² there).
pub const NODE_DENSITY: f64 = 0.5;

impl RungSchedule {
    /// Checks the schedule: at least 2 rungs, `0 < r_first < r_top ≤ 1`.
    pub fn check(&self) -> Result<(), String> {
        if self.count < 2 || self.count > 64 {
            return Err(format!("a sharp ladder holds 2 to 64 layers (got {})", self.count));
        }
        if !(self.r_first > 0.0 && self.r_first < self.r_top && self.r_top <= 1.0) {
            return Err(format!("a sharp ladder spans 0 < r_first < r_top ≤ 1 (got {} … {})", self.r_first, self.r_top));
        }
        Ok(())
    }

    /// The roughness of layer `k`: `r_first·(r_top/r_first)^{k/(count−1)}`.
    pub fn roughness(&self, k: usize) -> f64 {
        if k + 1 >= self.count {
            return self.r_top;
        }
        self.r_first * (self.r_top / self.r_first).powf(k as f64 / (self.count - 1) as f64)
    }

    /// The fractional layer a read at roughness `r` takes, `r` clamped to
    /// `[r_first, r_top]`: `k + t` with `r_k ≤ r ≤ r_{k+1}` and `t` linear in
    /// `α² = r⁴` between them ([`blend`]). msenv-gpu's `maps.wgsl` has the
    /// same formula, checked against this by its tests.
    pub fn layer(&self, r: f64) -> f64 {
        let rc = r.clamp(self.r_first, self.r_top);
        let last = (self.count - 1) as f64;
        let x = ((rc / self.r_first).ln() / (self.r_top / self.r_first).ln() * last).clamp(0.0, last);
        let k = (x.floor() as usize).min(self.count - 2);
        k as f64 + blend(rc, self.roughness(k), self.roughness(k + 1))
    }
}

/// The weight of the rougher of two lobes `r_a < r_b` that a read at `r`
/// blends in: linear in `α² = r⁴`, clamped to [0, 1]; the split sum blends
/// the mirror (`r_a = 0`) into the first layer by it too.
///
/// Why α² and not α: a lobe's prefilter departs from what it filters by
/// its spread, which is second order in its width (for a lobe narrower than
/// the texels, its tails' share grows as α²). Measured on courtyard, 80
/// directions per roughness, 12 rungs from 0.035 to 0.17 (msenv-io's
/// `examples/sharp_ladder`): the mirror's blend at r = 0.01 / 0.02 went from
/// 0.121 % / 0.596 % median (linear in α) to 0.010 % / 0.105 %, and the
/// pooled band from 0.151 % / 12.9 % (median / p99) to 0.121 % / 8.97 %.
pub fn blend(r: f64, r_a: f64, r_b: f64) -> f64 {
    let (a, b) = (r_a.powi(4), r_b.powi(4));
    if b <= a {
        return 1.0;
    }
    ((r.powi(4) - a) / (b - a)).clamp(0.0, 1.0)
}

impl RungSchedule {
    /// The default ladder: 12 rungs from r = 0.035 to 0.17, consecutive α
    /// 1.33× apart (docs/PERFORMANCE.md, "The sharp ladder"). Below 0.035 the
    /// mirror is blended in; from 0.17 on the volume holds the lobe well
    /// (0.1 % median at r = 0.17–0.25 on courtyard, against 0.4 % at its
    /// outer shell, r = 0.149).
    pub const DEFAULT: RungSchedule = RungSchedule { count: 12, r_first: 0.035, r_top: 0.17 };
}

/// The widest layers the default ladder bakes: a 2048×1024 panorama's
/// ladder is 1024×512, baked from the full panorama (12 layers of
/// 1024×512 are 72 MiB in RGB f32 and 48 MiB on a GPU in f16; at 2048
/// they would be 4× that).
pub const MAX_WIDTH: usize = 1024;

impl RungSchedule {
    /// The rungs a material no sharper than `r` reads: from the last rung at
    /// or below `r` to the top (the same rungs, so the same layers), the
    /// whole ladder for `r ≤ r_first`, and none (`None`) from `r_top` on.
    /// A scene's maps bake only these (`Scene::min_roughness`): the demo's
    /// bunny, r ≥ 0.149, needs 2 of the 12 layers.
    pub fn from_roughness(&self, r: f64) -> Option<RungSchedule> {
        if r >= self.r_top {
            return None;
        }
        let k0 = (0..self.count - 1).rev().find(|&k| self.roughness(k) <= r).unwrap_or(0);
        Some(RungSchedule { count: self.count - k0, r_first: self.roughness(k0), r_top: self.r_top })
    }
}

/// The lobe's prefilter on lat-long layers (module notes).
#[derive(Clone, Debug)]
pub struct SharpLadder {
    pub schedule: RungSchedule,
    /// One `width × height` lat-long per rung, rung 0 first.
    pub layers: Vec<Image>,
}

impl SharpLadder {
    /// The layers' size for a `w × h` lat-long source: halved (as the
    /// pyramid halves) while wider than `max_width`; a side that cannot be
    /// halved exactly on the way stops the halving, and a size still wider
    /// than `max_width` is then scaled to `max_width` wide (its layers keep
    /// the source's aspect and are baked by the kernel map alone, without
    /// the exact near part, which needs whole source texels per layer
    /// texel: at such a size the source's texels are far finer than the
    /// layers' anyway).
    pub fn layer_size(w: usize, h: usize, max_width: usize) -> (usize, usize) {
        let max_width = max_width.max(2);
        let (mut w2, mut h2) = (w, h);
        while w2 > max_width && w2 % 2 == 0 && h2 % 2 == 0 && h2 >= 2 {
            (w2, h2) = (w2 / 2, h2 / 2);
        }
        if w2 > max_width {
            return (max_width, ((h as f64 * max_width as f64 / w as f64).round() as usize).max(1));
        }
        (w2, h2)
    }

    /// Bakes every layer from `filter`'s pyramid (its level 0 is the
    /// source; all cores). Progress: one unit per layer texel.
    pub fn bake(filter: &Filter, schedule: RungSchedule, max_width: usize, progress: &dyn Progress) -> Result<Self, String> {
        schedule.check()?;
        let src = &filter.pyramid.levels[0];
        let (w, h) = Self::layer_size(src.width, src.height, max_width);
        let mut layers = Vec::with_capacity(schedule.count);
        for k in 0..schedule.count {
            let r = schedule.roughness(k);
            let kernel = Kernel::ggx(Alpha(r * r)).map_err(|e: LobeError| e.to_string())?;
            layers.push(bake_layer(filter, &kernel, w, h, progress));
        }
        Ok(Self { schedule, layers })
    }

    /// Units of work [`bake`](Self::bake) reports for a `w × h` source: its
    /// layers' texels.
    pub fn work_units(w: usize, h: usize, schedule: RungSchedule, max_width: usize) -> u64 {
        let (lw, lh) = Self::layer_size(w, h, max_width);
        (lw * lh * schedule.count) as u64
    }

    /// `P(d, r)`, `r` clamped to `[r_first, r_top]`: the two layers around
    /// [`RungSchedule::layer`] read bilinearly (`sample_latlong_bilinear`),
    /// linear between them.
    pub fn sample(&self, d: DVec3, r: f64) -> [f32; 3] {
        let z = self.schedule.layer(r);
        let k = (z.floor() as usize).min(self.layers.len() - 1);
        let t = (z - k as f64) as f32;
        let a = crate::sample::sample_latlong_bilinear(&self.layers[k], d);
        if t == 0.0 || k + 1 >= self.layers.len() {
            return a;
        }
        let b = crate::sample::sample_latlong_bilinear(&self.layers[k + 1], d);
        std::array::from_fn(|c| a[c] + t * (b[c] - a[c]))
    }

}

/// A row's near-part stencil: (source row, source column, weight) of each
/// texel its first texel reads, and the weights' sum.
type RowStencil = (Vec<(usize, usize, f32)>, f64);

/// One layer: `kernel`'s prefilter at the texel centres of a `w × h`
/// lat-long, the near part exact over the bilinear reconstruction where
/// the kernel is narrow (module notes), else the kernel map alone.
fn bake_layer(filter: &Filter, kernel: &Kernel, w: usize, h: usize, progress: &dyn Progress) -> Image {
    let src = &filter.pyramid.levels[0];
    let (sw, sh) = (src.width, src.height);
    let grid = Grid { pitch: (std::f64::consts::PI / sh as f64).max(std::f64::consts::TAU / sw as f64), latlong_columns: Some(sw) };
    let centre_uv = |x: usize, y: usize| ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
    let mut out = Image::filled(w, h, [0.0; 3]);
    // The near part where the lobe is narrow, the layers take whole source
    // texels, and the hole fits in a hemisphere (a panorama a few texels
    // high has a pitch of π/6 or more: its ramp would be empty).
    let narrow = crate::near_field::peak_sigma(kernel).is_some_and(|sigma| sigma < crate::near_field::NARROW * grid.pitch);
    let fits = HOLE_END * grid.pitch < std::f64::consts::FRAC_PI_2;
    if !(narrow && fits && sw % w == 0 && sh % h == 0 && sw / w == sh / h) {
        let map = filter.kernel_map(kernel);
        out.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, p) in row.iter_mut().enumerate() {
                let (u, v) = centre_uv(x, y);
                *p = map.sample_uv(u, v).unwrap_or_else(|| filter.eval_kernel(dir::latlong_texel_dir(x, y, w, h), kernel));
            }
            progress.inc(w as u64);
        });
        return out;
    }
    let cos_at = |texels: f64| (texels * grid.pitch).min(std::f64::consts::FRAC_PI_2).cos();
    let hole = (1.0 - cos_at(HOLE_START), 1.0 - cos_at(HOLE_END));
    // The finest share reads the source for a 2:1 panorama; for another
    // aspect it may read level 1 (its pitch is taken from the rows there),
    // and the partition still sums to the kernel (the near part reads the
    // source's reconstruction either way).
    let (map, first) = filter.kernel_map_holed(kernel, hole);
    let nodes = NearField::with_cap(kernel.sigma(), grid, HOLE_END, NODE_DENSITY);
    let first_ramps = first.ramps_f64();
    let ramp = Window { rise: Some(hole), fall: None }.ramps_f64();
    // The kernel's weight as the map weighs it.
    let weight = |x: f64| crate::filter::map_weight(kernel, x);
    let m = sw / w;
    // The stencil of output row y, that of its texel (0, y): source texel
    // weights by row and column, gathered on a dense strip of the rows the
    // cap touches (a cap near a pole spans whole rows).
    let stencil_of = |y: usize| -> RowStencil {
        let d = dir::latlong_texel_dir(0, y, w, h);
        let (mut y_lo, mut y_hi) = (usize::MAX, 0usize);
        let mut nodes_uv: Vec<(f64, f64, f64)> = Vec::new();
        let mut w_near = 0.0f64;
        nodes.for_each_node(d, |o, da| {
            let x = d.dot(o);
            let q = 1.0 - x;
            let k = weight(x) * Window::share_at(first_ramps, q) * (1.0 - Window::share_at(ramp, q)) * da;
            if k <= 0.0 {
                return;
            }
            w_near += k;
            let (u, v) = dir::latlong_uv(o);
            let fy = v * sh as f64 - 0.5;
            let y0 = fy.floor().clamp(0.0, sh as f64 - 1.0) as usize;
            y_lo = y_lo.min(y0);
            y_hi = y_hi.max((y0 + 1).min(sh - 1));
            nodes_uv.push((u, fy, k));
        });
        let mut stencil: Vec<(usize, usize, f32)> = Vec::new();
        if y_lo <= y_hi {
            let rows = y_hi - y_lo + 1;
            let mut strip = vec![0.0f64; rows * sw];
            for &(u, fy, k) in &nodes_uv {
                let fx = u * sw as f64 - 0.5;
                let (x0, y0) = (fx.floor(), fy.floor());
                let (tx, ty) = (fx - x0, fy - y0);
                let (x0, y0) = (x0 as i64, y0 as i64);
                for (dy, wy) in [(0, 1.0 - ty), (1, ty)] {
                    let yy = (y0 + dy).clamp(0, sh as i64 - 1) as usize - y_lo;
                    for (dx, wx) in [(0, 1.0 - tx), (1, tx)] {
                        strip[yy * sw + (x0 + dx).rem_euclid(sw as i64) as usize] += k * wx * wy;
                    }
                }
            }
            for (i, &k) in strip.iter().enumerate() {
                if k != 0.0 {
                    stencil.push((y_lo + i / sw, i % sw, k as f32));
                }
            }
        }
        (stencil, w_near)
    };
    // Rows mirrored about the equator have mirrored stencils (the lat-long
    // grid is symmetric): the upper half's serve the lower half's.
    let half = h.div_ceil(2);
    let stencils: Vec<RowStencil> = (0..half).into_par_iter().map(stencil_of).collect();
    out.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (upper, mirrored) = if y < half { (y, false) } else { (h - 1 - y, true) };
        let (stencil, w_near) = &stencils[upper];
        let w_near = *w_near;
        let flip = |yy: usize| if mirrored { sh - 1 - yy } else { yy };
        // The stencil along the row: texel x reads column xx + m·x (planar
        // sums, so the runs vectorise).
        let mut acc = [vec![0.0f32; w], vec![0.0f32; w], vec![0.0f32; w]];
        for &(yy, xx, k) in stencil {
            let base = flip(yy) * sw;
            let planes = [&src.r[base..base + sw], &src.g[base..base + sw], &src.b[base..base + sw]];
            // Two runs, before and after the wrap (m·w = sw: one wrap at
            // most), so no modulo in the loop.
            let split = (sw - xx).div_ceil(m);
            let wrapped = xx + m * split - sw;
            for (a, plane) in acc.iter_mut().zip(planes) {
                if m == 1 {
                    for (a, l) in a[..split].iter_mut().zip(&plane[xx..]) {
                        *a += k * l;
                    }
                    for (a, l) in a[split..].iter_mut().zip(plane) {
                        *a += k * l;
                    }
                } else {
                    for (a, l) in a[..split].iter_mut().zip(plane[xx..].iter().step_by(m)) {
                        *a += k * l;
                    }
                    for (a, l) in a[split..].iter_mut().zip(plane[wrapped..].iter().step_by(m)) {
                        *a += k * l;
                    }
                }
            }
        }
        for (x, p) in row.iter_mut().enumerate() {
            let (u, v) = centre_uv(x, y);
            let far = map.sums_uv(u, v);
            let total = w_near + far[3];
            *p = std::array::from_fn(|c| if total > 0.0 { ((acc[c][x] as f64 + far[c]) / total).max(0.0) as f32 } else { 0.0 });
        }
        progress.inc(w as u64);
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Environment;
    use crate::filter::Quality;
    use crate::progress::NoProgress;
    use crate::reference::ExactReference;
    use crate::rng::SplitMix64;

    const S: RungSchedule = RungSchedule { count: 5, r_first: 0.035, r_top: 0.19 };

    #[test]
    fn the_schedule_hits_its_rungs_and_is_linear_in_alpha_between() {
        for k in 0..S.count {
            assert!((S.layer(S.roughness(k)) - k as f64).abs() < 1e-9, "rung {k}");
        }
        assert_eq!(S.roughness(0), 0.035);
        assert_eq!(S.roughness(S.count - 1), 0.19);
        let (a, b) = (S.roughness(1), S.roughness(2));
        let mid = ((a.powi(4) + b.powi(4)) / 2.0).powf(0.25);
        assert!((S.layer(mid) - 1.5).abs() < 1e-9);
        assert_eq!(blend(0.0, 0.0, 0.1), 0.0);
        assert!((blend(0.1 / 2f64.powf(0.25), 0.0, 0.1) - 0.5).abs() < 1e-12);
        assert_eq!(blend(0.3, 0.1, 0.1), 1.0);
        assert_eq!(S.layer(0.0), 0.0);
        assert_eq!(S.layer(1.0), (S.count - 1) as f64);
        let mut last = -1.0;
        for i in 0..=1000 {
            let z = S.layer(0.03 + 0.17 * i as f64 / 1000.0);
            assert!(z >= last, "monotone");
            last = z;
        }
        // A suffix holds the same rungs.
        let tail = S.from_roughness(0.1).unwrap();
        assert!(tail.r_first <= 0.1 && tail.count < S.count && tail.count >= 2);
        let skip = S.count - tail.count;
        for k in 0..tail.count {
            assert!((tail.roughness(k) - S.roughness(k + skip)).abs() < 1e-12, "rung {k}");
        }
        assert_eq!(S.from_roughness(0.0), Some(S));
        assert_eq!(S.from_roughness(S.r_first), Some(S));
        assert_eq!(S.from_roughness(0.19), None);
        assert_eq!(S.from_roughness(0.189).unwrap().count, 2);
        assert!(RungSchedule { count: 1, ..S }.check().is_err());
        assert!(RungSchedule { r_first: 0.2, ..S }.check().is_err());
        assert!(RungSchedule { r_top: 1.5, ..S }.check().is_err());
    }

    /// A constant panorama comes back that constant at every rung, the
    /// narrow ones included (where a texel sum alone is off by several per cent).
    #[test]
    fn a_white_furnace_stays_white() {
        let im = Image::filled(256, 128, [1.0, 2.0, 0.5]);
        let f = Filter::new(&im, Quality::Default.params());
        let schedule = RungSchedule { count: 4, r_first: 0.02, r_top: 0.3 };
        let ladder = SharpLadder::bake(&f, schedule, 1024, &NoProgress).unwrap();
        for (k, layer) in ladder.layers.iter().enumerate() {
            for p in &layer.data {
                for (c, want) in [1.0f32, 2.0, 0.5].iter().enumerate() {
                    assert!((p[c] / want - 1.0).abs() < 1e-4, "rung {k}: {p:?}");
                }
            }
        }
    }

    /// The layers against the exact prefilter integral (`ExactReference`,
    /// whose near field integrates the bilinear reconstruction by its own
    /// cap): at layer texel centres, on a panorama with a bright sun and
    /// fine structure, every rung within 10⁻³ in median and 10⁻² at worst.
    #[test]
    fn layers_match_the_exact_integral() {
        let (w, h) = (128, 64);
        let mut im = Image::filled(w, h, [0.0; 3]);
        let mut rng = SplitMix64(3);
        for (i, p) in im.data.iter_mut().enumerate() {
            let v = 0.2 + rng.next_f64() as f32;
            *p = [v, 0.5 * v, 1.0 - 0.5 * v];
            if (i % w == 40 || i % w == 41) && i / w == 20 {
                *p = [500.0, 400.0, 300.0];
            }
        }
        let f = Filter::new(&im, Quality::Default.params());
        let schedule = RungSchedule { count: 4, r_first: 0.04, r_top: 0.3 };
        let env = Environment::LatLong(im);
        let exact = ExactReference::new(&env);
        // Layers at the source's size, and at half of it (a wider source's).
        for max_width in [1024, 64] {
            let ladder = SharpLadder::bake(&f, schedule, max_width, &NoProgress).unwrap();
            let (lw, lh) = (ladder.layers[0].width, ladder.layers[0].height);
            assert_eq!((lw, lh), if max_width == 64 { (64, 32) } else { (128, 64) });
            let s = lw as f64 / w as f64;
            let at = |x: usize, y: usize| (((x as f64 * s) as usize).min(lw - 1), ((y as f64 * s) as usize).min(lh - 1));
            for k in 0..schedule.count {
                let r = schedule.roughness(k);
                let kernel = Kernel::ggx(Alpha(r * r)).unwrap();
                let mut errs = vec![];
                for (y, x) in [(20, 40), (21, 41), (19, 39), (5, 7), (32, 64), (0, 3), (63, 100), (44, 90)].into_iter().chain((0..24).map(|i| (2 + i * 2 % 60, (i * 37) % w))) {
                    let (x, y) = at(x, y);
                    let want = exact.eval_kernel(dir::latlong_texel_dir(x, y, lw, lh), &kernel);
                    let got = ladder.layers[k].data[y * lw + x];
                    errs.push(crate::metrics::relative_error(got.map(|v| v as f64), want));
                }
                errs.sort_by(|a, b| a.partial_cmp(b).unwrap());
                let (median, worst) = (errs[errs.len() / 2], errs[errs.len() - 1]);
                assert!(median < 1e-3 && worst < 1e-2, "layers {lw}×{lh}, rung {k} (r = {r:.3}): median {median:.2e}, worst {worst:.2e}");
            }
        }
    }

    /// The read: at a rung, that layer's bilinear read; between two rungs,
    /// linear in α²; clamped at both ends.
    #[test]
    fn the_read_blends_two_layers() {
        let mk = |v: f32| Image::filled(8, 4, [v; 3]);
        let schedule = RungSchedule { count: 3, r_first: 0.05, r_top: 0.2 };
        let ladder = SharpLadder { schedule, layers: vec![mk(1.0), mk(2.0), mk(4.0)] };
        let d = DVec3::new(0.3, 0.5, -0.2).normalize();
        assert_eq!(ladder.sample(d, 0.05)[0], 1.0);
        assert_eq!(ladder.sample(d, 0.01)[0], 1.0);
        assert_eq!(ladder.sample(d, 0.2)[0], 4.0);
        assert_eq!(ladder.sample(d, 0.9)[0], 4.0);
        let (a, b) = (schedule.roughness(1), schedule.roughness(2));
        let r = (0.25 * a.powi(4) + 0.75 * b.powi(4)).powf(0.25);
        assert!((ladder.sample(d, r)[0] - 3.5).abs() < 1e-5);
    }

    /// Tiny, odd-sized and odd-shaped panoramas (a pitch so coarse that the
    /// near part's ramp would not fit in a hemisphere, sides that cannot be
    /// halved, a source scaled to the widest layer) keep a white furnace
    /// white, at every rung (a texel sum alone is normalised too).
    #[test]
    fn small_and_odd_panoramas_stay_white() {
        for (w, h, max_width) in [(8, 4, 1024), (3, 2, 1024), (2, 1, 1024), (6, 5, 1024), (12, 6, 1024), (16, 8, 1024), (30, 15, 8), (64, 64, 1024)] {
            let im = Image::filled(w, h, [1.0, 2.0, 0.5]);
            let f = Filter::new(&im, Quality::Default.params());
            let ladder = SharpLadder::bake(&f, RungSchedule::DEFAULT, max_width, &NoProgress).unwrap();
            assert_eq!(ladder.layers.len(), RungSchedule::DEFAULT.count);
            let (lw, lh) = SharpLadder::layer_size(w, h, max_width);
            for (k, layer) in ladder.layers.iter().enumerate() {
                assert_eq!((layer.width, layer.height), (lw, lh));
                for p in &layer.data {
                    for (c, want) in [1.0f32, 2.0, 0.5].iter().enumerate() {
                        assert!((p[c] / want - 1.0).abs() < 1e-4, "{w}×{h} (max {max_width}), rung {k}: {p:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn layers_halve_down_to_the_widest_allowed() {
        assert_eq!(SharpLadder::layer_size(1024, 512, 1024), (1024, 512));
        assert_eq!(SharpLadder::layer_size(4096, 2048, 1024), (1024, 512));
        assert_eq!(SharpLadder::layer_size(100, 50, 64), (50, 25));
        // A side that cannot be halved: scaled to the widest allowed.
        assert_eq!(SharpLadder::layer_size(50, 25, 16), (16, 8));
        assert_eq!(SharpLadder::layer_size(4095, 2048, 1024), (1024, 512));
        assert_eq!(SharpLadder::layer_size(4096, 2049, 1024), (1024, 512));
    }
}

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

use crate::image::Image;
use crate::lobe;
use crate::pyramid::{Level, Pyramid};
use glam::DVec3;
use std::f64::consts::PI;

/// How hard the filter works; the defaults come from measurement
/// (docs/PERFORMANCE.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterParams {
    /// Source texels per lobe standard deviation `σ = 1/√s`: the pyramid
    /// level read for shininess s is the coarsest with `π/H ≤ σ/k`.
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
/// σ(s)/k, k = `texels_per_sigma` — the lobe spans at least k texels.
pub fn level_for(heights: impl IntoIterator<Item = usize>, texels_per_sigma: f64, s: f64) -> usize {
    let h_max = lobe::sigma(s) / texels_per_sigma;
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
}

impl Evaluation {
    pub fn name(self) -> &'static str {
        match self {
            Evaluation::TexelCentres => "texel",
            Evaluation::RowKernels => "rows",
            Evaluation::Domes => "domes",
        }
    }
}

impl Filter {
    pub fn new(im: &Image, params: FilterParams) -> Self {
        Self { pyramid: Pyramid::new(im), params, energy_dropped: Self::energy_dropped_for(im, params) }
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
}

const LANES: usize = 8;

/// Rows of an H-row lat-long level whose centre lies within `theta_c` of
/// polar angle `theta` — plus one row each side; the per-texel cap test is
/// the exact one.
#[inline]
fn cap_rows(theta: f64, theta_c: f64, h: usize) -> (usize, usize) {
    let row_of = |t: f64| t * h as f64 / PI - 0.5;
    let r0 = (row_of(theta - theta_c).ceil() as i64 - 1).max(0) as usize;
    let r1 = ((row_of(theta + theta_c).floor() as i64 + 1).max(0) as usize).min(h - 1);
    (r0, r1)
}

/// Grows `[c0, c1)` to a multiple of `LANES` texels inside `[0, w)` where it can.
#[inline]
fn widen_to_lanes((c0, c1): (usize, usize), w: usize) -> (usize, usize) {
    let want = (c1 - c0).div_ceil(LANES) * LANES;
    let c1n = (c0 + want).min(w);
    let c0n = c1n.saturating_sub(want).min(c0);
    (c0n, c1n)
}

/// Sums `w·L` and `w` over one contiguous run of columns, `w = x^s` where
/// `x = d·ω ≥ x_min`, else 0. At level 0 (`CENTROID = false`) `ω` is the
/// texel centre and `1 − x = a − bc·cos φ − bs·sin φ` (`a` = 1 − A); at
/// coarser levels `ω` is the texel's power centroid and `1 − x = 1 − d·ω`.
/// `NEAR` (the cap has `1 − x ≤ 0.1`) takes `ln x` from its series in
/// `1 − x`; otherwise the general `fast_ln`. Written as fixed-width lanes so
/// the compiler vectorises it.
#[inline(always)]
fn row_span<const CENTROID: bool, const NEAR: bool>(
    level: &Level,
    start: usize,
    (c0, c1): (usize, usize),
    (a, bc, bs): (f32, f32, f32),
    d: [f32; 3],
    s: f32,
    q_max: f32,
) -> [f32; 4] {
    let (cp, sp) = if CENTROID {
        (&level.wx[start + c0..start + c1], &level.wy[start + c0..start + c1])
    } else {
        (&level.cos_phi[c0..c1], &level.sin_phi[c0..c1])
    };
    let wz = if CENTROID { &level.wz[start + c0..start + c1] } else { cp };
    let r = &level.r[start + c0..start + c1];
    let g = &level.g[start + c0..start + c1];
    let b = &level.b[start + c0..start + c1];
    let one_minus_x = |p: f32, q: f32, z: f32| {
        if CENTROID { 1.0 - (d[0] * p + d[1] * q + d[2] * z) } else { a - bc * p - bs * q }
    };
    let weight = |q: f32| {
        let ln = if NEAR { lobe::ln_one_minus(q) } else { lobe::fast_ln(1.0 - q) };
        let w = lobe::fast_exp_neg(s * ln);
        if q < q_max { w } else { 0.0 }
    };
    let mut acc = [[0.0f32; LANES]; 4];
    let n = cp.len() / LANES * LANES;
    for k in (0..n).step_by(LANES) {
        let (cp, sp, wz) = (&cp[k..k + LANES], &sp[k..k + LANES], &wz[k..k + LANES]);
        let (r, g, b) = (&r[k..k + LANES], &g[k..k + LANES], &b[k..k + LANES]);
        for l in 0..LANES {
            let w = weight(one_minus_x(cp[l], sp[l], wz[l]));
            acc[0][l] += w * r[l];
            acc[1][l] += w * g[l];
            acc[2][l] += w * b[l];
            acc[3][l] += w;
        }
    }
    let mut out = [0.0f32; 4];
    for k in n..cp.len() {
        let w = weight(one_minus_x(cp[k], sp[k], wz[k]));
        out[0] += w * r[k];
        out[1] += w * g[k];
        out[2] += w * b[k];
        out[3] += w;
    }
    for (o, lanes) in out.iter_mut().zip(acc) {
        *o += lanes.iter().sum::<f32>();
    }
    out
}

/// `S(d, s)` from one level over the cap `d·ω ≥ x_min`, normalised by the
/// kept weights. `d` must be unit. Runs the AVX2 build of the loop where the
/// CPU has it (same arithmetic, no FMA contraction, so the same result).
pub fn eval_level(level: &Level, d: DVec3, s: f64, x_min: f64) -> [f32; 3] {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { eval_level_avx2(level, d, s, x_min) };
        }
    }
    eval_level_impl(level, d, s, x_min)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn eval_level_avx2(level: &Level, d: DVec3, s: f64, x_min: f64) -> [f32; 3] {
    eval_level_impl(level, d, s, x_min)
}

#[inline(always)]
fn eval_level_impl(level: &Level, d: DVec3, s: f64, x_min: f64) -> [f32; 3] {
    let (w, h) = (level.width, level.height);
    let ct = d.y.clamp(-1.0, 1.0);
    let st = (1.0 - ct * ct).max(0.0).sqrt();
    let (cpd, spd) = if st > 1e-12 { (-d.z / st, d.x / st) } else { (1.0, 0.0) };
    let phi_d = spd.atan2(cpd);
    let theta_d = ct.acos();
    let theta_c = x_min.clamp(-1.0, 1.0).acos();
    let (r0, r1) = cap_rows(theta_d, theta_c, h);
    let centroid = !level.wx.is_empty();
    let q_max = 1.0 - x_min;
    let near = q_max <= 0.1;
    let df = [d.x as f32, d.y as f32, d.z as f32];
    let mut acc = [0.0f64; 4];
    for row in r0..=r1 {
        let a = ct * level.cos_theta[row];
        let b = st * level.sin_theta[row];
        // Columns with a + b cos Δφ ≥ x_min.
        let full = if b <= 1e-12 {
            if a < x_min {
                continue;
            }
            true
        } else {
            let t = (x_min - a) / b;
            if t > 1.0 {
                continue;
            }
            t <= -1.0
        };
        let mut spans = [(0usize, 0usize); 2];
        let nspans = if full {
            spans[0] = (0, w);
            1
        } else {
            let dphi = ((x_min - a) / b).acos();
            let col_of = |p: f64| (p / (2.0 * PI) + 0.5) * w as f64 - 0.5;
            let lo = col_of(phi_d - dphi).ceil() as i64 - 1;
            let hi = col_of(phi_d + dphi).floor() as i64 + 1;
            if hi - lo + 1 >= w as i64 {
                spans[0] = (0, w);
                1
            } else {
                let (lo_w, hi_w) = (lo.rem_euclid(w as i64) as usize, hi.rem_euclid(w as i64) as usize);
                if lo_w <= hi_w {
                    spans[0] = (lo_w, hi_w + 1);
                    1
                } else {
                    spans[0] = (lo_w, w);
                    spans[1] = (0, hi_w + 1);
                    2
                }
            }
        };
        let (bc, bs) = ((b * cpd) as f32, (b * spd) as f32);
        // Widen to whole lanes (the cap test zeroes the extra texels): a cap
        // is often 20–40 texels wide, and a scalar tail of up to 7 texels
        // would cost as much as the vector body. The two spans of a cap that
        // wraps past φ = ±π may then overlap, and an overlap would count
        // texels twice: the whole row (cap-tested) replaces them.
        let mut nspans = nspans;
        for sp in &mut spans[..nspans] {
            *sp = widen_to_lanes(*sp, w);
        }
        if nspans == 2 && spans[1].1 > spans[0].0 {
            spans[0] = (0, w);
            nspans = 1;
        }
        let mut row_acc = [0.0f32; 4];
        for &span in &spans[..nspans] {
            let abc = ((1.0 - a) as f32, bc, bs);
            let (sf, qm) = (s as f32, q_max as f32);
            let part = match (centroid, near) {
                (true, true) => row_span::<true, true>(level, row * w, span, abc, df, sf, qm),
                (true, false) => row_span::<true, false>(level, row * w, span, abc, df, sf, qm),
                (false, true) => row_span::<false, true>(level, row * w, span, abc, df, sf, qm),
                (false, false) => row_span::<false, false>(level, row * w, span, abc, df, sf, qm),
            };
            for k in 0..4 {
                row_acc[k] += part[k];
            }
        }
        let da = level.solid_angle[row];
        for k in 0..4 {
            acc[k] += row_acc[k] as f64 * da;
        }
    }
    if acc[3] <= 0.0 {
        // The cap holds no texel centre (a lobe far sharper than this level):
        // the nearest texel is the limit value.
        let (u, v) = crate::dir::latlong_uv(d);
        let x = ((u * w as f64) as usize).min(w - 1);
        let y = ((v * h as f64) as usize).min(h - 1);
        let i = y * w + x;
        return [level.r[i], level.g[i], level.b[i]];
    }
    let inv = 1.0 / acc[3];
    [(acc[0] * inv) as f32, (acc[1] * inv) as f32, (acc[2] * inv) as f32]
}

/// `S(·, s)` on a lat-long grid, but for the polar caps (see
/// `Filter::latlong_map`).
pub struct LatLongMap {
    pub image: Image,
    /// Directions within this angle of a pole are not on the grid.
    pub polar_cap: f64,
}

impl LatLongMap {
    /// Whether direction d (unit) is on the grid.
    pub fn covers(&self, d: DVec3) -> bool {
        d.y.abs() < self.polar_cap.cos()
    }
}

impl Filter {
    /// `S(·, s)` on the lat-long grid of the pyramid level `level_for(s)`,
    /// by tabulated row kernels (the fast path).
    ///
    /// On a lat-long grid the lobe weight between output texel (i, j) and
    /// source texel (r, c) depends on (i, r, c − j) only:
    /// `w = ΔΩ_r (A + B cos(2π(c−j)/W))^s`, `A = cos θi cos θr`,
    /// `B = sin θi sin θr`. So each output row is a sum over source rows of
    /// circular 1-D convolutions with a kernel tabulated once per row pair —
    /// `x^s` is evaluated per (i, r, c − j), not per texel pair — and the
    /// rest is multiply-adds. The normaliser `Σ w` is the same along a row.
    /// Texel centres are used (no power centroids: they break the shift
    /// invariance).
    ///
    /// Rows whose centre is within `polar_cap(s)` of a pole are left at 0:
    /// there the lobe's cap covers whole source rows, a lat-long row is
    /// oversampled many times in azimuth, and such a row costs ~10× an
    /// equatorial one; callers evaluate directions that close to a pole
    /// directly (see `LatLongMap`).
    pub fn latlong_map(&self, s: f64) -> LatLongMap {
        self.latlong_map_with(s, true)
    }

    /// `latlong_map`; `simd`: allow the AVX2 kernel (else the portable one).
    fn latlong_map_with(&self, s: f64, simd: bool) -> LatLongMap {
        use rayon::prelude::*;
        let level_index = self.level_for(s);
        let level = &self.pyramid.levels[level_index];
        let (w, h) = (level.width, level.height);
        let x_min = lobe::truncation_cos(s, self.energy_dropped);
        let theta_c = x_min.clamp(-1.0, 1.0).acos();
        let polar = self.polar_cap(s);
        // Keep three rows inside the cap, for the resampler's 4×4 footprint.
        let skip = (polar - 3.0 * PI / h as f64).max(0.0);
        let mut out = Image::new(w, h);
        #[cfg(not(target_arch = "x86_64"))]
        let _ = simd;
        #[cfg(target_arch = "x86_64")]
        let fast = simd && std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
        #[cfg(target_arch = "x86_64")]
        let padded = fast.then(|| Padded::new(level));
        let skipped = |i: usize| {
            let theta_i = crate::dir::latlong_row_theta(i, h);
            theta_i < skip || theta_i > PI - skip
        };
        #[cfg(target_arch = "x86_64")]
        if let Some(p) = &padded {
            out.data.par_chunks_mut(QROWS * w).enumerate().for_each(|(g, rows)| {
                let wanted: Vec<usize> = (g * QROWS..(g * QROWS + rows.len() / w)).filter(|&i| !skipped(i)).collect();
                if !wanted.is_empty() {
                    // SAFETY: the CPU supports AVX2 and FMA (`fast`).
                    unsafe { latlong_rows_blocked(level, p, g * QROWS, &wanted, s, x_min, theta_c, rows) };
                }
            });
            return LatLongMap { image: out, polar_cap: polar };
        }
        out.data.par_chunks_mut(w).enumerate().for_each(|(i, out_row)| {
            if !skipped(i) {
                latlong_row::<false>(level, i, s, x_min, theta_c, out_row)
            }
        });
        LatLongMap { image: out, polar_cap: polar }
    }

    /// Angle from a pole within which `latlong_map` does not compute rows:
    /// twice the truncated lobe's radius (0 for broad lobes, whose maps are
    /// small anyway).
    pub fn polar_cap(&self, s: f64) -> f64 {
        let theta_c = lobe::truncation_cos(s, self.energy_dropped).clamp(-1.0, 1.0).acos();
        if theta_c > 0.25 { 0.0 } else { 1.5 * theta_c }
    }
}

/// A level's planes with every row wrapped by W/2 texels on each side, so
/// any azimuth offset |m| ≤ W/2 of any column is one unaligned load.
#[cfg(target_arch = "x86_64")]
struct Padded {
    pad: usize,
    stride: usize,
    planes: [Vec<f32>; 3],
    /// cos(2πm/W) for m = 0 … W/2.
    cos_m: Vec<f64>,
}

#[cfg(target_arch = "x86_64")]
impl Padded {
    fn new(level: &Level) -> Self {
        let (w, h) = (level.width, level.height);
        let pad = w / 2;
        let stride = w + 2 * pad;
        let plane = |src: &[f32]| {
            let mut p = vec![0.0f32; stride * h];
            for (dst, row) in p.chunks_exact_mut(stride).zip(src.chunks_exact(w)) {
                dst[..pad].copy_from_slice(&row[w - pad..]);
                dst[pad..pad + w].copy_from_slice(row);
                dst[pad + w..].copy_from_slice(&row[..pad]);
            }
            p
        };
        let cos_m = (0..=pad).map(|m| (2.0 * PI * m as f64 / w as f64).cos()).collect();
        Padded { pad, stride, planes: [plane(&level.r), plane(&level.g), plane(&level.b)], cos_m }
    }
}

/// Output rows computed together by `latlong_rows_blocked`.
#[cfg(target_arch = "x86_64")]
const QROWS: usize = 4;

/// `latlong_row` for up to four neighbouring output rows at once, with the
/// same arithmetic per output element in the same order (so the same bits):
/// for each source row r and offset m, the paired source texels
/// `L[j+m] + L[j−m]` are loaded once and multiply-added into all four
/// output rows (their taps differ; a row whose cap misses r or m gets a zero
/// tap, an exact no-op). 16 columns × 4 rows of one channel stay in
/// registers over every tap of every source row. `first`: the group's first
/// row; `wanted`: the rows to compute (the others are left as they are).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments, unsafe_op_in_unsafe_fn)]
unsafe fn latlong_rows_blocked(level: &Level, p: &Padded, first: usize, wanted: &[usize], s: f64, x_min: f64, theta_c: f64, out: &mut [[f32; 3]]) {
    use std::arch::x86_64::*;
    let (w, h) = (level.width, level.height);
    let half = w / 2;
    // Per wanted row: its taps per source row, and its weight sum.
    struct Taps {
        r0: usize,
        // (m_max + 1) taps per source row r0.., empty when r is outside the cap.
        rows: Vec<Vec<f32>>,
        wsum: f64,
    }
    let taps: Vec<Taps> = wanted
        .iter()
        .map(|&i| {
            let (st, ct) = crate::dir::latlong_row_theta(i, h).sin_cos();
            let (r0, r1) = cap_rows(ct.acos(), theta_c, h);
            let mut wsum = 0.0f64;
            let rows = (r0..=r1)
                .map(|r| {
                    let a = ct * level.cos_theta[r];
                    let b = st * level.sin_theta[r];
                    if a + b < x_min {
                        return vec![];
                    }
                    let m_max = if b <= 1e-12 || (x_min - a) / b <= -1.0 {
                        half
                    } else {
                        ((((x_min - a) / b).acos() * w as f64 / (2.0 * PI)).floor() as usize).min(half)
                    };
                    let da = level.solid_angle[r];
                    // x^s by the branch-free pow (vectorises; within 1e-12 of powf).
                    let x: Vec<f64> = p.cos_m[..=m_max].iter().map(|&c| a + b * c).collect();
                    let xs: Vec<f64> = x.iter().map(|&x| lobe::pow_unit(x.max(1e-300), s)).collect();
                    (0..=m_max)
                        .map(|m| {
                            let k = if x[m] >= x_min { (da * xs[m]) as f32 } else { 0.0 };
                            // The weight sum exactly as `latlong_row` forms it; an even
                            // W's offset W/2 is one texel reached from both sides: its
                            // tap is halved for the paired form k·(L[j+m] + L[j−m]).
                            if m == 0 || 2 * m == w {
                                wsum += k as f64;
                            } else {
                                wsum += 2.0 * k as f64;
                            }
                            if m > 0 && 2 * m == w { 0.5 * k } else { k }
                        })
                        .collect()
                })
                .collect();
            Taps { r0, rows, wsum }
        })
        .collect();
    let tap = |q: usize, r: usize, m: usize| -> f32 {
        let t = &taps[q];
        r.checked_sub(t.r0).and_then(|k| t.rows.get(k)).and_then(|row| row.get(m)).copied().unwrap_or(0.0)
    };
    // The union of source rows, each with the longest tap list; taps
    // interleaved [m][q] (QROWS per m, zero-padded).
    let r_lo = taps.iter().map(|t| t.r0).min().unwrap_or(0);
    let r_hi = taps.iter().map(|t| t.r0 + t.rows.len()).max().unwrap_or(0);
    let mut table: Vec<(usize, usize, usize)> = vec![]; // (row, start, m_max)
    let mut flat: Vec<f32> = vec![];
    for r in r_lo..r_hi {
        let len = taps.iter().map(|t| r.checked_sub(t.r0).and_then(|k| t.rows.get(k)).map_or(0, Vec::len)).max().unwrap_or(0);
        if len == 0 {
            continue;
        }
        let start = flat.len();
        for m in 0..len {
            for q in 0..QROWS {
                flat.push(if q < wanted.len() { tap(q, r, m) } else { 0.0 });
            }
        }
        table.push((r, start, len - 1));
    }
    let planes = [p.planes[0].as_ptr(), p.planes[1].as_ptr(), p.planes[2].as_ptr()];
    const B: usize = 16;
    let blocks = w / B;
    let mut sums = vec![[[0.0f32; 3]; QROWS]; w];
    for blk in 0..blocks {
        let j0 = blk * B;
        for (c, &plane) in planes.iter().enumerate() {
            let mut acc = [[_mm256_setzero_ps(); 2]; QROWS];
            for &(r, start, m_max) in &table {
                let base = r * p.stride + p.pad + j0;
                let t = flat.as_ptr().add(start);
                // SAFETY: base + 15 < (row + 1)·stride − pad; offsets |m| ≤ m_max ≤ pad stay in the row.
                let q0 = plane.add(base);
                let x = [_mm256_loadu_ps(q0), _mm256_loadu_ps(q0.add(8))];
                for (q, a) in acc.iter_mut().enumerate() {
                    let k = _mm256_broadcast_ss(&*t.add(q));
                    a[0] = _mm256_fmadd_ps(x[0], k, a[0]);
                    a[1] = _mm256_fmadd_ps(x[1], k, a[1]);
                }
                for m in 1..=m_max {
                    let (qp, qm) = (plane.add(base + m), plane.add(base - m));
                    let x = [
                        _mm256_add_ps(_mm256_loadu_ps(qp), _mm256_loadu_ps(qm)),
                        _mm256_add_ps(_mm256_loadu_ps(qp.add(8)), _mm256_loadu_ps(qm.add(8))),
                    ];
                    let tm = t.add(m * QROWS);
                    for (q, a) in acc.iter_mut().enumerate() {
                        let k = _mm256_broadcast_ss(&*tm.add(q));
                        a[0] = _mm256_fmadd_ps(x[0], k, a[0]);
                        a[1] = _mm256_fmadd_ps(x[1], k, a[1]);
                    }
                }
            }
            for (q, a) in acc.iter().enumerate() {
                let mut lanes = [0.0f32; B];
                _mm256_storeu_ps(lanes.as_mut_ptr(), a[0]);
                _mm256_storeu_ps(lanes.as_mut_ptr().add(8), a[1]);
                for (jj, v) in lanes.iter().enumerate() {
                    sums[j0 + jj][q][c] = *v;
                }
            }
        }
    }
    // Columns past the last whole block, one at a time, same arithmetic.
    for (j, sum) in sums.iter_mut().enumerate().skip(blocks * B) {
        for &(r, start, m_max) in &table {
            let base = r * p.stride + p.pad + j;
            for (c, pl) in p.planes.iter().enumerate() {
                for (q, acc) in sum.iter_mut().enumerate() {
                    acc[c] = pl[base].mul_add(flat[start + q], acc[c]);
                    for m in 1..=m_max {
                        acc[c] = (pl[base + m] + pl[base - m]).mul_add(flat[start + m * QROWS + q], acc[c]);
                    }
                }
            }
        }
    }
    for (q, &i) in wanted.iter().enumerate() {
        let row = &mut out[(i - first) * w..(i - first + 1) * w];
        if taps[q].wsum <= 0.0 {
            // A lobe far sharper than this level: the texels themselves.
            for (j, px) in row.iter_mut().enumerate() {
                let k = i * w + j;
                *px = [level.r[k], level.g[k], level.b[k]];
            }
            continue;
        }
        let inv = (1.0 / taps[q].wsum) as f32;
        for (px, sum) in row.iter_mut().zip(&sums) {
            *px = [sum[q][0] * inv, sum[q][1] * inv, sum[q][2] * inv];
        }
    }
}

/// One output row of `Filter::latlong_map`. `FMA`: fused multiply-adds
/// (only where the CPU has them; elsewhere `mul_add` would be a libm call).
#[inline(always)]
fn latlong_row<const FMA: bool>(level: &Level, i: usize, s: f64, x_min: f64, theta_c: f64, out_row: &mut [[f32; 3]]) {
    let (w, h) = (level.width, level.height);
    let (st, ct) = crate::dir::latlong_row_theta(i, h).sin_cos();
    let theta_i = ct.acos();
    let (r0, r1) = cap_rows(theta_i, theta_c, h);
    let mut acc = [vec![0.0f32; w], vec![0.0f32; w], vec![0.0f32; w]];
    let mut wsum = 0.0f64;
    let mut kernel: Vec<f32> = Vec::with_capacity(w);
    let half = w / 2;
    // The source row, wrapped by m_max texels on each side, per channel
    // (a copy per row pair, far cheaper than the (m_max + 1)·W multiply-adds
    // that read it, and no padded copy of the whole level in memory).
    let mut padded = [vec![0.0f32; 2 * w + 2], vec![0.0f32; 2 * w + 2], vec![0.0f32; 2 * w + 2]];
    for r in r0..=r1 {
        let a = ct * level.cos_theta[r];
        let b = st * level.sin_theta[r];
        if a + b < x_min {
            continue;
        }
        // Offsets m with a + b cos(2πm/W) ≥ x_min: |m| ≤ m_max.
        let m_max = if b <= 1e-12 || (x_min - a) / b <= -1.0 {
            half
        } else {
            ((((x_min - a) / b).acos() * w as f64 / (2.0 * PI)).floor() as usize).min(half)
        };
        let da = level.solid_angle[r];
        kernel.clear();
        for m in 0..=m_max {
            let x = a + b * (2.0 * PI * m as f64 / w as f64).cos();
            kernel.push(if x >= x_min { (da * x.powf(s)) as f32 } else { 0.0 });
        }
        let src = [&level.r[r * w..(r + 1) * w], &level.g[r * w..(r + 1) * w], &level.b[r * w..(r + 1) * w]];
        for (p, src) in padded.iter_mut().zip(src) {
            p[..m_max].copy_from_slice(&src[w - m_max..]);
            p[m_max..m_max + w].copy_from_slice(src);
            p[m_max + w..w + 2 * m_max].copy_from_slice(&src[..m_max]);
        }
        let row = m_max;
        // Centre tap, then ±m pairs (the kernel is even): out += k·(L[j+m] + L[j−m]).
        // An even W has one offset, W/2, reached from both sides: count it once.
        if kernel[0] != 0.0 {
            wsum += kernel[0] as f64;
            for (c, plane) in acc.iter_mut().zip(&padded) {
                axpy::<FMA>(c, kernel[0], &plane[row..row + w]);
            }
        }
        for m in 1..=m_max {
            let k = kernel[m];
            if k == 0.0 {
                continue;
            }
            if 2 * m == w {
                wsum += k as f64;
                for (c, plane) in acc.iter_mut().zip(&padded) {
                    axpy::<FMA>(c, k, &plane[row + m..row + m + w]);
                }
                continue;
            }
            wsum += 2.0 * k as f64;
            for (c, plane) in acc.iter_mut().zip(&padded) {
                axpy2::<FMA>(c, k, &plane[row + m..row + m + w], &plane[row - m..row - m + w]);
            }
        }
    }
    if wsum <= 0.0 {
        // A lobe far sharper than this level: the texels themselves.
        for (j, px) in out_row.iter_mut().enumerate() {
            let k = i * w + j;
            *px = [level.r[k], level.g[k], level.b[k]];
        }
        return;
    }
    let inv = (1.0 / wsum) as f32;
    for (j, px) in out_row.iter_mut().enumerate() {
        *px = [acc[0][j] * inv, acc[1][j] * inv, acc[2][j] * inv];
    }
}

#[inline(always)]
fn axpy<const FMA: bool>(acc: &mut [f32], k: f32, a: &[f32]) {
    for (o, x) in acc.iter_mut().zip(a) {
        *o = if FMA { x.mul_add(k, *o) } else { *o + k * x };
    }
}

#[inline(always)]
fn axpy2<const FMA: bool>(acc: &mut [f32], k: f32, a: &[f32], b: &[f32]) {
    for ((o, x), y) in acc.iter_mut().zip(a).zip(b) {
        *o = if FMA { (x + y).mul_add(k, *o) } else { *o + k * (x + y) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The register-blocked AVX2 row kernel against the portable one, on
    /// widths with and without whole 16-column blocks and a tail, lobes sharp
    /// (polar rows skipped) and broad (whole rows in the cap).
    #[test]
    fn blocked_row_kernel_matches_the_portable_one() {
        for (w, h) in [(256usize, 128usize), (200, 100), (40, 20)] {
            let im = Image::from_fn(w, h, |x, y| {
                let spot = if (x as i64 - w as i64 / 3).abs() < 3 && (y as i64 - h as i64 / 4).abs() < 2 { 500.0 } else { 0.0 };
                [((x * 7 + y * 3) % 11) as f32 * 0.3 + spot, (y % 5) as f32 + 0.1, 1.0 + (x % 3) as f32]
            });
            let f = Filter::new(&im, Quality::Default.params());
            for s in [0.3, 4.0, 60.0, 900.0] {
                let (a, b) = (f.latlong_map_with(s, true), f.latlong_map_with(s, false));
                let mut worst = 0.0f32;
                for (p, q) in a.image.data.iter().zip(&b.image.data) {
                    for c in 0..3 {
                        worst = worst.max((p[c] - q[c]).abs() / q[c].abs().max(1e-3));
                    }
                }
                assert!(worst < 2e-5, "{w}x{h} s {s}: worst relative difference {worst}");
                assert!(b.image.data.iter().any(|p| p[0] > 0.0));
            }
        }
    }
}

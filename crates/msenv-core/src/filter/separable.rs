//! Rows of the Phong row map (`Filter::latlong_map`) by a separable kernel
//! of low rank, where that is cheaper than the direct row kernels and
//! within the truncation's own error bound.
//!
//! For output row i (polar angle θi) and source row r (θr) the Phong weight
//! at azimuth offset m on a grid W texels wide is
//!
//! ```text
//! w(r, m) = ΔΩ_r (A + B cos φm)^s,   A = cos θi cos θr,  B = sin θi sin θr,  φm = 2πm/W.
//! ```
//!
//! With `p_r = A + B = cos(θi − θr)`, `g_r = B / p_r` and `t_m = 1 − cos φm`,
//! `A + B cos φm = p_r (1 − g_r t_m)`, so
//!
//! ```text
//! w(r, m) = ΔΩ_r p_r^s · (1 − g_r t_m)^s.
//! ```
//!
//! The first factor is the lobe's profile across rows; the second depends on
//! the source row only through the scalar g_r, which away from the poles
//! varies by a few per cent over the cap (`g = sin θi sin θr / cos(θi − θr)`).
//! Interpolating `(1 − g t)^s` in g at K Chebyshev nodes `g_k` of the cap's
//! range of g (Lagrange basis `ℓ_k`):
//!
//! ```text
//! w(r, m) ≈ Σ_k u_k(r) v_k(m),   u_k(r) = ΔΩ_r p_r^s ℓ_k(g_r),   v_k(m) = (1 − g_k t_m)^s,
//! S(i, j) ≈ Σ_k Σ_m v_k(m) (T_k[j + m] + T_k[j − m]),   T_k = Σ_r u_k(r) L_r,
//! ```
//!
//! K vertical sums of whole source rows, then K circular convolutions along
//! the output row: `K·(rows + M + 1)` multiply-adds a texel where the direct
//! row kernels take the cap's `Σ_r (m_r + 1)` (M: the cap's widest reach).
//! At s = 2048 on a 1024×512 grid that is 2.3–3.6× fewer; for broader lobes
//! on coarser grids more.
//!
//! The separable kernel covers the cap's bounding box (its rows, offsets
//! `|m| ≤ M`) untruncated. Each row's rank K is the smallest whose bound on
//! the interpolation's L1 error `Σ|w̃ − w|` over that box (the Chebyshev
//! remainder, summed in closed form: `plan`) is at most `ε·Σ w`, ε the
//! filter's `energy_dropped`, the truncation's own bound; so a row's total
//! error stays within 2ε of the untruncated lobe, plus the rounding of the
//! f32 factors it stores (~1e-7 relative per product, times the Lebesgue
//! function's ≤ 3; the direct kernel's taps are f32 too). Measuring each
//! rank's error against the exact weights instead was tried: it chose the
//! same rank or one less, at a cost that took the gain (docs/PERFORMANCE.md).
//! Where `1 − g t` reaches 0 inside the box the function has a kink, and the
//! remainder bound of a rank K ≥ 2 (which needs K derivatives) does not
//! hold: it comes out infinite or NaN there, and the rank is refused (rank 1
//! needs only the first derivative's bound, finite across the kink for
//! s ≥ 1 and infinite below). A
//! row that needs a rank too high to pay (or whose cap holds a pole) keeps
//! the direct kernel. The normaliser is the separable kernel's own sum, so a
//! constant environment stays that constant (white furnace).
//!
//! Only CPUs with AVX2 and FMA plan rows (`Filter::latlong_map`); elsewhere
//! every row takes the direct kernel, so maps baked there differ from these
//! by at most those bounds.
//!
//! Written here, not taken from a library: it is the filter's inner loop,
//! specific to the Phong lobe on a lat-long grid.

use super::rows::row_pair_reach;
use super::texel::cap_rows;
use crate::lobe;
use crate::pyramid::Level;
use std::f64::consts::PI;

/// The highest rank a plan tries. The vertical pass keeps K accumulators
/// of 16 columns (K ≤ 6) or of 8 (K ≤ 12), a load and a broadcast in the
/// 16 AVX2 registers. 12 against 8: criterion's `latlong_map/2048` (a sky
/// whose sun makes ε small, so caps wide and ranks high) 44–52 → 37 ms;
/// courtyard's level 0 the same within noise.
pub(super) const MAX_RANK: usize = 12;

/// Cost of one separable multiply-add against one direct row-kernel tap
/// (the direct kernel shares each load among four output rows, the
/// separable horizontal pass reads two values per multiply-add): measured
/// about equal per tap at s = 2048 on a 1024×512 grid, and the chain's
/// filter time was the same within noise for ratios 0.8–1.6.
const SEPARABLE_COST: f64 = 1.2;

/// One output row's separable kernel.
#[derive(Clone, Debug)]
pub(super) struct Plan {
    /// First source row.
    r0: usize,
    /// Source rows.
    rows: usize,
    /// The rank K.
    rank: usize,
    /// The widest azimuth reach M.
    reach: usize,
    /// `u_k(r)`, `rank` per source row.
    u: Vec<f32>,
    /// `v_k(m)`, `reach + 1` per k.
    v: Vec<f32>,
    /// The separable kernel's `Σ w` (each ±m counted twice).
    pub wsum: f64,
}

/// The plan for output row `i` of `level` under the Phong lobe of shininess
/// `s` truncated at `x_min` (`theta_c = acos x_min`), its L1 error at most
/// `tol` of the kernel's weight; `None` where the direct row kernel is
/// cheaper or the cap holds a pole.
pub(super) fn plan(level: &Level, i: usize, s: f64, x_min: f64, theta_c: f64, tol: f64) -> Option<Plan> {
    let (w, h) = (level.width, level.height);
    let theta = crate::dir::latlong_row_theta(i, h);
    if theta - theta_c <= 0.0 || theta + theta_c >= PI {
        return None;
    }
    let (st, ct) = theta.sin_cos();
    let (c0, c1) = cap_rows(theta, theta_c, h);
    // The cap's rows (contiguous: p_r = cos(θi − θr) falls with |θi − θr|),
    // the direct kernel's taps and the widest reach.
    let (mut r0, mut r1, mut direct, mut reach) = (usize::MAX, 0, 0usize, 0usize);
    for r in c0..=c1 {
        let (a, b) = (ct * level.cos_theta[r], st * level.sin_theta[r]);
        if let Some(m) = row_pair_reach(a, b, x_min, w) {
            r0 = r0.min(r);
            r1 = r;
            direct += m + 1;
            reach = reach.max(m);
        }
    }
    if r0 == usize::MAX || 4 * reach >= w {
        return None;
    }
    let rows = r1 - r0 + 1;
    let max_rank = ((direct as f64 / (SEPARABLE_COST * (rows + reach + 1) as f64)) as usize).min(MAX_RANK);
    if max_rank == 0 {
        return None;
    }
    let t: Vec<f64> = (0..=reach).map(|m| 1.0 - (2.0 * PI * m as f64 / w as f64).cos()).collect();
    let (mut g, mut peak) = (Vec::with_capacity(rows), Vec::with_capacity(rows));
    for r in r0..=r1 {
        let (a, b) = (ct * level.cos_theta[r], st * level.sin_theta[r]);
        let p = a + b;
        g.push(b / p);
        peak.push(level.solid_angle[r] * lobe::pow_unit(p.min(1.0), s));
    }
    let power = |x: f64, e: f64| lobe::pow_unit(x.clamp(1e-300, 1.0), e);
    let (g_lo, g_hi) = g.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    // Σ_m over the box with each ±m pair counted twice.
    let paired = |f: &dyn Fn(usize) -> f64| f(0) + 2.0 * (1..=reach).map(f).sum::<f64>();
    // (1 − g t)^s at both ends of the cap's range of g.
    let at_lo: Vec<f64> = t.iter().map(|&tm| power(1.0 - g_lo * tm, s)).collect();
    let at_hi: Vec<f64> = t.iter().map(|&tm| power(1.0 - g_hi * tm, s)).collect();
    // A lower bound of the box's Σ w over Σ_r ΔΩ_r p_r^s: (1 − g t)^s falls with g.
    let floor = paired(&|m| at_hi[m]);
    if floor <= 0.0 {
        return None;
    }
    let spread = g_hi - g_lo;
    for rank in 1..=max_rank {
        // The interpolation's remainder at K Chebyshev nodes of an interval
        // of length h: |f − p| ≤ 2 (h/4)^K / K! · max |f⁽ᴷ⁾|, and
        // ∂ᴷ/∂gᴷ (1 − g t)^s = s(s−1)…(s−K+1) (−t)^K (1 − g t)^(s−K), whose
        // largest modulus over [g_lo, g_hi] is at one end. Summed over the
        // box against the floor, the L1 error bound relative to Σ w.
        let falling: f64 = (0..rank).map(|j| (s - j as f64).abs()).product();
        let factorial: f64 = (1..=rank).map(|j| j as f64).product();
        let c = 2.0 * (spread / 4.0).powi(rank as i32) / factorial * falling;
        let k = rank as i32;
        let end = |m: usize| {
            let (lo, hi) = ((1.0 - g_lo * t[m]).max(1e-300), (1.0 - g_hi * t[m]).max(1e-300));
            (at_lo[m] / lo.powi(k)).max(at_hi[m] / hi.powi(k))
        };
        let bound = paired(&|m| c * t[m].powi(k) * end(m));
        // A NaN bound (0·∞: an integer s below the rank, with a kink in the
        // box) is refused too, not only one above the tolerance.
        if bound.is_nan() || bound > tol * floor {
            continue;
        }
        let nodes: Vec<f64> = (0..rank).map(|k| 0.5 * (g_lo + g_hi) + 0.5 * spread * ((2 * k + 1) as f64 * PI / (2 * rank) as f64).cos()).collect();
        let mut v = vec![0.0f32; rank * (reach + 1)];
        for (vk, &gk) in v.chunks_exact_mut(reach + 1).zip(&nodes) {
            for (x, &tm) in vk.iter_mut().zip(&t) {
                *x = power(1.0 - gk * tm, s) as f32;
            }
        }
        let mut u = vec![0.0f32; rows * rank];
        for (uq, (&gq, &pq)) in u.chunks_exact_mut(rank).zip(g.iter().zip(&peak)) {
            for (k, x) in uq.iter_mut().enumerate() {
                *x = (pq * lagrange(&nodes, k, gq)) as f32;
            }
        }
        // The stored kernel's own Σ w, in f64.
        let wsum: f64 = (0..rank)
            .map(|k| {
                let uk: f64 = u.iter().skip(k).step_by(rank).map(|&x| x as f64).sum();
                let vk = &v[k * (reach + 1)..(k + 1) * (reach + 1)];
                uk * (2.0 * vk.iter().map(|&x| x as f64).sum::<f64>() - vk[0] as f64)
            })
            .sum();
        return (wsum > 0.0).then_some(Plan { r0, rows, rank, reach, u, v, wsum });
    }
    None
}

/// The Lagrange basis polynomial of `nodes[k]` at x.
fn lagrange(nodes: &[f64], k: usize, x: f64) -> f64 {
    nodes.iter().enumerate().filter(|&(j, _)| j != k).map(|(_, &xj)| (x - xj) / (nodes[k] - xj)).product()
}

/// Reusable buffers of `apply`.
#[derive(Default)]
pub(super) struct Scratch {
    t: Vec<f32>,
    sums: Vec<f32>,
}

/// Output row `i` by its plan, normalised by the plan's `wsum`: the
/// filtered radiance. AVX2 and FMA where the CPU has them (the bake only
/// plans rows there), else the same sums portably.
pub(super) fn apply(level: &Level, plan: &Plan, scratch: &mut Scratch, out_row: &mut [[f32; 3]]) {
    let w = level.width;
    let stride = w + 2 * plan.reach;
    scratch.t.clear();
    scratch.t.resize(plan.rank * stride, 0.0);
    let inv = (1.0 / plan.wsum) as f32;
    for (c, plane) in [&level.r, &level.g, &level.b].into_iter().enumerate() {
        let src = &plane[plan.r0 * w..(plan.r0 + plan.rows) * w];
        vertical(src, w, plan, &mut scratch.t, stride);
        // Wrap each T_k by M texels on both sides (the row is circular).
        let m = plan.reach;
        for tk in scratch.t.chunks_exact_mut(stride) {
            let (left, rest) = tk.split_at_mut(m);
            left.copy_from_slice(&rest[w - m..w]);
            let (mid, right) = rest.split_at_mut(w);
            right.copy_from_slice(&mid[..m]);
        }
        horizontal(&scratch.t, w, plan, stride, &mut scratch.sums, |j, x| out_row[j][c] = x * inv);
    }
}

/// `T_k[M + j] = Σ_r u_k(r) L_r[j]` for every k and column j.
fn vertical(src: &[f32], w: usize, plan: &Plan, t: &mut [f32], stride: usize) {
    #[cfg(target_arch = "x86_64")]
    if super::rows::has_avx2_fma() {
        // SAFETY: the CPU has AVX2 and FMA.
        unsafe {
            match plan.rank {
                1 => vertical_avx2::<1, 2>(src, w, plan, t, stride),
                2 => vertical_avx2::<2, 2>(src, w, plan, t, stride),
                3 => vertical_avx2::<3, 2>(src, w, plan, t, stride),
                4 => vertical_avx2::<4, 2>(src, w, plan, t, stride),
                5 => vertical_avx2::<5, 2>(src, w, plan, t, stride),
                6 => vertical_avx2::<6, 2>(src, w, plan, t, stride),
                7 => vertical_avx2::<7, 1>(src, w, plan, t, stride),
                8 => vertical_avx2::<8, 1>(src, w, plan, t, stride),
                9 => vertical_avx2::<9, 1>(src, w, plan, t, stride),
                10 => vertical_avx2::<10, 1>(src, w, plan, t, stride),
                11 => vertical_avx2::<11, 1>(src, w, plan, t, stride),
                _ => vertical_avx2::<12, 1>(src, w, plan, t, stride),
            }
        }
        return;
    }
    vertical_columns(src, w, plan, t, stride, 0);
}

/// `vertical` for the columns from `j0` on, portably.
fn vertical_columns(src: &[f32], w: usize, plan: &Plan, t: &mut [f32], stride: usize, j0: usize) {
    let (m, k) = (plan.reach, plan.rank);
    for j in j0..w {
        for kk in 0..k {
            let mut acc = 0.0f32;
            for q in 0..plan.rows {
                acc += plan.u[q * k + kk] * src[q * w + j];
            }
            t[kk * stride + m + j] = acc;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(unsafe_op_in_unsafe_fn)]
unsafe fn vertical_avx2<const K: usize, const V: usize>(src: &[f32], w: usize, plan: &Plan, t: &mut [f32], stride: usize) {
    use std::arch::x86_64::*;
    debug_assert_eq!(plan.rank, K);
    let m = plan.reach;
    let cols = 8 * V;
    let blocks = w / cols;
    let (s, u) = (src.as_ptr(), plan.u.as_ptr());
    for blk in 0..blocks {
        let j0 = blk * cols;
        let mut acc = [[_mm256_setzero_ps(); V]; K];
        for q in 0..plan.rows {
            // SAFETY: j0 + cols ≤ w; q < rows.
            let row = s.add(q * w + j0);
            let x: [__m256; V] = std::array::from_fn(|l| _mm256_loadu_ps(row.add(8 * l)));
            for (kk, a) in acc.iter_mut().enumerate() {
                let b = _mm256_broadcast_ss(&*u.add(q * K + kk));
                for (a, &x) in a.iter_mut().zip(&x) {
                    *a = _mm256_fmadd_ps(x, b, *a);
                }
            }
        }
        for (kk, a) in acc.iter().enumerate() {
            let o = t.as_mut_ptr().add(kk * stride + m + j0);
            for (l, a) in a.iter().enumerate() {
                _mm256_storeu_ps(o.add(8 * l), *a);
            }
        }
    }
    vertical_columns(src, w, plan, t, stride, blocks * cols);
}

/// `out(j, Σ_k Σ_m v_k(m)·(T_k[j + m] + T_k[j − m]))` for every column j
/// (the centre tap once).
fn horizontal(t: &[f32], w: usize, plan: &Plan, stride: usize, sums: &mut Vec<f32>, mut out: impl FnMut(usize, f32)) {
    let mut first = 0;
    #[cfg(not(target_arch = "x86_64"))]
    let _ = sums;
    #[cfg(target_arch = "x86_64")]
    if super::rows::has_avx2_fma() {
        sums.resize(w, 0.0);
        // SAFETY: the CPU has AVX2 and FMA.
        first = unsafe { horizontal_avx2(t, w, plan, stride, sums) };
        for (j, &x) in sums.iter().enumerate().take(first) {
            out(j, x);
        }
    }
    let (m, k) = (plan.reach, plan.rank);
    for j in first..w {
        let mut acc = 0.0f32;
        for kk in 0..k {
            let tk = &t[kk * stride + m..];
            let v = &plan.v[kk * (m + 1)..(kk + 1) * (m + 1)];
            acc += v[0] * t[kk * stride + m + j];
            for mm in 1..=m {
                acc += v[mm] * (tk[j + mm] + t[kk * stride + m + j - mm]);
            }
        }
        out(j, acc);
    }
}

/// `horizontal` for whole blocks of 32 columns (four accumulators: the
/// sum's chain is K·(M + 1) long); returns the first column not done.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(unsafe_op_in_unsafe_fn)]
unsafe fn horizontal_avx2(t: &[f32], w: usize, plan: &Plan, stride: usize, sums: &mut [f32]) -> usize {
    use std::arch::x86_64::*;
    let (m, k) = (plan.reach, plan.rank);
    let blocks = w / 32;
    for blk in 0..blocks {
        let j0 = blk * 32;
        let mut acc = [_mm256_setzero_ps(); 4];
        for kk in 0..k {
            // SAFETY: the centre is M texels into a row of W + 2M; |offsets| ≤ M.
            let c = t.as_ptr().add(kk * stride + m + j0);
            let v = plan.v.as_ptr().add(kk * (m + 1));
            let b = _mm256_broadcast_ss(&*v);
            for (l, a) in acc.iter_mut().enumerate() {
                *a = _mm256_fmadd_ps(_mm256_loadu_ps(c.add(8 * l)), b, *a);
            }
            for mm in 1..=m {
                let b = _mm256_broadcast_ss(&*v.add(mm));
                let (p, q) = (c.add(mm), c.sub(mm));
                for (l, a) in acc.iter_mut().enumerate() {
                    let x = _mm256_add_ps(_mm256_loadu_ps(p.add(8 * l)), _mm256_loadu_ps(q.add(8 * l)));
                    *a = _mm256_fmadd_ps(x, b, *a);
                }
            }
        }
        for (l, a) in acc.iter().enumerate() {
            _mm256_storeu_ps(sums.as_mut_ptr().add(j0 + 8 * l), *a);
        }
    }
    blocks * 32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::rows::{latlong_row, phong_radial, Rows};
    use crate::filter::{Filter, Quality};
    use crate::image::Image;

    /// An image with structure at every scale and a spot `spot`× brighter.
    fn scene(w: usize, h: usize, spot: f32) -> Image {
        Image::from_fn(w, h, |x, y| {
            let hot = if (x as i64 - w as i64 / 3).abs() < 3 && (y as i64 - h as i64 / 3).abs() < 2 { spot } else { 0.0 };
            [((x * 7 + y * 3) % 11) as f32 * 0.3 + 0.05 + hot, (y % 5) as f32 + 0.1, 1.0 + (x % 3) as f32 + (x / 9 % 2) as f32]
        })
    }

    /// The plans of every row that gets one, for a filter and s.
    fn plans(f: &Filter, s: f64) -> Vec<(usize, Plan)> {
        let level = &f.pyramid.levels[f.level_for(s)];
        let x_min = lobe::truncation_cos(s, f.energy_dropped);
        (0..level.height).filter_map(|i| plan(level, i, s, x_min, x_min.acos(), f.energy_dropped).map(|p| (i, p))).collect()
    }

    /// A plan's stored kernel against the exact Phong weights over its box,
    /// in f64: the L1 error stays within the bound it was accepted under
    /// (ε of Σ w) plus the rounding of its f32 factors (computed), at every
    /// rank the plans chose, on grids from 64 to 1024 wide, tolerances from
    /// 1e-3 to 1e-9, and broad lobes (s from 1, integer s included, where
    /// `max(0, 1 − g t)^s` is a polynomial but for its kink at the horizon:
    /// no plan of rank 2 or more may reach it, for there its bound does not
    /// hold — a NaN bound once let such plans through, checked). The bound is the Chebyshev
    /// remainder; with its interval taken 4× too short it lets rows through
    /// above ε (checked).
    #[test]
    fn a_plans_error_is_within_its_bound() {
        let mut ranks = [0usize; MAX_RANK + 1];
        for (w, s) in [(1024usize, 2048.0), (512, 575.0), (256, 160.0), (128, 45.0), (64, 12.0), (128, 4.5), (128, 3.0), (128, 2.0), (128, 1.0), (256, 1.5)] {
            let im = scene(w, w / 2, 50.0);
            let f = Filter::new(&im, Quality::Default.params());
            let level = &f.pyramid.levels[0];
            for tol in [1e-3, 1e-6, 1e-9] {
                let x_min = lobe::truncation_cos(s, tol);
                for i in (0..level.height).step_by(3) {
                    let Some(p) = plan(level, i, s, x_min, x_min.acos(), tol) else { continue };
                    ranks[p.rank] += 1;
                    let (err, total, rounding) = box_error(level, i, s, &p);
                    let (st, ct) = crate::dir::latlong_row_theta(i, level.height).sin_cos();
                    let corner = (p.r0..p.r0 + p.rows).map(|r| ct * level.cos_theta[r] + st * level.sin_theta[r] * (2.0 * PI * p.reach as f64 / w as f64).cos()).fold(f64::INFINITY, f64::min);
                    // Rank 1 needs only a Lipschitz f (the mean-value theorem), which
                    // it is for s ≥ 1 across the kink; a higher rank needs C^K.
                    assert!(corner > 0.0 || p.rank == 1, "{w} wide, s {s}, tol {tol:e}, row {i}, rank {}: the box reaches the horizon (x = {corner})", p.rank);
                    assert!(err <= tol * total + rounding, "{w} wide, s {s}, tol {tol:e}, row {i}, rank {}: L1 error {:e} of Σ w (rounding {:e})", p.rank, err / total, rounding / total);
                    assert!((p.wsum - total).abs() <= tol * total + rounding, "row {i}: Σ w {} against {total}", p.wsum);
                }
            }
        }
        assert!(ranks[1..].iter().filter(|&&n| n > 0).count() >= 4, "plans of too few ranks exercised: {ranks:?}");
    }

    /// The L1 distance of a plan's stored kernel from the exact weights over
    /// its box, the box's exact Σ w (each ±m twice), and a bound on what
    /// rounding the factors to f32 adds to the distance (each factor within
    /// 2⁻²⁴ of its f64 value: a product within 2⁻²³ of theirs), in f64.
    fn box_error(level: &Level, i: usize, s: f64, p: &Plan) -> (f64, f64, f64) {
        let (st, ct) = crate::dir::latlong_row_theta(i, level.height).sin_cos();
        let (mut err, mut total, mut rounding) = (0.0f64, 0.0f64, 0.0f64);
        for q in 0..p.rows {
            let r = p.r0 + q;
            for m in 0..=p.reach {
                let x = ct * level.cos_theta[r] + st * level.sin_theta[r] * (2.0 * PI * m as f64 / level.width as f64).cos();
                let exact = level.solid_angle[r] * x.max(0.0).powf(s);
                let product = |k: usize| p.u[q * p.rank + k] as f64 * p.v[k * (p.reach + 1) + m] as f64;
                let approx: f64 = (0..p.rank).map(product).sum();
                let twice = if m == 0 { 1.0 } else { 2.0 };
                err += twice * (approx - exact).abs();
                total += twice * exact;
                rounding += twice * (0..p.rank).map(|k| product(k).abs()).sum::<f64>() * 2f64.powi(-23) * (1.0 + 1e-6);
            }
        }
        (err, total, rounding)
    }

    /// Separable rows against the direct row kernel at the same rows
    /// (`latlong_row`, the portable sum). Both are normalised sums, so they
    /// differ by at most 2·L_max·Σ|w̃ − w_cap| / Σ w_cap, L_max the brightest
    /// texel of the rows read, and Σ|w̃ − w_cap| ≤ (the plan's L1 error over
    /// its box) + (the box's weight outside the truncated cap), both
    /// computed here; plus f32 rounding. On widths with whole AVX2 blocks
    /// and with tails, a source 10³ brighter than its surroundings, and
    /// enough rows planned. (Dropping one source row or one offset from a
    /// pass fails it, checked.)
    #[test]
    fn separable_rows_match_the_direct_row_kernel() {
        let mut planned = 0;
        for (w, h) in [(1024usize, 512usize), (200, 100), (256, 128)] {
            let im = scene(w, h, 1e3);
            let f = Filter::new(&im, Quality::Default.params());
            for s in [2048.0, 600.0, 150.0, 40.0] {
                let level = &f.pyramid.levels[f.level_for(s)];
                let lw = level.width;
                let radial = phong_radial(s, lobe::truncation_cos(s, f.energy_dropped));
                let mut scratch = Scratch::default();
                for (i, p) in plans(&f, s) {
                    let (mut sep, mut direct) = (vec![[0.0f32; 3]; lw], vec![[0.0f32; 3]; lw]);
                    apply(level, &p, &mut scratch, &mut sep);
                    let cap = latlong_row::<false, _>(level, i, &radial, Rows::Normalised, &mut direct);
                    let (err, total, _) = box_error(level, i, s, &p);
                    let read = p.r0 * lw..(p.r0 + p.rows) * lw;
                    let l_max = [&level.r, &level.g, &level.b].iter().flat_map(|c| &c[read.clone()]).fold(0.0f32, |a, &b| a.max(b)) as f64;
                    let spread = 2.0 * l_max * (err + (total - cap).abs()) / cap;
                    for (j, (a, b)) in sep.iter().zip(&direct).enumerate() {
                        for c in 0..3 {
                            let bound = spread + 2e-6 * b[c].abs() as f64;
                            assert!(((a[c] - b[c]).abs() as f64) <= bound, "{w}x{h} s {s} row {i} col {j} rank {}: {} separable, {} direct (bound {bound:e})", p.rank, a[c], b[c]);
                        }
                    }
                    planned += 1;
                }
            }
        }
        assert!(planned >= 400, "{planned} separable rows checked");
    }

    /// A constant environment stays that constant in every separable row
    /// (white furnace): the normaliser is the stored kernel's own sum.
    #[test]
    fn separable_rows_keep_a_constant() {
        let im = Image::from_fn(512, 256, |_, _| [3.0, 3.0, 3.0]);
        let f = Filter::new(&im, Quality::Default.params());
        let mut checked = 0;
        for s in [2048.0, 300.0] {
            let level = &f.pyramid.levels[f.level_for(s)];
            let mut scratch = Scratch::default();
            for (_, p) in plans(&f, s) {
                let mut row = vec![[0.0f32; 3]; level.width];
                apply(level, &p, &mut scratch, &mut row);
                for px in &row {
                    for &c in px {
                        assert!((c - 3.0).abs() < 3e-5, "s {s} rank {}: {px:?}", p.rank);
                    }
                }
                checked += 1;
            }
        }
        assert!(checked >= 100, "{checked} rows");
    }
}

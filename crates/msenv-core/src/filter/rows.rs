//! `S(·, s)` on the lat-long grid of one pyramid level by tabulated row
//! kernels: the weight between two texels depends only on their rows and
//! column offset, so `x^s` is tabulated once per row pair and the filter is
//! multiply-adds (portable, and register-blocked AVX2 four output rows at a
//! time); rows near the poles, where a lobe's cap covers whole source rows,
//! by FFT along the row (`polar_rows`); Phong's rows elsewhere, where it is
//! cheaper, by a separable kernel of low rank (`separable`).

use super::Filter;
use super::polar_rows::PolarRows;
use super::separable;
use super::texel::cap_rows;
use crate::image::Image;
use crate::lobe;
use crate::pyramid::Level;
use std::f64::consts::PI;

/// `S(·, s)` on the lat-long grid of one pyramid level, the whole sphere
/// (see `Filter::latlong_map`).
pub struct LatLongMap {
    pub image: Image,
}

/// What a row map convolves with: the weight `w(x)` of a source texel at
/// cosine `x = d·ω` from the output direction (the row map multiplies it by
/// the texel's solid angle), over the cap `x ≥ x_min`, `θ_c = acos x_min`.
/// Phong's is `x^s` (`latlong_map`); the microfacet kernels' are theirs
/// times a level's window (`kernel_map`).
pub(super) struct Radial<F: Fn(f64) -> f64 + Sync> {
    pub weight: F,
    pub x_min: f64,
    pub theta_c: f64,
}

impl<F: Fn(f64) -> f64 + Sync> Radial<F> {
    pub fn new(weight: F, x_min: f64) -> Self {
        Radial { weight, x_min, theta_c: x_min.clamp(-1.0, 1.0).acos() }
    }
}

/// Phong's row weight `x^s` over the cap `x ≥ x_min` (`latlong_map`'s),
/// by the branch-free pow (vectorises; within 1e-12 of `powf`).
pub(super) fn phong_radial(s: f64, x_min: f64) -> Radial<impl Fn(f64) -> f64 + Sync> {
    Radial::new(move |x: f64| lobe::pow_unit(x.max(1e-300), s), x_min)
}

/// The angle from a pole within which a row map over a cap of angular
/// radius `theta_c` computes rows by FFT: 1.5 cap radii, where the cap
/// covers whole source rows; `None` for a cap wider than 0.25 rad, which
/// covers whole rows almost everywhere (`latlong_map` then computes none by
/// FFT, its broad lobes' maps being small; `kernel_map` all of them).
pub(super) fn polar_band(theta_c: f64) -> Option<f64> {
    if theta_c > 0.25 { None } else { Some(1.5 * theta_c) }
}

/// A row map's rows: per row `Σ w ΔΩ L` normalised by the row's `Σ w ΔΩ`
/// (`Normalised`: the filtered radiance; where the cap held no texel, the
/// texels themselves), or the sums as they are (`Raw`), beside the
/// weight sum per row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Rows {
    Normalised,
    Raw,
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
    /// invariance), so a level ≥ 1 is read splatted onto them
    /// (`Pyramid::centred`) and the lobe sharpened by the splat's spread
    /// (`lobe::deblurred`).
    ///
    /// Rows whose centre is within `polar_cap(s)` of a pole are computed by
    /// FFT along the row (`polar_rows`): there the lobe's cap covers whole
    /// source rows, and the direct convolution of such a row costs ~10–40×
    /// an equatorial one. Where the CPU has AVX2, rows whose kernel a
    /// separable one of low rank stands in for within the truncation's
    /// bound, at fewer multiply-adds, are computed that way (`separable`).
    /// The map covers the whole sphere.
    pub fn latlong_map(&self, s: f64) -> LatLongMap {
        self.latlong_map_with(s, true, true)
    }

    /// `latlong_map`; `simd`: allow the AVX2 kernel (else the portable
    /// one); `low_rank`: allow the separable rows (`separable`) where the CPU
    /// has AVX2 and they pay.
    fn latlong_map_with(&self, s: f64, simd: bool, low_rank: bool) -> LatLongMap {
        use rayon::prelude::*;
        let level = self.pyramid.centred(self.level_for(s));
        let (w, h) = (level.width, level.height);
        // The lobe sharpened by the splat's own blur (`lobe::deblurred`).
        let s = lobe::deblurred(s, level.spread);
        let radial = phong_radial(s, lobe::truncation_cos(s, self.energy_dropped));
        let polar = self.polar_cap(s);
        let polar_row = |i| is_polar_row(i, h, polar);
        let plans: Vec<Option<separable::Plan>> = if low_rank && simd && has_avx2_fma() {
            (0..h).into_par_iter().map(|i| if polar_row(i) { None } else { separable::plan(level, i, s, radial.x_min, radial.theta_c, self.energy_dropped) }).collect()
        } else {
            vec![None; h]
        };
        let (mut image, _) = row_map(level, &radial, polar_row, |i| plans[i].is_some(), Rows::Normalised, simd);
        image.data.par_chunks_mut(w).zip(plans.par_iter()).for_each_init(separable::Scratch::default, |scratch, (row, plan)| {
            if let Some(plan) = plan {
                separable::apply(level, plan, scratch, row);
            }
        });
        LatLongMap { image }
    }

    /// Angle from a pole within which `latlong_map` computes rows by FFT:
    /// 1.5 truncated lobe radii (0 for broad lobes, whose maps are small
    /// anyway).
    pub fn polar_cap(&self, s: f64) -> f64 {
        let theta_c = lobe::truncation_cos(s, self.energy_dropped).clamp(-1.0, 1.0).acos();
        polar_band(theta_c).unwrap_or(0.0)
    }
}

/// Whether this CPU runs the AVX2 + FMA kernels.
pub(super) fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The radial filter `radial` on the lat-long grid of `level`, every row
/// but those where `skip(i)` (left zero, their weight sum 0): those where
/// `by_fft(i)` by FFT along the row (`polar_rows`), the others by the
/// direct row kernels (register-blocked AVX2 where the CPU has it and
/// `simd`, else portable). Returns the rows as `rows` asks, and each row's
/// weight sum `Σ w ΔΩ`.
pub(super) fn row_map<F: Fn(f64) -> f64 + Sync>(level: &Level, radial: &Radial<F>, by_fft: impl Fn(usize) -> bool + Sync, skip: impl Fn(usize) -> bool + Sync, rows: Rows, simd: bool) -> (Image, Vec<f64>) {
    use rayon::prelude::*;
    let (w, h) = (level.width, level.height);
    let mut out = Image::new(w, h);
    let mut wsums = vec![0.0f64; h];
    let by_fft = |i: usize| by_fft(i) && !skip(i);
    let fft_rows: Vec<usize> = (0..h).filter(|&i| by_fft(i)).collect();
    #[cfg(not(target_arch = "x86_64"))]
    let _ = simd;
    #[cfg(target_arch = "x86_64")]
    let fast = simd && has_avx2_fma();
    // The rows are wrapped by the widest reach of the rows the blocked
    // kernel computes, not by W/2: at s = 2048 on 1024×512 that is ~110
    // texels, and the padded copy 7.6 MB instead of 12.6.
    #[cfg(target_arch = "x86_64")]
    let padded = fast.then(|| {
        let pad = (0..h).filter(|&i| !by_fft(i) && !skip(i)).map(|i| reach_bound(crate::dir::latlong_row_theta(i, h), radial.theta_c, w)).max().unwrap_or(0);
        Padded::new(level, pad)
    });
    #[cfg(target_arch = "x86_64")]
    let blocked = if let Some(p) = &padded {
        let sums: Vec<(usize, f64)> = out
            .data
            .par_chunks_mut(QROWS * w)
            .enumerate()
            .flat_map_iter(|(g, group)| {
                let wanted: Vec<usize> = (g * QROWS..(g * QROWS + group.len() / w)).filter(|&i| !by_fft(i) && !skip(i)).collect();
                let sums = if wanted.is_empty() {
                    vec![]
                } else {
                    // SAFETY: the CPU supports AVX2 and FMA (`fast`).
                    unsafe { latlong_rows_blocked(level, p, g * QROWS, &wanted, radial, rows, group) }
                };
                wanted.into_iter().zip(sums)
            })
            .collect();
        for (i, s) in sums {
            wsums[i] = s;
        }
        true
    } else {
        false
    };
    #[cfg(not(target_arch = "x86_64"))]
    let blocked = false;
    if !blocked {
        let sums: Vec<f64> = out
            .data
            .par_chunks_mut(w)
            .enumerate()
            .map(|(i, out_row)| if by_fft(i) || skip(i) { 0.0 } else { latlong_row::<false, _>(level, i, radial, rows, out_row) })
            .collect();
        for (i, s) in sums.into_iter().enumerate() {
            if !by_fft(i) && !skip(i) {
                wsums[i] = s;
            }
        }
    }
    if !fft_rows.is_empty() {
        // Rows in mirror pairs about the equator (`PolarRows::row`): row i
        // of the top half with row H − 1 − i of the bottom half, where both
        // are FFT rows; any other FFT row (the middle row of an odd H, or a
        // row whose mirror is not an FFT row) alone.
        let fft = PolarRows::new(level, &fft_rows, radial.theta_c);
        let paired = |i: usize| by_fft(i) && by_fft(h - 1 - i) && i != h - 1 - i;
        let (top, bottom) = out.data.split_at_mut(h / 2 * w);
        let mut sums: Vec<(usize, f64)> = top
            .par_chunks_mut(w)
            .zip(bottom.par_chunks_mut(w).rev())
            .enumerate()
            .filter(|(i, _)| paired(*i))
            .map_init(|| fft.scratch(), |t, (i, (row, mirror))| (i, fft.row(level, i, radial, rows, t, row, Some(mirror))))
            .flat_map_iter(|(i, s)| [(i, s), (h - 1 - i, s)])
            .collect();
        let single: Vec<(usize, f64)> = out
            .data
            .par_chunks_mut(w)
            .enumerate()
            .filter(|(i, _)| by_fft(*i) && !paired(*i))
            .map_init(|| fft.scratch(), |t, (i, row)| (i, fft.row(level, i, radial, rows, t, row, None)))
            .collect();
        sums.extend(single);
        for (i, s) in sums {
            wsums[i] = s;
        }
    }
    (out, wsums)
}

/// Whether output row i of a grid h rows high is within `polar` (a
/// `Filter::polar_cap`) of a pole: `latlong_map` computes it by FFT.
pub(super) fn is_polar_row(i: usize, h: usize, polar: f64) -> bool {
    let theta = crate::dir::latlong_row_theta(i, h);
    theta < polar || theta > PI - polar
}

/// The azimuth offsets through which a source row reaches an output row:
/// `A + B cos(2πm/W) ≥ x_min` for |m| ≤ m_max (`A = cos θi cos θr`,
/// `B = sin θi sin θr`, m ≤ W/2); None when no texel of the row is in the
/// cap. The row kernels and the FFT polar rows both take it from here.
#[inline]
pub(super) fn row_pair_reach(a: f64, b: f64, x_min: f64, w: usize) -> Option<usize> {
    if a + b < x_min {
        return None;
    }
    let half = w / 2;
    Some(if b <= 1e-12 || (x_min - a) / b <= -1.0 {
        half
    } else {
        ((((x_min - a) / b).acos() * w as f64 / (2.0 * PI)).floor() as usize).min(half)
    })
}

/// An upper bound of `row_pair_reach` over every source row for output
/// row polar angle `theta` and a cap of angular radius `theta_c`: a cap
/// that holds no pole spans `asin(sin θc / sin θ)` of azimuth at its widest
/// (the longitude half-width of a spherical cap), plus two texels for the
/// rounding of `row_pair_reach`'s arc cosine; W/2 for a cap over a pole.
fn reach_bound(theta: f64, theta_c: f64, w: usize) -> usize {
    let half = w / 2;
    if theta - theta_c <= 0.0 || theta + theta_c >= PI {
        return half;
    }
    let dphi = (theta_c.sin() / theta.sin()).min(1.0).asin();
    ((dphi * w as f64 / (2.0 * PI)).floor() as usize + 2).min(half)
}

/// A level's planes with every row wrapped by `pad` texels on each side
/// (at most W/2), so any azimuth offset |m| ≤ pad of any column is one
/// unaligned load.
#[cfg(target_arch = "x86_64")]
struct Padded {
    pad: usize,
    stride: usize,
    planes: [Vec<f32>; 3],
    /// cos(2πm/W) for m = 0 … pad.
    cos_m: Vec<f64>,
}

#[cfg(target_arch = "x86_64")]
impl Padded {
    fn new(level: &Level, pad: usize) -> Self {
        let (w, h) = (level.width, level.height);
        let pad = pad.min(w / 2);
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
unsafe fn latlong_rows_blocked<F: Fn(f64) -> f64 + Sync>(level: &Level, p: &Padded, first: usize, wanted: &[usize], radial: &Radial<F>, mode: Rows, out: &mut [[f32; 3]]) -> Vec<f64> {
    use std::arch::x86_64::*;
    let (w, h) = (level.width, level.height);
    let (x_min, theta_c) = (radial.x_min, radial.theta_c);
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
                    let Some(m_max) = row_pair_reach(a, b, x_min, w) else {
                        return vec![];
                    };
                    // The loads below rely on it (`reach_bound`, tested).
                    assert!(m_max <= p.pad, "row pair ({i}, {r}) reaches {m_max} texels, past the padding of {}", p.pad);
                    let da = level.solid_angle[r];
                    let x: Vec<f64> = p.cos_m[..=m_max].iter().map(|&c| a + b * c).collect();
                    let xs: Vec<f64> = x.iter().map(|&x| (radial.weight)(x)).collect();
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
        if mode == Rows::Raw {
            for (px, sum) in row.iter_mut().zip(&sums) {
                *px = sum[q];
            }
            continue;
        }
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
    taps.iter().map(|t| t.wsum).collect()
}

/// One output row of `Filter::latlong_map`. `FMA`: fused multiply-adds
/// (only where the CPU has them; elsewhere `mul_add` would be a libm call).
#[inline(always)]
pub(super) fn latlong_row<const FMA: bool, F: Fn(f64) -> f64 + Sync>(level: &Level, i: usize, radial: &Radial<F>, mode: Rows, out_row: &mut [[f32; 3]]) -> f64 {
    let (w, h) = (level.width, level.height);
    let (x_min, theta_c) = (radial.x_min, radial.theta_c);
    let (st, ct) = crate::dir::latlong_row_theta(i, h).sin_cos();
    let theta_i = ct.acos();
    let (r0, r1) = cap_rows(theta_i, theta_c, h);
    let mut acc = [vec![0.0f32; w], vec![0.0f32; w], vec![0.0f32; w]];
    let mut wsum = 0.0f64;
    let mut kernel: Vec<f32> = Vec::with_capacity(w);
    // The source row, wrapped by m_max texels on each side, per channel
    // (a copy per row pair, far cheaper than the (m_max + 1)·W multiply-adds
    // that read it, and no padded copy of the whole level in memory).
    let mut padded = [vec![0.0f32; 2 * w + 2], vec![0.0f32; 2 * w + 2], vec![0.0f32; 2 * w + 2]];
    for r in r0..=r1 {
        let a = ct * level.cos_theta[r];
        let b = st * level.sin_theta[r];
        let Some(m_max) = row_pair_reach(a, b, x_min, w) else { continue };
        let da = level.solid_angle[r];
        kernel.clear();
        for m in 0..=m_max {
            let x = a + b * (2.0 * PI * m as f64 / w as f64).cos();
            kernel.push(if x >= x_min { (da * (radial.weight)(x)) as f32 } else { 0.0 });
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
    if mode == Rows::Raw {
        for (j, px) in out_row.iter_mut().enumerate() {
            *px = [acc[0][j], acc[1][j], acc[2][j]];
        }
        return wsum;
    }
    if wsum <= 0.0 {
        // A lobe far sharper than this level: the texels themselves.
        for (j, px) in out_row.iter_mut().enumerate() {
            let k = i * w + j;
            *px = [level.r[k], level.g[k], level.b[k]];
        }
        return wsum;
    }
    let inv = (1.0 / wsum) as f32;
    for (j, px) in out_row.iter_mut().enumerate() {
        *px = [acc[0][j] * inv, acc[1][j] * inv, acc[2][j] * inv];
    }
    wsum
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
    use crate::filter::Quality;

    /// A map read from a splatted level (`Pyramid::centred`, two splats
    /// down) with the lobe sharpened by the splat's spread
    /// (`lobe::deblurred`) against the exact filter (every level-0 texel
    /// at its centre, the same truncation), over the lobe of a one-texel
    /// sun 4·10⁴ brighter than the sky, at 16 sub-texel positions of the
    /// coarse grid. Measured worst / mean relative error over the lobes:
    /// 0.56 % / 0.21 %; without the sharpening (the splat's blur left in)
    /// 3.1 % / 1.5 %; from the box-mean level at its texel centres (the
    /// row kernels before splatting) 27 % / 8.5 %.
    #[test]
    fn maps_from_splatted_levels_match_the_exact_filter_around_a_sun() {
        let s = 64.0;
        let (mut worst, mut sum, mut count) = (0.0f64, 0.0, 0usize);
        for (sx, sy) in (0..16).map(|k| (200 + k % 4, 90 + k / 4)) {
            let im = Image::from_fn(512, 256, |x, y| if (x, y) == (sx, sy) { [2000.0; 3] } else { [0.05; 3] });
            let f = Filter::new(&im, Quality::Default.params());
            assert_eq!(f.level_for(s), 2, "the test reads a level two splats down");
            let map = f.latlong_map(s);
            let x_min = lobe::truncation_cos(s, f.energy_dropped);
            let (w, h) = (map.image.width, map.image.height);
            for y in 0..h {
                for x in 0..w {
                    let d = crate::dir::latlong_texel_dir(x, y, w, h);
                    let exact = crate::filter::eval_level(&f.pyramid.levels[0], d, s, x_min)[1] as f64;
                    if exact > 1.0 {
                        let e = (map.image.data[y * w + x][1] as f64 - exact).abs() / exact;
                        worst = worst.max(e);
                        sum += e;
                        count += 1;
                    }
                }
            }
        }
        let mean = sum / count as f64;
        assert!(count > 100, "{count} texels in the lobes");
        assert!(worst < 0.015 && mean < 0.006, "worst {worst}, mean {mean}");
    }

    /// The polar rows, by FFT, against the direct row kernel at the same
    /// rows (`latlong_row` computes any row): the same sum, to f32 rounding,
    /// on even and odd widths, with a source 10⁴ brighter than the rest at
    /// the pole (a spectrum mixes it into every dark texel of its row); at
    /// level 0 and, on the 1024×512 sky at s = 900, a splatted level with
    /// its sharpened lobe, as `latlong_map` reads them.
    #[test]
    fn polar_rows_by_fft_match_the_direct_row_kernel() {
        let mut total = 0;
        let mut splatted = 0;
        for (w, h) in [(256usize, 128usize), (200, 100), (45, 22), (1, 64), (2, 64), (3, 64), (1024, 512)] {
            let im = Image::from_fn(w, h, |x, y| {
                let spot = if y == 1 && x % 17 < 2 { 1e4 } else { 0.0 };
                [((x * 7 + y * 3) % 11) as f32 * 0.3 + spot, (y % 5) as f32 + 0.1, 1.0 + (x % 3) as f32]
            });
            let f = Filter::new(&im, Quality::Default.params());
            // The 1024×512 sky is here for s = 900, which reads level 1.
            for s in if w == 1024 { vec![900.0] } else { vec![900.0, 5000.0, 30000.0] } {
                let map = f.latlong_map(s);
                let l = f.level_for(s);
                let level = f.pyramid.centred(l);
                splatted += usize::from(l > 0);
                let (lw, lh) = (level.width, level.height);
                let s = lobe::deblurred(s, level.spread);
                let radial = phong_radial(s, lobe::truncation_cos(s, f.energy_dropped));
                let polar = f.polar_cap(s);
                let mut checked = 0;
                for i in (0..lh).filter(|&i| is_polar_row(i, lh, polar)) {
                    let mut direct = vec![[0.0f32; 3]; lw];
                    latlong_row::<false, _>(level, i, &radial, Rows::Normalised, &mut direct);
                    for (p, q) in map.image.data[i * lw..(i + 1) * lw].iter().zip(&direct) {
                        for c in 0..3 {
                            let e = (p[c] - q[c]).abs() / q[c].abs().max(1e-3);
                            assert!(e < 2e-5, "{w}x{h} s {s} row {i}: {} by FFT, {} direct", p[c], q[c]);
                        }
                    }
                    checked += 1;
                }
                // A lobe whose polar cap holds no row centre has no FFT rows.
                assert!(checked >= 2 || polar < crate::dir::latlong_row_theta(1, lh), "{w}x{h} s {s}: the polar rows must be exercised ({checked})");
                total += checked;
            }
        }
        assert!(total >= 20, "{total} polar rows checked");
        assert!(splatted >= 1, "no splatted level checked");
    }

    /// Images one to three texels wide (the FFT's smallest lengths, which
    /// the fuzzer's bake reaches): a constant stays that constant in every
    /// row, the polar ones included (white furnace), and nothing is NaN.
    #[test]
    fn polar_rows_of_the_narrowest_images_keep_a_constant() {
        for w in 1..=3usize {
            let im = Image::from_fn(w, 64, |_, _| [2.0, 2.0, 2.0]);
            let f = Filter::new(&im, Quality::Default.params());
            for s in [900.0, 30000.0] {
                assert!(f.polar_cap(s) > crate::dir::latlong_row_theta(0, 64), "w {w} s {s}: no polar row");
                for p in &f.latlong_map(s).image.data {
                    for c in p {
                        assert!((c - 2.0).abs() < 1e-5, "w {w} s {s}: {p:?}");
                    }
                }
            }
        }
    }

    /// `reach_bound` bounds `row_pair_reach` over every source row of every
    /// output row (the blocked kernel's loads rely on it), on grids from 3
    /// to 2048 wide and caps from a fraction of a texel to past a pole; and
    /// it is tight, within a few texels and 12 % of the widest reach, on the
    /// rows the blocked kernel computes (else the padding would not shrink).
    #[test]
    fn reach_bound_bounds_every_row_pairs_reach() {
        let mut tight = 0;
        for (w, h) in [(3usize, 2usize), (8, 4), (45, 22), (200, 100), (1024, 512), (2048, 1024)] {
            let level = &crate::pyramid::Pyramid::new(&Image::new(w, h)).levels[0];
            for theta_c in [1e-3f64, 0.01, 0.05, 0.1064, 0.2, 0.5, 1.0, 1.6, 2.5, 3.1] {
                let x_min = theta_c.cos();
                for i in 0..h {
                    let theta = crate::dir::latlong_row_theta(i, h);
                    let (st, ct) = theta.sin_cos();
                    let bound = reach_bound(theta, theta_c, w);
                    let widest = (0..h).filter_map(|r| row_pair_reach(ct * level.cos_theta[r], st * level.sin_theta[r], x_min, w)).max();
                    if let Some(m) = widest {
                        assert!(m <= bound, "{w}x{h} θc {theta_c} row {i}: reach {m} past the bound {bound}");
                        // Tight where the blocked kernel reads (outside the FFT band
                        // of 1.5 cap radii): nearer a pole the cap's widest latitude
                        // falls between rows, and the bound is the continuous one.
                        if bound < w / 2 && w >= 200 && theta.min(PI - theta) >= 1.5 * theta_c {
                            assert!(bound <= m + 3 + m / 8, "{w}x{h} θc {theta_c} row {i}: bound {bound} far above the reach {m}");
                            tight += 1;
                        }
                    }
                }
            }
        }
        assert!(tight > 1000, "{tight} rows with a bound below W/2");
    }

    /// The register-blocked AVX2 row kernel against the portable one, on
    /// widths with and without whole 16-column blocks and a tail, lobes sharp
    /// (its polar rows come from the same FFT path in both, so they are
    /// compared with the direct kernel by the test above) and broad (whole
    /// rows in the cap).
    #[test]
    fn blocked_row_kernel_matches_the_portable_one() {
        for (w, h) in [(256usize, 128usize), (200, 100), (40, 20)] {
            let im = Image::from_fn(w, h, |x, y| {
                let spot = if (x as i64 - w as i64 / 3).abs() < 3 && (y as i64 - h as i64 / 4).abs() < 2 { 500.0 } else { 0.0 };
                [((x * 7 + y * 3) % 11) as f32 * 0.3 + spot, (y % 5) as f32 + 0.1, 1.0 + (x % 3) as f32]
            });
            let f = Filter::new(&im, Quality::Default.params());
            for s in [0.3, 4.0, 60.0, 900.0] {
                let (a, b) = (f.latlong_map_with(s, true, false), f.latlong_map_with(s, false, false));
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


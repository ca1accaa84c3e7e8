//! `S(·, s)` on a lat-long grid by spherical harmonics: the exact sum of
//! the reference, for any lobe that is a function of `d·ω`, at the cost of
//! two transforms.
//!
//! A zonal kernel `K(d·ω)` has the Legendre series
//!
//! ```text
//! K(x) = Σ_l K_l (2l+1)/(4π) P_l(x),   K_l = 2π ∫₋₁¹ K(x) P_l(x) dx,
//! ```
//!
//! and by the addition theorem `(2l+1)/(4π) P_l(d·ω) = Σ_m Y_lm(d) Y_lm(ω)`
//! (real, orthonormal `Y_lm`), so the reference's sum over source texels
//! (`reference`: every texel j at its centre ωⱼ, with its solid angle ΔΩⱼ)
//! is
//!
//! ```text
//! Σⱼ Lⱼ ΔΩⱼ K(d·ωⱼ) = Σ_lm K_l Y_lm(d) c_lm,   c_lm = Σⱼ Lⱼ ΔΩⱼ Y_lm(ωⱼ).
//! ```
//!
//! Nothing in it is approximate but the series' end: cut at degree L, the
//! sum is the reference's with `K` replaced by its partial series `K_L`, so
//! its error is at most `max|K − K_L| · Σⱼ Lⱼ ΔΩⱼ` — the lobe's own
//! truncation, whatever the environment holds (a sun, a texel of 10⁶ : 1).
//! No pyramid level, power centroid or splat is involved: `c_lm` is summed
//! over level 0's texels, exactly as the reference sums them. The result is
//! divided by the same sum for a constant 1 (the discrete furnace
//! `N(d) = Σⱼ ΔΩⱼ K(d·ωⱼ)`, m = 0 only), as the other evaluators
//! renormalise their weights: a constant environment then gives itself
//! exactly, where the reference's sum is off by its quadrature of the lobe
//! (below 1e-9 for lobes five source texels wide, ~1e-4 at one). For Phong,
//! `K_l` has a closed form (`lobe::legendre_coefficients`), and degree 255
//! holds `K` to f64 for s ≤ 1024 (DESIGN-level derivation there).
//!
//! Cost. The lat-long grid's rows are circles of constant θ, so both
//! transforms split: along a row, an FFT in azimuth (realfft); across rows,
//! the associated Legendre functions `P̄_lm(cos θ)` by their stable
//! three-term recurrence in l, shared by a row and its mirror (`P̄_lm(−x) =
//! (−1)^(l+m) P̄_lm(x)`). Analysis is `O(H·L²)` once per environment;
//! synthesis `O(H_out·L(s)²)` per lobe, `L(s) ∝ √s` — for the 128³ volume's
//! 33 shells a few tens of milliseconds in all, where the row kernels spent
//! ~300 ms (docs/PERFORMANCE.md).
//!
//! Written here, not taken from a crate: no maintained Rust crate computes
//! a spherical-harmonic transform of an equiangular lat-long grid with
//! per-row solid angles, mirror-row pairing and a real FFT along rows; the
//! recurrence is thirty lines and is tested against closed forms.

use crate::image::Image;
use crate::pyramid::Level;
use realfft::num_complex::Complex;
use realfft::RealFftPlanner;
use std::f64::consts::PI;

/// Below this, a sectoral seed `P̄_mm(cos θ)` (∝ sinᵐθ) is taken as zero
/// with every `P̄_lm` it starts: the recurrence in l grows it by less than
/// 10¹⁰⁰ for l ≤ 1023 at any θ (∝ (lθ/2)ᵐ/m! over sinᵐθ), so what is
/// dropped is below 10⁻¹⁰⁰ — and subnormal arithmetic is never reached.
const SEED_FLOOR: f64 = 1e-200;

/// The highest degree a lobe is expanded to. Phong's series reaches f64
/// below the peak by it for s ≤ 1024 (degree 181 holds s = 1024 to 1e-7;
/// `lobe::legendre_coefficients`).
pub const MAX_DEGREE: usize = 255;

/// The degree of a broad lobe's series, at most (whose clip at the horizon
/// makes it fall as a power of l, not a Gaussian: s = 2 needs degree 29 000
/// for 1e-7 by the tail's bound): its sup error is then 2.5e-3 of the peak
/// at s = 1 (the volume's innermost shell), 1.6e-4 at s = 1.54, 1.5e-5 at
/// s = 2, 3.1e-7 at s = 3 (measured on 20 001 points; the bound
/// `Plan::bound` reports is the tail's, ~20× above).
pub const BROAD_DEGREE: usize = 127;

/// Rows of a synthesised grid per lobe width `1/√s`: the Catmull-Rom
/// resampling into a layout's texels is what the grid costs in accuracy.
pub const GRID_TEXELS_PER_SIGMA: f64 = 2.5;

/// Below this shininess a lobe whose tail misses the tolerance at
/// `MAX_DEGREE` is broad (its clip's power law), not sharp.
const BROAD_S: f64 = 16.0;

/// What a series may drop, relative to the kernel's peak (the tail's bound).
pub const SERIES_TOLERANCE: f64 = 1e-7;

/// `Σ_{l > L} |K_l| (2l+1)/(4π)` for each L: a bound on `sup |K − K_L|`
/// (`|P_l| ≤ 1`), over the coefficients given (the terms past them are
/// not counted: give enough of them).
pub fn series_tails(zonal: &[f64]) -> Vec<f64> {
    let mut tails = vec![0.0; zonal.len()];
    let mut acc = 0.0;
    for l in (0..zonal.len()).rev() {
        tails[l] = acc;
        acc += zonal[l].abs() * (2 * l + 1) as f64 / (4.0 * PI);
    }
    tails
}

/// How one Phong lobe is convolved: its series, and the grid it is
/// synthesised on.
#[derive(Clone, Debug)]
pub struct Plan {
    /// `K_l`, l = 0 … the degree.
    pub zonal: Vec<f64>,
    pub width: usize,
    pub height: usize,
    /// The tail's bound on `sup |K − K_L|`, relative to the peak `(s+1)/(2π)`.
    pub bound: f64,
}

impl Plan {
    pub fn degree(&self) -> usize {
        self.zonal.len() - 1
    }

    /// The Phong lobe of shininess s on a grid with `texels_per_sigma`
    /// rows per lobe width `1/√s` (at least `BROAD_DEGREE + 1` rows, and
    /// enough columns for the degree): the least degree whose tail's bound
    /// is within
    /// `SERIES_TOLERANCE` of the peak, up to `MAX_DEGREE`; a broad lobe
    /// that needs more (s ≲ 3: the power-law tail) gets `BROAD_DEGREE`, a
    /// sharp one (s ≳ 2000: the Gaussian's width in l) none — `None`, as
    /// for s that is not a number ≥ 0.
    pub fn phong(s: f64, texels_per_sigma: f64) -> Option<Self> {
        if !(s >= 0.0 && s.is_finite()) {
            return None;
        }
        let all = crate::lobe::legendre_coefficients(s, 4 * MAX_DEGREE);
        let tails = series_tails(&all);
        let peak = crate::lobe::normalization(s);
        let degree = match (0..=MAX_DEGREE).find(|&l| tails[l] <= SERIES_TOLERANCE * peak) {
            Some(l) if s < BROAD_S => l.min(BROAD_DEGREE),
            Some(l) => l,
            None if s < BROAD_S => BROAD_DEGREE,
            None => return None,
        };
        // One grid size for every lobe up to s ≈ 260 (BROAD_DEGREE's), so a
        // voxel reading four neighbouring shells computes its taps once.
        let rows = (PI * texels_per_sigma / crate::lobe::sigma(s)).ceil() as usize;
        let height = rows.max(degree + 1).max(BROAD_DEGREE + 1).next_power_of_two();
        Some(Plan { zonal: all[..=degree].to_vec(), width: 2 * height, height, bound: tails[degree] / peak })
    }
}

/// The recurrence's coefficients for degrees up to `l_max`, stored per
/// order m for l = m … l_max (`index`).
struct Recurrence {
    l_max: usize,
    /// Start of order m's run in the (m, l) arrays.
    offset: Vec<usize>,
    /// `P̄_lm = α_lm (x P̄_{l−1,m} − β_lm P̄_{l−2,m})` for l ≥ m + 2.
    alpha: Vec<f64>,
    beta: Vec<f64>,
    /// `P̄_mm = seed_m · sinθ · P̄_{m−1,m−1}` ratio √((2m+1)/(2m)), and the
    /// real harmonics' √2 for m ≥ 1 folded into order 1's.
    seed_ratio: Vec<f64>,
}

impl Recurrence {
    fn new(l_max: usize) -> Self {
        let mut offset = Vec::with_capacity(l_max + 2);
        let mut n = 0;
        for m in 0..=l_max {
            offset.push(n);
            n += l_max + 1 - m;
        }
        offset.push(n);
        let mut alpha = vec![0.0; n];
        let mut beta = vec![0.0; n];
        for m in 0..=l_max {
            for l in m + 2..=l_max {
                let (lf, mf) = (l as f64, m as f64);
                alpha[offset[m] + l - m] = ((4.0 * lf * lf - 1.0) / (lf * lf - mf * mf)).sqrt();
                let l1 = lf - 1.0;
                beta[offset[m] + l - m] = ((l1 * l1 - mf * mf) / (4.0 * l1 * l1 - 1.0)).sqrt();
            }
        }
        let seed_ratio = (0..=l_max)
            .map(|m| match m {
                0 => 1.0 / (4.0 * PI).sqrt(),
                1 => (3.0f64 / 2.0).sqrt() * 2f64.sqrt(),
                _ => ((2 * m + 1) as f64 / (2 * m) as f64).sqrt(),
            })
            .collect();
        Self { l_max, offset, alpha, beta, seed_ratio }
    }

}

impl Recurrence {
    /// The sectoral seeds `Ȳ_mm(θ_r)` (∝ sinᵐθ; √2 included for m ≥ 1) of
    /// every order m ≤ `l_top` and row r (`y[r] = sin θ_r`), order-major:
    /// `seeds[m·R + r]`; below `SEED_FLOOR`, zero.
    fn seeds(&self, y: &[f64], l_top: usize) -> Vec<f64> {
        let rows = y.len();
        let mut seeds = vec![0.0; (l_top + 1) * rows];
        let mut seed = vec![1.0f64; rows];
        for m in 0..=l_top {
            let ratio = self.seed_ratio[m];
            for (r, v) in seed.iter_mut().enumerate() {
                *v *= ratio * if m == 0 { 1.0 } else { y[r] };
                if v.abs() < SEED_FLOOR {
                    *v = 0.0;
                }
            }
            seeds[m * rows..(m + 1) * rows].copy_from_slice(&seed);
        }
        seeds
    }

    /// Calls `f(l − m, p)` for l = m … `l_top`, `p[r] = Ȳ_lm(θ_r)` for
    /// every row (`x[r] = cos θ_r`; `seed`: the rows' `Ȳ_mm`, from
    /// `seeds`). The recurrence runs across all rows at once: the rows are
    /// independent, so each step is a vector operation over them (the
    /// recurrence is serial in l only).
    #[inline]
    fn for_each_degree(&self, m: usize, x: &[f64], seed: &[f64], l_top: usize, bufs: &mut [Vec<f64>; 3], mut f: impl FnMut(usize, &[f64])) {
        let rows = x.len();
        for b in bufs.iter_mut() {
            b.resize(rows, 0.0);
        }
        let [p2, p1, p0] = bufs;
        p1.copy_from_slice(seed);
        f(0, p1);
        if m == l_top {
            return;
        }
        let k = ((2 * m + 3) as f64).sqrt();
        for ((p, &s), &x) in p0.iter_mut().zip(seed).zip(x) {
            *p = k * x * s;
        }
        f(1, p0);
        let base = self.offset[m] - m;
        for l in m + 2..=l_top {
            // p2 ← p1 ← p0 ← the new degree.
            std::mem::swap(p2, p1);
            std::mem::swap(p1, p0);
            let (a, be) = (self.alpha[base + l], self.beta[base + l]);
            for ((p, (&q1, &q2)), &x) in p0.iter_mut().zip(p1.iter().zip(p2.iter())).zip(x) {
                *p = a * (x * q1 - be * q2);
            }
            f(l - m, p0);
        }
    }
}

/// `Σ a[i]·b[i]` in four lanes (vectorises; the order of the sum is fixed).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// The spherical-harmonic coefficients `c_lm` (three channels, cos and sin
/// parts) of a lat-long level's radiance weighted by its texels' solid
/// angles, to degree `l_max`.
pub struct Harmonics {
    rec: Recurrence,
    /// Per (m, l) (`Recurrence::offset`): `[cos r, g, b, sin r, g, b]`.
    coeffs: Vec<[f64; 6]>,
    /// `c_l0` of a constant 1 on the same grid (its only orders): the
    /// discrete furnace `N(d) = Σⱼ ΔΩⱼ K(d·ωⱼ)` is `Σ_l K_l Ȳ_l0(d) c_l0`.
    furnace: Vec<f64>,
}

/// A row's spectrum `Σ_c f_c e^{−imφ_c}` per channel for m = 0 … l_max (the
/// discrete sum, aliased as it is for m past the row's Nyquist).
fn row_spectrum(fft: &dyn realfft::RealToComplex<f64>, planes: [&[f32]; 3], l_max: usize, signal: &mut [f64], spectrum: &mut [Complex<f64>], out: &mut [[Complex<f64>; 3]]) {
    let w = signal.len();
    let phi0 = crate::dir::latlong_col_phi(0, w);
    for (c, plane) in planes.iter().enumerate() {
        for (s, &v) in signal.iter_mut().zip(plane.iter()) {
            *s = v as f64;
        }
        fft.process(signal, spectrum).expect("realfft: buffer lengths are the plan's");
        for (m, o) in out.iter_mut().enumerate().take(l_max + 1) {
            // X_k for k = m mod W, conjugated past the half (Hermitian).
            let k = m % w;
            let x = if k <= w / 2 { spectrum[k] } else { spectrum[w - k].conj() };
            // φ_c = φ₀ + 2πc/W: Σ f_c e^{−imφ_c} = e^{−imφ₀} X_m.
            o[c] = x * Complex::from_polar(1.0, -(m as f64) * phi0);
        }
    }
}

fn row_of(plane: &[f32], y: usize, w: usize) -> &[f32] {
    &plane[y * w..(y + 1) * w]
}

impl Harmonics {
    /// `c_lm` of `level` (its texel values at their centres, as the
    /// reference reads level 0), to degree `l_max`, all cores.
    pub fn new(level: &Level, l_max: usize) -> Self {
        use rayon::prelude::*;
        let rec = Recurrence::new(l_max);
        let (w, h) = (level.width, level.height);
        // Row r (northern half, the equator's row when h is odd) and its
        // mirror h − 1 − r.
        let pairs = h.div_ceil(2);
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(w);
        let zero = [Complex::default(); 3];
        // Per row pair: the row's and its mirror's spectra, per order.
        type Spectra = Vec<[Complex<f64>; 3]>;
        let spectra: Vec<(Spectra, Spectra)> = (0..pairs)
            .into_par_iter()
            .map_init(
                || (vec![0.0; w], vec![Complex::default(); w / 2 + 1]),
                |(signal, spectrum), r| {
                    let r2 = h - 1 - r;
                    let mut north = vec![zero; l_max + 1];
                    let mut south = vec![zero; l_max + 1];
                    row_spectrum(fft.as_ref(), [row_of(&level.r, r, w), row_of(&level.g, r, w), row_of(&level.b, r, w)], l_max, signal, spectrum, &mut north);
                    if r2 != r {
                        row_spectrum(fft.as_ref(), [row_of(&level.r, r2, w), row_of(&level.g, r2, w), row_of(&level.b, r2, w)], l_max, signal, spectrum, &mut south);
                    }
                    (north, south)
                },
            )
            .collect();
        let x: Vec<f64> = level.cos_theta[..pairs].to_vec();
        let seeds = rec.seeds(&level.sin_theta[..pairs], l_max);
        // Per order: c_lm = Σ_r Ȳ_lm(θ_r) · ΔΩ_r (row r's spectrum ± its
        // mirror's: + for even l+m, − for odd), for the cos and sin parts of
        // each channel — dot products over the rows.
        let per_order: Vec<Vec<[f64; 6]>> = (0..l_max + 1)
            .into_par_iter()
            .with_max_len(1)
            .map_init(
                || [vec![], vec![], vec![]],
                |bufs, m| {
                    let mut out = vec![[0.0f64; 6]; l_max + 1 - m];
                    let seed = &seeds[m * pairs..(m + 1) * pairs];
                    if seed.iter().all(|&v| v == 0.0) {
                        return out;
                    }
                    // src[k·R + r], k = 0…5: the even sums' [cos r, g, b,
                    // sin r, g, b]; k = 6…11: the odd differences'.
                    let mut src = vec![0.0; 12 * pairs];
                    for r in 0..pairs {
                        let (z, zs) = (spectra[r].0[m], spectra[r].1[m]);
                        let da = level.solid_angle[r];
                        for c in 0..3 {
                            let (e, o) = (z[c] + zs[c], z[c] - zs[c]);
                            src[c * pairs + r] = da * e.re;
                            src[(3 + c) * pairs + r] = -da * e.im;
                            src[(6 + c) * pairs + r] = da * o.re;
                            src[(9 + c) * pairs + r] = -da * o.im;
                        }
                    }
                    rec.for_each_degree(m, &x, seed, l_max, bufs, |j, p| {
                        let off = if j % 2 == 0 { 0 } else { 6 };
                        for (k, c) in out[j].iter_mut().enumerate() {
                            *c = dot(p, &src[(off + k) * pairs..(off + k + 1) * pairs]);
                        }
                    });
                    out
                },
            )
            .collect();
        // The constant's: each row's spectrum is W at m = 0 only, the
        // mirror's the same (so odd degrees cancel).
        let mut furnace = vec![0.0; l_max + 1];
        let mut bufs = [vec![], vec![], vec![]];
        rec.for_each_degree(0, &x, &seeds[..pairs], l_max, &mut bufs, |l, p| {
            if l % 2 == 0 {
                furnace[l] = (0..pairs).map(|r| p[r] * w as f64 * level.solid_angle[r] * if h - 1 - r != r { 2.0 } else { 1.0 }).sum();
            }
        });
        Self { rec, coeffs: per_order.concat(), furnace }
    }

    /// The degree the coefficients go to.
    pub fn l_max(&self) -> usize {
        self.rec.l_max
    }

    /// `Σ_lm K_l Y_lm(d) c_lm / N(d)` on the `width × height` lat-long
    /// grid's texel centres, for the zonal kernel's Legendre coefficients
    /// `zonal[l]` (`K_l`, l = 0 … L; L ≤ `l_max` and L < width/2, so the
    /// row's inverse FFT holds every order); `N(d)` the discrete furnace
    /// (the same sum for a constant 1), so a constant gives itself exactly;
    /// clamped at 0 (`S` is a mean of radiance; the series' end can leave it
    /// ~1e-15 below).
    pub fn convolve(&self, zonal: &[f64], width: usize, height: usize) -> Image {
        self.convolve_many(&[zonal], width, height).pop().expect("one image per kernel")
    }

    /// [`Harmonics::convolve`] of several kernels on one grid (a volume's
    /// shells), sharing the associated Legendre functions: per order m,
    /// every kernel's sums over l for every row are one matrix product,
    /// `G = A·P` with `A[(kernel, part), l] = K_l c_lm` and `P[l, row] =
    /// Ȳ_lm(θ_row)` (even and odd l+m apart), by `matrixmultiply`'s dgemm —
    /// a blocked kernel where the kernels one by one were axpys over the
    /// rows, each reading and writing its sums once per degree. A kernel
    /// of lower degree than another has zeros past its own. The same sums
    /// as one kernel at a time, in another order: the same images to f32
    /// rounding (tested).
    pub fn convolve_many(&self, zonals: &[&[f64]], width: usize, height: usize) -> Vec<Image> {
        use rayon::prelude::*;
        assert!(zonals.iter().all(|z| !z.is_empty()), "a zonal kernel of degree 0 at least");
        let Some(l_top) = zonals.iter().map(|z| z.len() - 1).max() else {
            return vec![];
        };
        assert!(l_top <= self.rec.l_max, "degree {l_top} past the coefficients' {}", self.rec.l_max);
        assert!(2 * l_top < width, "a {width}-wide grid cannot hold degree {l_top}");
        let (w, h) = (width, height);
        if h == 0 {
            return zonals.iter().map(|_| Image { width: w, height: 0, data: vec![] }).collect();
        }
        let pairs = h.div_ceil(2);
        let kernels = zonals.len();
        // Rows of G per parity: kernel-major, then the part k = 0…5
        // ([cos r, g, b, sin r, g, b]).
        let parts = 6 * kernels;
        let (y, x): (Vec<f64>, Vec<f64>) = (0..pairs).map(|r| crate::dir::latlong_row_theta(r, h).sin_cos()).unzip();
        let seeds = self.rec.seeds(&y, l_top);
        // Per order m: g[(parity · parts + kernel · 6 + k) · R + r], the
        // even (l+m) and odd sums of every kernel's part k at output row r.
        let per_order: Vec<Vec<f64>> = (0..l_top + 1)
            .into_par_iter()
            .with_max_len(1)
            .map_init(
                || [vec![], vec![], vec![]],
                |bufs, m| {
                    let mut g = vec![0.0; 2 * parts * pairs];
                    let seed = &seeds[m * pairs..(m + 1) * pairs];
                    if seed.iter().all(|&v| v == 0.0) {
                        return g;
                    }
                    let degrees = l_top + 1 - m;
                    let depth = [degrees.div_ceil(2), degrees / 2];
                    // P row-major (degree, row); A column-major (part, degree).
                    let mut p = depth.map(|d| vec![0.0; d * pairs]);
                    let mut a = depth.map(|d| vec![0.0; d * parts]);
                    let base = self.rec.offset[m];
                    self.rec.for_each_degree(m, &x, seed, l_top, bufs, |j, pv| {
                        let (par, q) = (j % 2, j / 2);
                        p[par][q * pairs..][..pairs].copy_from_slice(pv);
                        let c = &self.coeffs[base + j];
                        let col = &mut a[par][q * parts..][..parts];
                        for (z, out) in zonals.iter().zip(col.chunks_exact_mut(6)) {
                            let k = z.get(m + j).copied().unwrap_or(0.0);
                            for (o, &ci) in out.iter_mut().zip(c) {
                                *o = k * ci;
                            }
                        }
                    });
                    for par in 0..2 {
                        if depth[par] == 0 {
                            continue;
                        }
                        let out = &mut g[par * parts * pairs..][..parts * pairs];
                        // SAFETY: A is parts × depth with strides (1, parts),
                        // P depth × pairs with (pairs, 1), G parts × pairs
                        // with (pairs, 1): each buffer holds exactly its
                        // matrix, and G is not aliased.
                        unsafe {
                            matrixmultiply::dgemm(
                                parts,
                                depth[par],
                                pairs,
                                1.0,
                                a[par].as_ptr(),
                                1,
                                parts as isize,
                                p[par].as_ptr(),
                                pairs as isize,
                                1,
                                0.0,
                                out.as_mut_ptr(),
                                pairs as isize,
                                1,
                            );
                        }
                    }
                    g
                },
            )
            .collect();
        // The discrete furnace per kernel and output row pair (even and odd
        // degrees): the result is divided by it, so a constant environment
        // gives that constant exactly (the reference's own sum is off it by
        // its quadrature of the lobe: ~1e-4 for a lobe one source texel wide).
        let mut furnaces = vec![[vec![0.0; pairs], vec![0.0; pairs]]; kernels];
        let mut bufs = [vec![], vec![], vec![]];
        self.rec.for_each_degree(0, &x, &seeds[..pairs], l_top, &mut bufs, |l, p| {
            for (z, furnace) in zonals.iter().zip(furnaces.iter_mut()) {
                if let Some(&k) = z.get(l) {
                    let a = k * self.furnace[l];
                    for (f, &pv) in furnace[l % 2].iter_mut().zip(p) {
                        *f += a * pv;
                    }
                }
            }
        });
        let mut planner = RealFftPlanner::<f64>::new();
        let inverse = planner.plan_fft_inverse(w);
        let phi0 = crate::dir::latlong_col_phi(0, w);
        let phase: Vec<Complex<f64>> = (0..=l_top).map(|m| Complex::from_polar(if m == 0 { 1.0 } else { 0.5 }, m as f64 * phi0)).collect();
        // Each kernel's output row (a row pair's north: even + odd; its
        // mirror: even − odd): its spectrum per channel, g = g_cos − i g_sin
        // turned by the grid's phase, then the inverse FFT.
        let rows: Vec<Vec<[f32; 3]>> = (0..kernels * h)
            .into_par_iter()
            .map_init(
                || (vec![Complex::default(); w / 2 + 1], vec![0.0; w]),
                |(spec, signal), at_row| {
                    let (kernel, row) = (at_row / h, at_row % h);
                    let (r, sign) = if row < pairs { (row, 1.0) } else { (h - 1 - row, -1.0) };
                    let furnace = &furnaces[kernel];
                    let norm = 1.0 / (furnace[0][r] + sign * furnace[1][r]);
                    let mut out = vec![[0.0f32; 3]; w];
                    for ch in 0..3 {
                        spec.iter_mut().for_each(|z| *z = Complex::default());
                        for (m, g) in per_order.iter().enumerate() {
                            let at = |par: usize, k: usize| g[(par * parts + kernel * 6 + k) * pairs + r];
                            let cos = at(0, ch) + sign * at(1, ch);
                            let sin = at(0, 3 + ch) + sign * at(1, 3 + ch);
                            spec[m] = Complex::new(cos, -sin) * phase[m];
                        }
                        spec[0].im = 0.0;
                        if w % 2 == 0 {
                            // The Nyquist bin (even widths only) is real.
                            spec[w / 2].im = 0.0;
                        }
                        inverse.process(spec, signal).expect("realfft: buffer lengths are the plan's");
                        for (px, &v) in out.iter_mut().zip(signal.iter()) {
                            px[ch] = (v * norm).max(0.0) as f32;
                        }
                    }
                    out
                },
            )
            .collect();
        rows.chunks(h)
            .map(|image| Image { width: w, height: h, data: image.concat() })
            .collect()
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::lobe;
    use crate::reference::ExactReference;
    use crate::env::Environment;
    use crate::rng::SplitMix64;

    /// The real harmonics of degree ≤ 3 in closed form, in the lat-long's
    /// frame (polar axis +Y, azimuth φ as `dir` defines it).
    fn closed_form(l: usize, m: usize, theta: f64) -> f64 {
        let (y, x) = theta.sin_cos();
        let k = 1.0 / (4.0 * PI);
        let r2 = 2f64.sqrt();
        match (l, m) {
            (0, 0) => k.sqrt(),
            (1, 0) => (3.0 * k).sqrt() * x,
            (1, 1) => r2 * (3.0 * k / 2.0).sqrt() * y,
            (2, 0) => (5.0 * k).sqrt() * 0.5 * (3.0 * x * x - 1.0),
            (2, 1) => r2 * (5.0 * k / 6.0).sqrt() * 3.0 * x * y,
            (2, 2) => r2 * (5.0 * k / 24.0).sqrt() * 3.0 * y * y,
            (3, 0) => (7.0 * k).sqrt() * 0.5 * (5.0 * x * x * x - 3.0 * x),
            (3, 1) => r2 * (7.0 * k / 12.0).sqrt() * 1.5 * (5.0 * x * x - 1.0) * y,
            (3, 2) => r2 * (7.0 * k / 120.0).sqrt() * 15.0 * x * y * y,
            (3, 3) => r2 * (7.0 * k / 720.0).sqrt() * 15.0 * y * y * y,
            _ => unreachable!(),
        }
    }

    /// Every `Ȳ_lm` the recurrence gives, degree by degree for all rows.
    fn table(l_max: usize, thetas: &[f64]) -> Vec<Vec<Vec<f64>>> {
        let rec = Recurrence::new(l_max);
        let x: Vec<f64> = thetas.iter().map(|t| t.cos()).collect();
        let y: Vec<f64> = thetas.iter().map(|t| t.sin()).collect();
        let seeds = rec.seeds(&y, l_max);
        let mut bufs = [vec![], vec![], vec![]];
        let mut out = vec![vec![vec![0.0; thetas.len()]; l_max + 1]; l_max + 1];
        for m in 0..=l_max {
            rec.for_each_degree(m, &x, &seeds[m * thetas.len()..(m + 1) * thetas.len()], l_max, &mut bufs, |j, p| out[m + j][m].copy_from_slice(p));
        }
        out
    }

    #[test]
    fn the_recurrence_gives_the_closed_forms() {
        let thetas = [0.1, 0.7, 1.5, 2.2, 3.0];
        let t = table(3, &thetas);
        for l in 0..=3 {
            for m in 0..=l {
                for (r, &theta) in thetas.iter().enumerate() {
                    let want = closed_form(l, m, theta);
                    assert!((t[l][m][r] - want).abs() < 1e-14, "θ {theta} l {l} m {m}: {} vs {want}", t[l][m][r]);
                }
            }
        }
    }

    /// Σ_m Ȳ_lm(θ)² = (2l+1)/(4π) (the addition theorem at d = ω): holds
    /// for every degree and angle only if every order's normalisation is
    /// right, to degree 400 (near the poles, past the seeds' floor, less
    /// than 1e-100 of it is dropped).
    #[test]
    fn the_harmonics_are_normalised_to_high_degree() {
        let l_max = 400;
        let thetas = [0.01, 0.4, 1.0, PI / 2.0, 2.5, 3.1, 0.002, 1e-9];
        let t = table(l_max, &thetas);
        for l in 0..=l_max {
            let want = (2 * l + 1) as f64 / (4.0 * PI);
            for (r, &theta) in thetas.iter().enumerate() {
                let sum: f64 = (0..=l).map(|m| t[l][m][r] * t[l][m][r]).sum();
                assert!((sum / want - 1.0).abs() < 1e-11, "θ {theta} l {l}: {sum} vs {want}");
            }
        }
    }

    fn random_env(w: usize, h: usize, seed: u64) -> Image {
        let mut rng = SplitMix64(seed);
        let mut data: Vec<[f32; 3]> = (0..w * h).map(|_| [rng.next_f64() as f32, rng.next_f64() as f32, rng.next_f64() as f32]).collect();
        // A sun: one texel 10⁴ brighter.
        data[(h / 3) * w + w / 5] = [1e4, 5e3, 2e3];
        Image { width: w, height: h, data }
    }

    /// `sup |K − K_L|` of Phong's series cut at `zonal`'s degree, on 20 001
    /// points of θ (Legendre's recurrence, summed in f64).
    fn sup_error(s: f64, zonal: &[f64]) -> f64 {
        (0..=20_000)
            .map(|i| {
                let x = (PI * i as f64 / 20_000.0).cos();
                let (mut p0, mut p1) = (1.0, x);
                let mut sum = zonal[0] / (4.0 * PI) + if zonal.len() > 1 { zonal[1] * 3.0 / (4.0 * PI) * x } else { 0.0 };
                for (l, &k) in zonal.iter().enumerate().skip(2) {
                    let lf = l as f64;
                    let p2 = ((2.0 * lf - 1.0) * x * p1 - (lf - 1.0) * p0) / lf;
                    sum += k * (2.0 * lf + 1.0) / (4.0 * PI) * p2;
                    (p0, p1) = (p1, p2);
                }
                (sum - lobe::normalization(s) * x.max(0.0).powf(s)).abs()
            })
            .fold(0.0, f64::max)
    }

    /// Checks a synthesised map against `ExactReference` at every texel:
    /// within the series' own error times the environment's power (the
    /// bound the module states), plus f32's rounding of the output.
    fn check_against_reference(im: &Image, sh: &Harmonics, s: f64, zonal: &[f64], w: usize, h: usize) -> f64 {
        let env = Environment::LatLong(im.clone());
        let exact = ExactReference::new(&env);
        let one = Environment::LatLong(Image { width: im.width, height: im.height, data: vec![[1.0; 3]; im.data.len()] });
        let furnace = ExactReference::new(&one);
        let level = Level::from_image(im);
        let power: [f64; 3] = std::array::from_fn(|c| im.data.iter().enumerate().map(|(i, p)| p[c] as f64 * level.solid_angle[i / im.width]).sum());
        let bound = sup_error(s, zonal) * 1.01;
        let map = sh.convolve(zonal, w, h);
        let mut worst = 0.0f64;
        for (i, px) in map.data.iter().enumerate() {
            let d = crate::dir::latlong_texel_dir(i % w, i / w, w, h);
            // The reference's sum over its furnace, and the bound carried
            // through the quotient (the furnace's series is off by at most
            // the bound times 4π).
            let n = furnace.eval(d, s)[0];
            let e = exact.eval(d, s).map(|v| v / n);
            for c in 0..3 {
                let allowed = bound * (power[c] + e[c] * 4.0 * PI) / n + 2e-7 * e[c] + 1e-30;
                let err = (px[c] as f64 - e[c]).abs();
                assert!(err <= allowed, "s {s} texel {i} channel {c}: {} vs exact {} (allowed {allowed:e})", px[c], e[c]);
                worst = worst.max(err / allowed);
            }
        }
        worst
    }

    /// Kernels of several degrees synthesised together give each one's
    /// image as it is alone, to f32 rounding: each kernel reads its own
    /// coefficients and furnace, and the zeros past a lower degree add
    /// nothing; an odd height too; no kernel, no image.
    #[test]
    fn kernels_together_are_each_alone() {
        let im = random_env(96, 48, 9);
        let sh = Harmonics::new(&Level::from_image(&im), 63);
        for (w, h) in [(128, 64), (130, 65)] {
            let zonals: Vec<Vec<f64>> = [(2.0, 63), (30.0, 40), (300.0, 63), (5.0, 0), (60.0, 17)].map(|(s, l)| lobe::legendre_coefficients(s, l)).to_vec();
            let refs: Vec<&[f64]> = zonals.iter().map(|z| z.as_slice()).collect();
            let together = sh.convolve_many(&refs, w, h);
            assert_eq!(together.len(), zonals.len());
            for (z, t) in zonals.iter().zip(&together) {
                let alone = sh.convolve_many(&[z], w, h).pop().unwrap();
                assert_eq!((t.width, t.height), (w, h));
                for (a, b) in alone.data.iter().zip(&t.data) {
                    for c in 0..3 {
                        assert!((a[c] - b[c]).abs() <= 2e-6 * a[c].abs().max(1e-3), "degree {}: {} against {}", z.len() - 1, b[c], a[c]);
                    }
                }
            }
        }
        assert!(sh.convolve_many(&[], 128, 64).is_empty());
    }

    /// The filter's batches give each shininess its own map, as one at a
    /// time: two grid sizes (256×128 and 512×256), a lobe too sharp for
    /// the series (None) between them, batches cut by their bytes.
    #[test]
    fn batched_maps_are_each_lobes_own() {
        let im = random_env(1024, 512, 4);
        let filter = crate::filter::Filter::new(&im, crate::filter::Quality::Default.params());
        let ss = [1.0, 3.0, 40.0, 300.0, 5000.0, 600.0, 1000.0, 7.0];
        let maps = filter.harmonics_maps(&ss);
        assert_eq!(maps.len(), ss.len());
        for (&s, map) in ss.iter().zip(&maps) {
            let alone = filter.harmonics_map(s);
            assert_eq!(map.is_some(), alone.is_some(), "s {s}");
            if let (Some(m), Some(a)) = (map, alone) {
                assert_eq!((m.image.width, m.image.height), (a.image.width, a.image.height), "s {s}");
                for (x, y) in m.image.data.iter().zip(&a.image.data) {
                    for c in 0..3 {
                        assert!((x[c] - y[c]).abs() <= 2e-6 * y[c].abs().max(1e-3), "s {s}: {} against {}", x[c], y[c]);
                    }
                }
            }
        }
        assert!(maps[4].is_none(), "s = 5000 is past the series");
        assert_eq!(maps[6].as_ref().map(|m| m.image.height), Some(256));
    }

    /// The convolution is the reference's own sum: a grid's every texel
    /// against `ExactReference`, within the bound, on an environment with a
    /// sun, broad to sharp lobes, an odd-height source (its equator row
    /// unpaired) among them. A wrong order's sign, phase or normalisation
    /// is off by the sun's whole lobe, far past the bound.
    #[test]
    fn phong_by_harmonics_is_the_exact_reference() {
        for (w, h) in [(96, 48), (90, 45)] {
            let im = random_env(w, h, 3);
            let sh = Harmonics::new(&Level::from_image(&im), 63);
            for s in [2.0, 7.5, 40.0, 200.0] {
                let zonal = lobe::legendre_coefficients(s, 63);
                check_against_reference(&im, &sh, s, &zonal, 128, 64);
            }
            // An odd-height output grid, and a lower degree than analysed.
            check_against_reference(&im, &sh, 12.0, &lobe::legendre_coefficients(12.0, 40), 100, 51);
        }
    }

    /// A constant environment gives that constant at every texel, poles
    /// included, for lobes the series and the source resolve and for one
    /// they do not; one bright texel gives the lobe around it in closed
    /// form (over the discrete furnace).
    #[test]
    fn constant_and_single_texel_environments() {
        let (w, h) = (64, 32);
        let im = Image { width: w, height: h, data: vec![[1.0; 3]; w * h] };
        let sh = Harmonics::new(&Level::from_image(&im), 63);
        for s in [3.0, 100.0, 1000.0] {
            // Degree 63 is far from holding s = 1000, and a 64-wide source
            // far from resolving it: the furnace is exact all the same.
            let map = sh.convolve(&lobe::legendre_coefficients(s, 63), 128, 64);
            for (i, px) in map.data.iter().enumerate() {
                assert!(px.iter().all(|&v| (v - 1.0).abs() < 1e-6), "s {s} texel {i}: {px:?}");
            }
        }
        let mut data = vec![[0.0; 3]; w * h];
        let (x0, y0) = (40, 5);
        data[y0 * w + x0] = [1.0, 0.0, 0.0];
        let level = Level::from_image(&Image { width: w, height: h, data });
        let sh = Harmonics::new(&level, 63);
        let s = 30.0;
        let map = sh.convolve(&lobe::legendre_coefficients(s, 63), 128, 64);
        let sun = crate::dir::latlong_texel_dir(x0, y0, w, h);
        let da = level.solid_angle[y0];
        let one = Environment::LatLong(Image { width: w, height: h, data: vec![[1.0; 3]; w * h] });
        let furnace = ExactReference::new(&one);
        for (i, px) in map.data.iter().enumerate() {
            let d = crate::dir::latlong_texel_dir(i % 128, i / 128, 128, 64);
            let want = lobe::normalization(s) * da * d.dot(sun).max(0.0).powf(s) / furnace.eval(d, s)[0];
            assert!((px[0] as f64 - want).abs() < 1e-6 * lobe::normalization(s) * da, "texel {i}: {} vs {want}", px[0]);
            assert_eq!(px[1], 0.0);
        }
    }

    /// The plans: the degree's tail within the tolerance (broad lobes
    /// excepted, at `BROAD_DEGREE`), the grid able to hold the degree and
    /// to resolve the lobe.
    #[test]
    fn plans_hold_their_lobes() {
        for s in [1.0, 2.0, 3.0, 5.0, 16.0, 100.0, 400.0, 1024.0] {
            let p = Plan::phong(s, GRID_TEXELS_PER_SIGMA).unwrap();
            assert!(2 * p.degree() < p.width && p.width == 2 * p.height, "s {s}: {p:?}");
            assert!(p.height as f64 >= PI * GRID_TEXELS_PER_SIGMA / lobe::sigma(s) && p.height > BROAD_DEGREE, "s {s}: {} rows", p.height);
            if p.degree() != BROAD_DEGREE {
                assert!(p.bound <= SERIES_TOLERANCE, "s {s}: {}", p.bound);
                assert!(sup_error(s, &p.zonal) <= p.bound * lobe::normalization(s) * (1.0 + 1e-6), "s {s}: the tail bounds the sup: {} vs {} (degree {})", sup_error(s, &p.zonal), p.bound * lobe::normalization(s), p.degree());
            } else {
                // The broad lobes' own error, as `BROAD_DEGREE` states it.
                let stated = if s < 1.5 { 2.6e-3 } else if s < 2.5 { 1.6e-5 } else { 3.2e-7 };
                assert!(sup_error(s, &p.zonal) <= stated * lobe::normalization(s), "s {s}: {}", sup_error(s, &p.zonal) / lobe::normalization(s));
            }
        }
        assert_eq!(Plan::phong(2.0, 4.0).unwrap().degree(), BROAD_DEGREE);
        assert!(Plan::phong(1024.0, 4.0).unwrap().degree() <= MAX_DEGREE);
        assert!(Plan::phong(4096.0, 4.0).is_none(), "too sharp for MAX_DEGREE");
        assert!(Plan::phong(f64::NAN, 4.0).is_none() && Plan::phong(-2.0, 4.0).is_none());
    }
}

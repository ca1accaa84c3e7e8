//! The polar rows of `Filter::latlong_map`, by FFT along the row.
//!
//! An output row's filter is a sum over source rows of circular
//! convolutions in azimuth (see `rows`). Near a pole the lobe's cap covers
//! whole source rows, so the direct convolution costs about W²/2
//! multiply-adds per row pair, ~10–40× an equatorial pair — which is why
//! the row kernels used to leave those rows to the texel evaluator, at a
//! quarter of a cube chain's bake. A circular convolution is a product of
//! spectra: each source row is transformed once per level, each pair's
//! kernel (real and even, so its spectrum is real) once, and each output
//! row and channel inverse-transformed once — O(W log W) per pair. It is the
//! same sum as the direct kernel's, with the weights in f64 (not rounded to
//! f32) and the transforms in f64: a spectrum mixes texels of very
//! different radiance, and f64 keeps the rounding of a dark texel beside the
//! sun far below f32's. It equals the direct row kernel to f32 rounding
//! (tested in `rows`). Its limit: a transform's rounding is relative to the
//! row's brightest texel (~1e-15 of it) and reaches every column, where the
//! direct kernel's stays within the lobe; so only an output darker than
//! ~1e-8 of the brightest texel in the rows it reads (a contrast over
//! 10⁸ : 1 within one polar band; the loader clamps radiance at 1e30) can
//! carry noise above f32's resolution. The transforms are realfft's
//! (rustfft underneath): well-kept, any length, SIMD.

use super::rows::{row_pair_reach, Radial, Rows};
use super::texel::cap_rows;
use crate::pyramid::Level;
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::f64::consts::PI;
use std::sync::Arc;

/// Spectra of the source rows some polar output rows read, and the plans.
pub(super) struct PolarRows {
    /// Per source row, its three channels' spectra (W/2 + 1 bins), where
    /// some output row reads it.
    spectra: Vec<Option<[Vec<Complex<f64>>; 3]>>,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
    /// cos(2πm/W) for m = 0 … W/2.
    cos_m: Vec<f64>,
}

/// Per-thread buffers of `PolarRows::row`.
pub(super) struct Scratch {
    kernel: Vec<f64>,
    kernel_spectrum: Vec<Complex<f64>>,
    acc: [Vec<Complex<f64>>; 3],
    acc_mirror: [Vec<Complex<f64>>; 3],
    signal: Vec<f64>,
    fft: Vec<Complex<f64>>,
}

impl PolarRows {
    /// The spectra of every source row within `theta_c` of one of
    /// `out_rows` (output rows of `level`'s grid).
    pub(super) fn new(level: &Level, out_rows: &[usize], theta_c: f64) -> Self {
        use rayon::prelude::*;
        let (w, h) = (level.width, level.height);
        let mut planner = RealFftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(w);
        let inverse = planner.plan_fft_inverse(w);
        let mut needed = vec![false; h];
        for &i in out_rows {
            let (r0, r1) = cap_rows(crate::dir::latlong_row_theta(i, h), theta_c, h);
            needed[r0..=r1].iter_mut().for_each(|n| *n = true);
        }
        let spectra = (0..h)
            .into_par_iter()
            .map(|r| {
                needed[r].then(|| {
                    let mut scratch = forward.make_scratch_vec();
                    [&level.r, &level.g, &level.b].map(|plane| {
                        let mut signal: Vec<f64> = plane[r * w..(r + 1) * w].iter().map(|&v| v as f64).collect();
                        let mut out = forward.make_output_vec();
                        forward.process_with_scratch(&mut signal, &mut out, &mut scratch).expect("lengths from the plan");
                        out
                    })
                })
            })
            .collect();
        let cos_m = (0..=w / 2).map(|m| (2.0 * PI * m as f64 / w as f64).cos()).collect();
        Self { spectra, forward, inverse, cos_m }
    }

    pub(super) fn scratch(&self) -> Scratch {
        let n = self.forward.complex_len();
        let scratch = self.forward.get_scratch_len().max(self.inverse.get_scratch_len());
        Scratch {
            kernel: self.forward.make_input_vec(),
            kernel_spectrum: self.forward.make_output_vec(),
            acc: std::array::from_fn(|_| vec![Complex::new(0.0, 0.0); n]),
            acc_mirror: std::array::from_fn(|_| vec![Complex::new(0.0, 0.0); n]),
            signal: self.inverse.make_output_vec(),
            fft: vec![Complex::new(0.0, 0.0); scratch],
        }
    }

    /// Output row i of a row map (the weights of `rows`' kernels,
    /// `ΔΩ_r w(x)` for `x = A + B cos(2πm/W) ≥ x_min`), normalised by their
    /// sum or raw as `mode` asks; returns the sum. With `mirror`, also row
    /// `H − 1 − i`, its mirror image about the equator: source row r of row
    /// i and source row `H − 1 − r` of the mirror have the same `A`, `B`
    /// and solid angle, so the same kernel, and each kernel's transform
    /// (most of a pair's cost) serves both rows.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn row<F: Fn(f64) -> f64 + Sync>(
        &self,
        level: &Level,
        i: usize,
        radial: &Radial<F>,
        mode: Rows,
        t: &mut Scratch,
        out_row: &mut [[f32; 3]],
        mirror: Option<&mut [[f32; 3]]>,
    ) -> f64 {
        let (w, h) = (level.width, level.height);
        let (x_min, theta_c) = (radial.x_min, radial.theta_c);
        // θ exactly as `new` takes it, so `cap_rows` gives the rows it covered.
        let theta = crate::dir::latlong_row_theta(i, h);
        let (st, ct) = theta.sin_cos();
        let (r0, r1) = cap_rows(theta, theta_c, h);
        t.acc.iter_mut().chain(&mut t.acc_mirror).for_each(|a| a.fill(Complex::new(0.0, 0.0)));
        let mut wsum = 0.0f64;
        let spectra = |r: usize| self.spectra[r].as_ref().expect("PolarRows::new covers every row the output rows read");
        for r in r0..=r1 {
            let a = ct * level.cos_theta[r];
            let b = st * level.sin_theta[r];
            let Some(m_max) = row_pair_reach(a, b, x_min, w) else { continue };
            let da = level.solid_angle[r];
            // The circular kernel: offset m at index m and W − m (once
            // where they meet, m = W/2 for an even W). The weights first, in
            // a loop without stores elsewhere (so it vectorises), then
            // mirrored.
            t.kernel.fill(0.0);
            for (k, &c) in t.kernel[..=m_max].iter_mut().zip(&self.cos_m) {
                let x = a + b * c;
                *k = if x < x_min { 0.0 } else { da * (radial.weight)(x) };
            }
            wsum += t.kernel[0];
            for m in 1..=m_max {
                let k = t.kernel[m];
                wsum += k;
                if 2 * m != w {
                    t.kernel[w - m] = k;
                    wsum += k;
                }
            }
            self.forward.process_with_scratch(&mut t.kernel, &mut t.kernel_spectrum, &mut t.fft).expect("lengths from the plan");
            // An even real kernel has a real spectrum: its imaginary parts
            // are rounding, and are dropped.
            accumulate(&mut t.acc, spectra(r), &t.kernel_spectrum);
            if mirror.is_some() {
                accumulate(&mut t.acc_mirror, spectra(h - 1 - r), &t.kernel_spectrum);
            }
        }
        self.finish(level, i, wsum, mode, &mut t.acc, &mut t.signal, &mut t.fft, out_row);
        if let Some(m) = mirror {
            self.finish(level, h - 1 - i, wsum, mode, &mut t.acc_mirror, &mut t.signal, &mut t.fft, m);
        }
        wsum
    }

    /// Output row i from its accumulated spectra.
    #[allow(clippy::too_many_arguments)]
    fn finish(&self, level: &Level, i: usize, wsum: f64, mode: Rows, acc: &mut [Vec<Complex<f64>>; 3], signal: &mut [f64], fft: &mut [Complex<f64>], out_row: &mut [[f32; 3]]) {
        let w = level.width;
        if wsum <= 0.0 && mode == Rows::Normalised {
            // A lobe far sharper than this level: the texels themselves.
            for (j, px) in out_row.iter_mut().enumerate() {
                let k = i * w + j;
                *px = [level.r[k], level.g[k], level.b[k]];
            }
            return;
        }
        // realfft's inverse is unnormalised (a factor W).
        let scale = match mode {
            Rows::Normalised => 1.0 / (wsum * w as f64),
            Rows::Raw => 1.0 / w as f64,
        };
        for (c, acc) in acc.iter_mut().enumerate() {
            // A real signal's DC (and, for an even W, Nyquist) bins are real.
            acc[0].im = 0.0;
            if w.is_multiple_of(2) {
                acc[w / 2].im = 0.0;
            }
            self.inverse.process_with_scratch(acc, signal, fft).expect("lengths from the plan, real DC and Nyquist");
            for (px, &v) in out_row.iter_mut().zip(signal.iter()) {
                px[c] = (v * scale).max(0.0) as f32;
            }
        }
    }
}

/// `acc += L̂ · K̂` per channel, the kernel's spectrum taken real.
#[inline]
fn accumulate(acc: &mut [Vec<Complex<f64>>; 3], source: &[Vec<Complex<f64>>; 3], kernel: &[Complex<f64>]) {
    for (acc, src) in acc.iter_mut().zip(source) {
        for ((o, &k), &l) in acc.iter_mut().zip(kernel).zip(src) {
            *o += l * k.re;
        }
    }
}

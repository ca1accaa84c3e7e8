//! Cube texels fitted to the fetch that reads them.
//!
//! A GPU reads a cube level by seamless bilinear filtering, so between texel
//! centres it returns a blend of point values. Where a face is coarse for
//! the field it holds (a chain's rough levels: the glTF convention puts
//! r = 1 on 2×2 faces), point values at the centres make a poor
//! interpolant: the error of linear interpolation of a smooth field is
//! ~h²/8 of its curvature, with h the texel spacing. The texel values that
//! make the *fetch* closest to the field are found instead, in the least
//! squares sense over the sphere: the fetch is linear in the texels
//! (`sample::fetch_taps`), so they solve a sparse, well-conditioned linear
//! system (each row touches ≤ 4 texels), by conjugate gradients from the
//! means of the field over each texel. This is the prefiltering for a
//! reconstruction kernel of Nehab and Hoppe, "Generalized sampling in
//! computer graphics" (2011), on the cube with the GPU's own kernel; it is written here because no
//! library knows a cube's seamless fetch.
//!
//! The fit weights each sample by its solid angle over its target squared:
//! it minimises the *relative* error over the sphere, the measure the maps
//! are held to (`metrics::relative_error`). A constant field is fitted
//! exactly (the fetch's weights sum to 1, so the constant texels are the
//! solution: white furnace), and the fitted texels are clamped at 0
//! (radiance).

use crate::dir;
use crate::progress::{NoProgress, Progress};
use crate::sample::fetch_taps;
use glam::DVec3;

/// Levels with faces this size or smaller are stored fitted (`fit_level`),
/// the larger ones as point values. A 64² level gains as well (courtyard,
/// Phong: median 0.162 → 0.073 %), but its 128² field and fit took
/// ~35 ms, a third of a whole chain's bake; a 32² level's take ~7 ms
/// (`chain_fit` example with TIMING=1; docs/PERFORMANCE.md, "Coarse cube
/// levels fitted to the fetch").
pub const FIT_FACE: usize = 32;

/// Samples per texel side of the field a level is fitted to: the field is
/// the level baked at twice its size (so the CPU and GPU bakes make it with
/// the code that makes any level). 4 gained 0.02 % of median (courtyard,
/// Phong, every level: 0.398 → 0.380 %) for 4× the field's cost.
pub const FIT_SUBSAMPLES: usize = 2;

/// Preconditioned conjugate-gradient steps per channel: 10 reach what 30
/// do to 0.001 % of median on courtyard (Phong) and studio (GGX) (`chain_fit`
/// example, 5 / 10 / 15 / 30 steps).
pub const FIT_ITERATIONS: usize = 10;

/// The face size an n² level's field is baked at when the level is stored
/// fitted (`n ≤ FIT_FACE`): `FIT_SUBSAMPLES·n`; `None` for a level stored
/// as point values.
pub fn field_size(n: usize) -> Option<usize> {
    (n <= FIT_FACE).then_some(FIT_SUBSAMPLES * n)
}

/// An n² chain level as it is stored, from `centre_values(size, progress)`
/// (the level's values at the texel centres of `size`² faces): fitted
/// from its field at `field_size(n)` where there is one, else the centre
/// values themselves. `progress` counts the level's own `6·n²` texels
/// either way. Both chains' `bake_level` (`CubeChain`, `IblChain`).
pub fn stored_level(n: usize, progress: &dyn Progress, centre_values: impl FnOnce(usize, &dyn Progress) -> Vec<[f32; 3]>) -> Vec<[f32; 3]> {
    match field_size(n) {
        Some(m) => {
            let field = centre_values(m, &NoProgress);
            progress.inc((6 * n * n) as u64);
            fit_from_field(n, &field)
        }
        None => centre_values(n, progress),
    }
}

/// The n² level fitted to its field, `6·m²` values at the texel centres of
/// an m² level, `m = field_size(n)`: from the means of each texel's
/// sub-samples, `FIT_ITERATIONS` steps.
pub fn fit_from_field(n: usize, field: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let q = FIT_SUBSAMPLES;
    let m = q * n;
    assert_eq!(field.len(), 6 * m * m, "a field of {m}² faces");
    let start: Vec<[f32; 3]> = (0..6 * n * n)
        .map(|t| {
            let (f, i, j) = (t / (n * n), t % n, (t / n) % n);
            let mut sum = [0.0f32; 3];
            for dj in 0..q {
                for di in 0..q {
                    let v = field[(f * m + q * j + dj) * m + q * i + di];
                    for c in 0..3 {
                        sum[c] += v[c] / (q * q) as f32;
                    }
                }
            }
            sum
        })
        .collect();
    fit_level(n, q, field, &start, FIT_ITERATIONS)
}

/// The sample points a fit of an n² level reads its field at: the centres
/// of a `q·n` × `q·n` grid on each face (q² per texel), face-major, then
/// row, then column, as `dir::cube_texel_dir(f, i, j, q·n)`.
pub fn sample_dirs(n: usize, q: usize) -> Vec<DVec3> {
    let m = n * q;
    (0..6 * m * m).map(|k| dir::cube_texel_dir(k / (m * m), k % m, (k / m) % m, m)).collect()
}

/// The texels of an n² level (`6·n²`, face-major, row-major) whose seamless
/// bilinear fetch best fits `field`, the field's values at `sample_dirs(n, q)`,
/// relative to them, starting from `start` (`fit_from_field` passes the
/// means of each texel's samples) and taking `iterations`
/// conjugate-gradient steps per channel.
pub fn fit_level(n: usize, q: usize, field: &[[f32; 3]], start: &[[f32; 3]], iterations: usize) -> Vec<[f32; 3]> {
    let m = n * q;
    assert_eq!(field.len(), 6 * m * m, "the field holds sample_dirs(n, q)");
    assert_eq!(start.len(), 6 * n * n, "start holds the level's texels");
    let taps: Vec<[(usize, f32); 4]> = (0..6 * m * m)
        .map(|k| {
            let (f, i, j) = (k / (m * m), k % m, (k / m) % m);
            // The sample's face coordinates, exactly: its sub-texel centre.
            let a = 2.0 * (i as f64 + 0.5) / m as f64 - 1.0;
            let b = 2.0 * (j as f64 + 0.5) / m as f64 - 1.0;
            fetch_taps(n, f, a, b)
        })
        .collect();
    let solid: Vec<f64> = (0..m * m).map(|k| dir::cube_texel_solid_angle(k % m, k / m, m)).collect();
    // One weight per sample for the three channels: the maps are held to
    // `metrics::relative_error`, `Σ|a − b| / Σ|b|` over the channels, so a
    // sample's squared error is divided by its `(Σ y)²`, floored where the
    // field is near 0 (a black region: there absolute error is what shows).
    let total = |v: &[f32; 3]| v.iter().map(|&c| c.max(0.0) as f64).sum::<f64>();
    let mean = field.iter().map(total).sum::<f64>() / field.len() as f64;
    if mean <= 0.0 {
        return start.to_vec();
    }
    let floor = 1e-3 * mean;
    let mut w: Vec<f64> = field.iter().enumerate().map(|(k, v)| solid[k % (m * m)] / total(v).max(floor).powi(2)).collect();
    // Scaled to a mean of 1 (the minimiser is the same): the solver keeps
    // `a·w` in f32, which a radiance of 1e-20 or 1e20 would overflow or
    // underflow unscaled.
    let w_mean = w.iter().sum::<f64>() / w.len() as f64;
    for w in &mut w {
        *w /= w_mean;
    }
    let y: Vec<[f64; 3]> = field.iter().map(|v| v.map(|c| c as f64)).collect();
    let x0: Vec<[f64; 3]> = start.iter().map(|v| v.map(|c| c as f64)).collect();
    conjugate_gradients(&taps, &w, &y, x0, iterations).into_iter().map(|v| v.map(|c| c.max(0.0) as f32)).collect()
}

/// Minimises `Σ_s w_s (Σ_t A_st x_t − y_s)²` (A: the taps), each channel
/// apart, by conjugate gradients on the normal equations
/// `Aᵀ W A x = Aᵀ W y`, preconditioned by their diagonal (Jacobi: the
/// relative weights span orders of magnitude between a bright source and
/// its surroundings). The three channels share A and W, so one pass over
/// the taps serves them all; each has its own step lengths.
///
/// Public for fits of other fetches (the `chain_blend_fit` example fits a
/// chain's levels jointly to the trilinear fetch, 8 taps a sample).
pub fn conjugate_gradients<T: AsRef<[(usize, f32)]>>(taps: &[T], w: &[f64], y: &[[f64; 3]], mut x: Vec<[f64; 3]>, iterations: usize) -> Vec<[f64; 3]> {
    let len = x.len();
    // Aᵀ W as rows of (sample, weight) per texel: `Aᵀ W r` is then a
    // gather per texel.
    let mut start = vec![0usize; len + 1];
    for t in taps {
        for &(k, _) in t.as_ref() {
            start[k + 1] += 1;
        }
    }
    for k in 0..len {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut entries = vec![(0u32, 0.0f32); start[len]];
    for (s, t) in taps.iter().enumerate() {
        for &(k, a) in t.as_ref() {
            entries[fill[k]] = (s as u32, (a as f64 * w[s]) as f32);
            fill[k] += 1;
        }
    }
    let apply_t = |r: &[[f64; 3]]| -> Vec<[f64; 3]> {
        (0..len)
            .map(|k| {
                let mut v = [0.0; 3];
                for &(s, aw) in &entries[start[k]..start[k + 1]] {
                    for c in 0..3 {
                        v[c] += aw as f64 * r[s as usize][c];
                    }
                }
                v
            })
            .collect()
    };
    let fetch = |x: &[[f64; 3]], s: usize| -> [f64; 3] {
        let mut v = [0.0; 3];
        for &(k, a) in taps[s].as_ref() {
            for c in 0..3 {
                v[c] += a as f64 * x[k][c];
            }
        }
        v
    };
    let mut diag = vec![0.0; len];
    for (s, t) in taps.iter().enumerate() {
        for &(k, a) in t.as_ref() {
            diag[k] += w[s] * (a as f64).powi(2);
        }
    }
    let inv_diag: Vec<f64> = diag.iter().map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 }).collect();
    let dot = |a: &[[f64; 3]], b: &[[f64; 3]]| -> [f64; 3] {
        let mut sum = [0.0; 3];
        for (a, b) in a.iter().zip(b) {
            for c in 0..3 {
                sum[c] += a[c] * b[c];
            }
        }
        sum
    };
    let precondition = |r: &[[f64; 3]]| -> Vec<[f64; 3]> { r.iter().zip(&inv_diag).map(|(r, d)| r.map(|v| v * d)).collect() };
    // Serial: a 32² level's 10 steps take ~4 ms, and threads within a fit
    // gained nothing measurable on 2 cores. (The GGX chain bakes its levels
    // side by side, `IblChain::bake`; the Phong chain one after another,
    // for its peak memory, `CubeChain::bake`.)
    let fetch_all = |x: &[[f64; 3]]| -> Vec<[f64; 3]> { (0..taps.len()).map(|s| fetch(x, s)).collect() };
    let resid: Vec<[f64; 3]> = fetch_all(&x).iter().zip(y).map(|(f, y)| std::array::from_fn(|c| y[c] - f[c])).collect();
    let mut r = apply_t(&resid);
    let mut z = precondition(&r);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let rz0 = rz;
    for _ in 0..iterations {
        // A channel that has converged (or is black) takes no more steps.
        let live: [bool; 3] = std::array::from_fn(|c| rz[c] > rz0[c] * 1e-24 && rz[c] > 0.0);
        if !live.contains(&true) {
            break;
        }
        let ap = fetch_all(&p);
        let mut pap = [0.0; 3];
        for (a, w) in ap.iter().zip(w) {
            for c in 0..3 {
                pap[c] += w * a[c] * a[c];
            }
        }
        let alpha: [f64; 3] = std::array::from_fn(|c| if live[c] && pap[c] > 0.0 { rz[c] / pap[c] } else { 0.0 });
        for (x, p) in x.iter_mut().zip(&p) {
            for c in 0..3 {
                x[c] += alpha[c] * p[c];
            }
        }
        let atap = apply_t(&ap);
        for (r, q) in r.iter_mut().zip(&atap) {
            for c in 0..3 {
                r[c] -= alpha[c] * q[c];
            }
        }
        z = precondition(&r);
        let rz_new = dot(&r, &z);
        let beta: [f64; 3] = std::array::from_fn(|c| if alpha[c] != 0.0 { rz_new[c] / rz[c] } else { 0.0 });
        rz = rz_new;
        for (p, z) in p.iter_mut().zip(&z) {
            for c in 0..3 {
                p[c] = z[c] + beta[c] * p[c];
            }
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{quantile, relative_error};
    use crate::rng::SplitMix64;
    use crate::sample::sample_cube_level;

    /// What a fetch of `level` at the fit's sample points reads.
    fn fetched(level: &[[f32; 3]], n: usize, q: usize) -> Vec<[f32; 3]> {
        sample_dirs(n, q).into_iter().map(|d| sample_cube_level(level, n, d)).collect()
    }

    /// White furnace: a constant field gives constant texels, at every
    /// face size down to 1² (every sample of a 1² face is at a corner).
    #[test]
    fn a_constant_field_is_fitted_exactly() {
        for n in [1usize, 2, 3, 8, 32] {
            let m = FIT_SUBSAMPLES * n;
            let field = vec![[0.7f32, 1.3, 2.0]; 6 * m * m];
            for t in fit_from_field(n, &field) {
                for (c, want) in [0.7f32, 1.3, 2.0].into_iter().enumerate() {
                    assert!((t[c] - want).abs() <= 1e-6 * want, "n {n}: {t:?}");
                }
            }
        }
    }

    /// A field that is itself a fetch of some texels is fitted back to
    /// those texels: the taps, the transpose and the solver agree (a wrong
    /// tap or weight leaves a residual it cannot remove).
    #[test]
    fn a_fetched_field_gives_back_its_texels() {
        let mut rng = SplitMix64(31);
        for n in [1usize, 2, 4, 7, 16] {
            let truth: Vec<[f32; 3]> = (0..6 * n * n).map(|_| std::array::from_fn(|_| 0.5 + rng.next_f64() as f32)).collect();
            let field = fetched(&truth, n, 2);
            // From a start far off: the level's mean everywhere.
            let start = vec![[1.0f32; 3]; 6 * n * n];
            let fit = fit_level(n, 2, &field, &start, 200);
            for (k, (a, b)) in fit.iter().zip(&truth).enumerate() {
                for c in 0..3 {
                    assert!((a[c] - b[c]).abs() < 1e-4, "n {n} texel {k}: {a:?} vs {b:?}");
                }
            }
        }
    }

    /// On a smooth field (what a rough lobe's prefilter is) the fetch of
    /// the fitted texels is closer to the field than the fetch of point
    /// values at the centres, at random directions (not the sample points),
    /// by more the finer the face.
    #[test]
    fn the_fit_beats_point_values_on_a_smooth_field() {
        let field = |d: DVec3| -> [f32; 3] {
            let v = 2.0 + 1.2 * d.x + 0.8 * d.y * d.y - 0.5 * d.z * d.x + 0.3 * (3.0 * d.y).sin();
            [v as f32, (1.5 * v) as f32, (0.5 + v) as f32]
        };
        let mut rng = SplitMix64(5);
        let dirs: Vec<DVec3> = (0..4000).map(|_| rng.unit_vector()).collect();
        for (n, gain) in [(2usize, 0.8), (4, 0.7), (8, 0.5), (16, 0.5)] {
            let m = FIT_SUBSAMPLES * n;
            let values: Vec<[f32; 3]> = sample_dirs(n, FIT_SUBSAMPLES).into_iter().map(field).collect();
            let fit = fit_from_field(n, &values);
            let point: Vec<[f32; 3]> = (0..6 * n * n).map(|t| field(dir::cube_texel_dir(t / (n * n), t % n, (t / n) % n, n))).collect();
            let err = |level: &[[f32; 3]]| -> f64 {
                let e: Vec<f64> = dirs.iter().map(|&d| relative_error(sample_cube_level(level, n, d).map(|v| v as f64), field(d).map(|v| v as f64))).collect();
                quantile(&e, 0.5)
            };
            let (ef, ep) = (err(&fit), err(&point));
            assert_eq!(values.len(), 6 * m * m);
            // Measured: 0.71, 0.59, 0.44, 0.39 of the point values' median.
            assert!(ef < gain * ep, "n {n}: fitted median {ef:.2e} against point values {ep:.2e}");
        }
    }

    /// The fit does not depend on the field's scale, down to radiances of
    /// 1e-25 and up to 1e25 (its weights, `ΔΩ / y²`, would leave f32's range
    /// there unscaled).
    #[test]
    fn the_fit_is_scale_free() {
        let n = 4;
        let mut rng = SplitMix64(9);
        let field: Vec<[f32; 3]> = sample_dirs(n, FIT_SUBSAMPLES).into_iter().map(|d| [(1.5 + d.x + 0.3 * rng.next_f64()) as f32; 3]).collect();
        let unit = fit_from_field(n, &field);
        for scale in [1e-25f32, 1e25] {
            let scaled: Vec<[f32; 3]> = field.iter().map(|v| v.map(|c| c * scale)).collect();
            for (a, b) in fit_from_field(n, &scaled).iter().zip(&unit) {
                for c in 0..3 {
                    assert!((a[c] / scale - b[c]).abs() <= 1e-4 * b[c], "scale {scale}: {} vs {}", a[c] / scale, b[c]);
                }
            }
        }
    }

    /// Next to a bright spot, where a least-squares fit rings, the fetch at
    /// the sample points is closer to the field than the start's (the means
    /// of each texel's samples), by half or more, and the texels are ≥ 0
    /// (`fit_level` clamps them: this guards the clamp's place, after the
    /// solve, not the solver).
    #[test]
    fn a_bright_spot_leaves_no_negative_texel() {
        let n = 8;
        let sun = DVec3::new(0.3, 0.9, 0.2).normalize();
        let field: Vec<[f32; 3]> = sample_dirs(n, FIT_SUBSAMPLES).into_iter().map(|d| [(0.01 + 50.0 * d.dot(sun).max(0.0).powi(40)) as f32; 3]).collect();
        let fit = fit_from_field(n, &field);
        assert!(fit.iter().all(|t| t.iter().all(|&c| c >= 0.0)));
        let start = fit_level(n, FIT_SUBSAMPLES, &field, &vec![[0.0; 3]; 6 * n * n], 0);
        assert!(start.iter().all(|t| t[0] == 0.0), "0 steps keep the start");
        let means = {
            let m = FIT_SUBSAMPLES * n;
            let mut out = vec![[0.0f32; 3]; 6 * n * n];
            for (k, v) in field.iter().enumerate() {
                let (f, i, j) = (k / (m * m), k % m / FIT_SUBSAMPLES, (k / m) % m / FIT_SUBSAMPLES);
                out[(f * n + j) * n + i][0] += v[0] / (FIT_SUBSAMPLES * FIT_SUBSAMPLES) as f32;
            }
            out
        };
        let err = |level: &[[f32; 3]]| -> f64 {
            // The mean relative error: most samples are the dim sky, where both are exact.
            fetched(level, n, FIT_SUBSAMPLES).iter().zip(&field).map(|(a, b)| ((a[0] - b[0]) / b[0]).abs() as f64).sum::<f64>() / field.len() as f64
        };
        let (ef, em) = (err(&fit), err(&means));
        assert!(ef < 0.5 * em, "fitted mean error {ef:.2e} against the means' {em:.2e}");
    }
}

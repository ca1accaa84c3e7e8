//! The Charlie sheen prefilter lobe (KHR_materials_sheen; Estevez & Kulla
//! 2017, "Production Friendly Microfacet Sheen BRDF"), as a radial kernel
//! with closed-form normalisation and energy distribution.
//!
//! With `k = 1/α`, `α = r²` (`r` = `sheenRoughnessFactor`, as
//! KHR_materials_sheen and glTF-IBL-Sampler's sampler use it):
//!
//! ```text
//! D(h) = (2 + k) sin^k θ_h / (2π),     ∫_{hemisphere} D(h) cos θ_h dω_h = 1
//! ```
//!
//! (in `s = sin θ_h`: `∫_0^1 (2 + k) s^{k+1} ds = 1`; the CDF `s^{k+2}` is
//! the sampler's `sin θ_h = ξ^{α/(2α+1)}`). With `n = v = d`, `x = d·ω`:
//! `sin²θ_h = 1 − (1 + x)/2 = (1 − x)/2`, so `D(x) = (2 + k)/(2π) ((1 − x)/2)^{k/2}`
//! and the prefilter weight is `w(x) = D(x) max(0, x)`.
//!
//! **Normalisation.** With `m = k/2`,
//! `N = 2π ∫_0^1 D(x) x dx = (2 + k) 2^{−m} B(2, m + 1) = (2 + k) 2^{−m} / ((m + 1)(m + 2))`,
//!
//! ```text
//! N(α) = 4 · 2^{−k/2} / (k + 4),          K(x) = w/N = (k + 2)(k + 4)/(8π) · x (1 − x)^{k/2}
//! ```
//!
//! The kernel is evaluated in the second form, where the `2^{−k/2}` (which
//! underflows for `α < 1/2000`) has cancelled.
//!
//! **Energy below x** (`y = 1 − x`): `∫_0^x x'(1 − x')^m dx'` times
//! `(m + 1)(m + 2)` gives
//!
//! ```text
//! F(x) = 1 − y^{m+1} ((m + 2) − (m + 1) y),     dF/dy = −(m + 1)(m + 2) y^m (1 − y) ≤ 0,
//! ```
//!
//! monotone; no elementary inverse for non-integer `m`, so the truncation
//! bound bisects it.
//!
//! **The shape is unlike GGX's.** Charlie's microfacets lie near the
//! *horizon* of the half-vector hemisphere, so in `ω` the lobe is a ring
//! around `−d`, of which the weighted hemisphere `x > 0` sees the inner
//! rim: `K ∝ x (1 − x)^m` peaks at `x = 1/(m + 1) = 2α/(1 + 2α)` and has mean
//! `E[x] = B(3, m + 1)/B(2, m + 1) = 2/(m + 3)`. As `α → 0` the kernel
//! collapses onto the horizon `x → 0⁺` (not onto `d`), and `N → 0`: a
//! half-vector sampler sees ever fewer samples above the horizon — the
//! fraction with `n·l > 0` is `P(θ_h < 45°) = 2^{−(k+2)/2}` (12.5 % at
//! `r = 0.5`, 1.1 % at `r = 0.3`), all of glTF-IBL-Sampler's Charlie noise.
//! The truncation cap is therefore nearly the whole hemisphere
//! (`x_min` near 0): truncation saves little for Charlie. At `α = 1`
//! (`k = 1`), `K = 15/(8π) · x √(1 − x)`.

use super::{check_alpha, Alpha, LobeError, RadialLobe};
use std::f64::consts::PI;

/// The normalised Charlie prefilter kernel for one `α`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CharlieLobe {
    /// `k = 1/α`
    k: f64,
    /// `(k + 2)(k + 4)/(8π)`
    scale: f64,
}

/// `D_Charlie(n·h)` for `α` (`k = 1/α`): `(2 + k) sin^k θ_h / (2π)`, with
/// `sin^k = (1 − c²)^{k/2}`.
#[inline]
pub fn d_charlie(n_dot_h: f64, alpha: f64) -> f64 {
    let k = 1.0 / alpha;
    let s2 = (1.0 - n_dot_h * n_dot_h).max(0.0);
    (2.0 + k) * s2.powf(0.5 * k) / (2.0 * PI)
}

/// `N(α) = 4 · 2^{−1/(2α)} / (1/α + 4)` (derivation above); underflows to 0
/// for `α < 1/2000`, where [`CharlieLobe::kernel`] stays exact.
pub fn normalization(alpha: Alpha) -> Result<f64, LobeError> {
    let k = 1.0 / check_alpha(alpha)?;
    Ok(4.0 * (-0.5 * k * std::f64::consts::LN_2).exp() / (k + 4.0))
}

impl CharlieLobe {
    pub fn new(alpha: Alpha) -> Result<Self, LobeError> {
        let k = 1.0 / check_alpha(alpha)?;
        Ok(Self { k, scale: (k + 2.0) * (k + 4.0) / (8.0 * PI) })
    }

    pub fn alpha(&self) -> Alpha {
        Alpha(1.0 / self.k)
    }

    /// The kernel's mean cosine `E[d·ω] = 2/(k/2 + 3)`.
    pub fn mean_cos(&self) -> f64 {
        2.0 / (0.5 * self.k + 3.0)
    }
}

impl RadialLobe for CharlieLobe {
    #[inline]
    fn kernel(&self, x: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        let x = x.min(1.0);
        self.scale * x * (1.0 - x).powf(0.5 * self.k)
    }

    fn energy_below(&self, x: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        if x >= 1.0 {
            return 1.0;
        }
        let m = 0.5 * self.k;
        let y = 1.0 - x;
        // y^{m+1} by exp/ln_1p: exact for y near 1 (x near 0, where the mass is).
        let ym1 = ((m + 1.0) * (-x).ln_1p()).exp();
        (1.0 - ym1 * ((m + 2.0) - (m + 1.0) * y)).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::microfacet::quad::gauss_legendre_01;
    use crate::microfacet::testutil::simpson;

    #[test]
    fn normalization_closed_form_matches_numerical_integral() {
        for alpha in [0.02, 0.1, 0.25, 0.5, 1.0] {
            let w = |x: f64| 2.0 * PI * d_charlie(((1.0 + x) / 2.0).sqrt(), alpha) * x;
            let numeric = simpson(w, 0.0, 1.0, 400_000);
            let closed = normalization(Alpha(alpha)).unwrap();
            assert!((closed / numeric - 1.0).abs() < 1e-8, "α={alpha}: {closed} vs {numeric}");
        }
        assert!((normalization(Alpha(1.0)).unwrap() - 4.0 * 0.5f64.sqrt() / 5.0).abs() < 1e-15);
    }

    #[test]
    fn d_is_normalised_in_projected_half_vector_area() {
        for alpha in [0.05, 0.3, 1.0] {
            // ∫ D cos θ dω_h over the hemisphere in c = cos θ_h (dω = 2π dc).
            let total = simpson(|c: f64| 2.0 * PI * d_charlie(c, alpha) * c, 0.0, 1.0, 200_000);
            assert!((total - 1.0).abs() < 1e-6, "α={alpha}: {total}");
        }
    }

    #[test]
    fn white_furnace_over_the_sphere() {
        // ∫ K dω over the sphere in (θ, φ) with a Gauss–Legendre rule in θ.
        let (tx, tw) = gauss_legendre_01(300);
        for alpha in [0.01, 0.1, 0.5, 1.0] {
            let lobe = CharlieLobe::new(Alpha(alpha)).unwrap();
            let mut sum = 0.0;
            for (t, w) in tx.iter().zip(&tw) {
                // The kernel vanishes for θ > π/2 (x < 0): integrate its support.
                let theta = 0.5 * PI * t;
                sum += w * 0.5 * PI * theta.sin() * 2.0 * PI * lobe.kernel(theta.cos());
            }
            assert!((sum - 1.0).abs() < 1e-6, "α={alpha}: {sum}");
        }
    }

    #[test]
    fn energy_below_and_truncation_match_numerical_tail() {
        for alpha in [0.02, 0.1, 0.4, 1.0] {
            let lobe = CharlieLobe::new(Alpha(alpha)).unwrap();
            let tail = |x1: f64| simpson(|x| 2.0 * PI * lobe.kernel(x), 0.0, x1, 200_000);
            for x in [0.01, 0.1, 0.5, 0.9] {
                let (closed, numeric) = (lobe.energy_below(x), tail(x));
                assert!((closed - numeric).abs() < 1e-9 + 1e-8 * numeric, "α={alpha} x={x}: {closed} vs {numeric}");
            }
            for eps in [1e-2, 1e-4, 1e-6] {
                let xm = lobe.truncation_cos(eps);
                let dropped = tail(xm);
                assert!(((dropped - eps) / eps).abs() < 1e-6, "α={alpha} ε={eps}: x_min={xm}, dropped {dropped}");
            }
        }
    }

    #[test]
    fn small_alpha_limit_collapses_onto_the_horizon() {
        // Mean cosine 2/(m+3) against the numerical first moment, and the
        // peak 2α/(1+2α): both go to 0 as α → 0.
        for alpha in [1e-3, 0.01, 0.1, 1.0] {
            let lobe = CharlieLobe::new(Alpha(alpha)).unwrap();
            // Grade towards x = 0, where the mass sits for small α.
            let g = |t: f64| {
                let x = t * t * t;
                2.0 * PI * x * lobe.kernel(x) * 3.0 * t * t
            };
            let mean = simpson(g, 0.0, 1.0, 400_000);
            assert!((mean / lobe.mean_cos() - 1.0).abs() < 1e-7, "α={alpha}: {mean} vs {}", lobe.mean_cos());
            let peak = 2.0 * alpha / (1.0 + 2.0 * alpha);
            let (l, c, r) = (lobe.kernel(peak * 0.99), lobe.kernel(peak), lobe.kernel(peak * 1.01));
            assert!(c > l && c > r, "α={alpha}: peak not at {peak}");
        }
        // The kernel stays finite where N underflows.
        let lobe = CharlieLobe::new(Alpha(1e-4)).unwrap();
        assert_eq!(normalization(Alpha(1e-4)).unwrap(), 0.0);
        assert!(lobe.kernel(1e-4).is_finite() && lobe.kernel(1e-4) > 0.0);
        assert!(lobe.truncation_cos(1e-6) < 1e-6);
    }
}

//! The GGX prefilter lobe as a radial kernel, with its closed-form
//! normalisation and energy distribution.
//!
//! GGX (Trowbridge–Reitz; Walter et al. 2007), `a = α²`:
//!
//! ```text
//! D(h) = a / (π ((n·h)²(a − 1) + 1)²),      ∫_{hemisphere} D(h) (n·h) dω_h = 1.
//! ```
//!
//! With `n = v = d` and `x = d·ω`, `(n·h)² = (1 + x)/2`, so
//! `(n·h)²(a − 1) + 1 = ((1 − x) + a(1 + x))/2 =: τ(x)`, written that way so
//! that nothing cancels near the peak `x = 1` when `a` is tiny (`τ(1) = a`).
//! The prefilter weight is `w(x) = D(x) · max(0, x)`.
//!
//! **Normalisation, closed form.** `N(a) = ∫ w dω = 2π ∫_0^1 D(x) x dx`.
//! With `u = (1 + x)/2` (`x = 2u − 1`, `dx = 2 du`) and `b = a − 1`,
//! `N = 4a ∫_{1/2}^{1} (2u − 1)/(1 + b u)² du`. Writing
//! `2u − 1 = (2/b)(1 + bu) − (2/b + 1)` gives the antiderivative
//! `(2/b²) ln(1 + bu) + (2 + b)/(b²(1 + bu))`, and the energy of the lobe at
//! `d·ω < x` is
//!
//! ```text
//! W(x) = 2π ∫_0^x D(x') x' dx' = (8a/b²) φ(q),   q = b x/(1 + a),
//! φ(q) = ln(1 + q) − q/(1 + q) = q²/2 − 2q³/3 + 3q⁴/4 − …,
//! ```
//!
//! (`1 + q = τ(x)/τ(0)`), i.e. `W(x) = 8a (x/(1 + a))² ψ(q)` with
//! `ψ(q) = φ(q)/q² = Σ_{k≥2} (−1)^k (k−1)/k q^{k−2}`, which has no `1/b`
//! cancellation (the form used here; `|q| < 1` for every `a > 0`). So
//!
//! ```text
//! N(a) = W(1) = 8a/(1 + a)² · ψ((a − 1)/(a + 1))
//!      = 8a/(a − 1)² · ln(2a/(1 + a)) − 4/(a − 1)        (a ≠ 1)
//! ```
//!
//! Checks: `α = 1` (`a = 1`, `q = 0`, `ψ = ½`): `N = 1`, and `D ≡ 1/π`, so
//! `K(x) = max(0, x)/π` — **exactly the clamped-cosine (Lambertian) kernel**,
//! `P(d, 1) = E(d)/π = S(d, 1)` (DESIGN §2), with `W(x) = x²`. As `α → 0`,
//! `N → 4 + 8a ln(2a) → 4`: `D` tends to a delta of unit projected area in
//! `h`, and `dω = 4 (d·h) dω_h` maps it onto `ω` with the factor 4.
//!
//! **Energy below x** is `F(x) = W(x)/N`, monotone in `x`. For small `α` and
//! `x` away from 1, `F(x) ≈ 2a (x/(1 − x) + ln(1 − x))`: GGX's long tail
//! (`D ∝ (1 − x)^{−2}` far from the peak) makes the truncation cap
//! `1 − x_min ≈ 2α²/ε`, far wider than a Phong lobe of the same width
//! (`1 − x_min ≈ ln(1/ε)/s` with `s ≈ 1/(2α²)`): a filter pays for the tail.
//! There is no elementary inverse (it is a Lambert-W problem), so
//! [`RadialLobe::truncation_cos`] bisects the closed form.
//!
//! **Relation to importance sampling (glTF-IBL-Sampler, `filter.frag`).**
//! It draws half vectors with pdf `p_h(h) = D(h)(n·h)` (the GGX sampling
//! formula `cos²θ_h = (1 − ξ)/(1 + (a − 1)ξ)`), sets `l = reflect(−n, h)`,
//! whose pdf is `p_l = p_h / (4 v·h) = D(h)/4` since `v·h = n·h`, and returns
//! `Σ L(l_i) (n·l_i)⁺ / Σ (n·l_i)⁺`. By the law of large numbers this ratio
//! tends to `∫ L D (n·l)⁺ dl / ∫ D (n·l)⁺ dl = ∫ L K dω = P(d, r)`: the same
//! integral, which msenv evaluates as a sum over texels instead of a random
//! estimate (the sampler adds the bias of its mip-filtered samples,
//! Křivánek & Colbert 2008). A corollary, tested below: the mean weight
//! `E[(n·l)⁺]` of the sampler is `N(a)/4`, i.e. the fraction of its samples'
//! weight that survives the horizon.

use super::{check_alpha, Alpha, LobeError, RadialLobe};
use std::f64::consts::PI;

/// The normalised GGX prefilter kernel for one `α`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GgxLobe {
    a: f64,
    norm: f64,
}

/// `ψ(q) = (ln(1 + q) − q/(1 + q))/q²` for `−1 < q < 1`, given `1 + q`
/// separately (exact when it comes from `τ(x)/τ(0)`). Series below
/// `|q| < 0.1` (terms fall by 10× each; 24 terms reach 1e-24), closed form
/// above, where the cancellation costs at most 2 digits.
fn psi(q: f64, one_plus_q: f64) -> f64 {
    if q.abs() < 0.1 {
        let mut sum = 0.0;
        let mut qk = 1.0; // q^{k−2}
        let mut sign = 1.0;
        for k in 2..26 {
            sum += sign * (k - 1) as f64 / k as f64 * qk;
            qk *= q;
            sign = -sign;
        }
        sum
    } else {
        (one_plus_q.ln() - q / one_plus_q) / (q * q)
    }
}

/// `W(x)` for `0 ≤ x ≤ 1`: the lobe's unnormalised energy at `d·ω < x`.
fn energy_w(a: f64, x: f64) -> f64 {
    let q = (a - 1.0) * x / (1.0 + a);
    let one_plus_q = ((1.0 - x) + a * (1.0 + x)) / (1.0 + a);
    let r = x / (1.0 + a);
    8.0 * a * r * r * psi(q, one_plus_q)
}

/// `N(a) = ∫ D(h) max(0, d·ω) dω` in closed form (derivation above).
pub fn normalization(alpha: Alpha) -> Result<f64, LobeError> {
    let a = check_alpha(alpha)?;
    Ok(energy_w(a * a, 1.0))
}

/// `D_GGX` as a function of `n·h`, `a = α²`:
/// `a / (π ((n·h)²(a − 1) + 1)²)`, evaluated as `a/(π (1 − c² + a c²)²)`.
#[inline]
pub fn d_ggx(n_dot_h: f64, alpha: f64) -> f64 {
    d_ggx_sq(n_dot_h * n_dot_h, alpha * alpha)
}

/// [`d_ggx`] from `c2 = (n·h)²` and `a = α²` (what a caller that never
/// forms h has: `microfacet::reference::ggx_term`).
#[inline(always)]
pub fn d_ggx_sq(c2: f64, a: f64) -> f64 {
    let t = (1.0 - c2) + a * c2;
    a / (PI * t * t)
}

impl GgxLobe {
    pub fn new(alpha: Alpha) -> Result<Self, LobeError> {
        let al = check_alpha(alpha)?;
        let a = al * al;
        Ok(Self { a, norm: energy_w(a, 1.0) })
    }

    pub fn alpha(&self) -> Alpha {
        Alpha(self.a.sqrt())
    }

    /// `N(a)`, the integral of the unnormalised weight `D(h) max(0, d·ω)`.
    pub fn normalization(&self) -> f64 {
        self.norm
    }

    /// The unnormalised weight `w(x) = D(h) max(0, x)`, `D` with
    /// `τ(x) = ((1 − x) + a(1 + x))/2` (no cancellation at the peak).
    #[inline]
    pub fn weight(&self, x: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        let x = x.min(1.0);
        let t = 0.5 * ((1.0 - x) + self.a * (1.0 + x));
        self.a / (PI * t * t) * x
    }
}

impl RadialLobe for GgxLobe {
    #[inline]
    fn kernel(&self, x: f64) -> f64 {
        self.weight(x) / self.norm
    }

    fn energy_below(&self, x: f64) -> f64 {
        if x <= 0.0 {
            0.0
        } else if x >= 1.0 {
            1.0
        } else {
            (energy_w(self.a, x) / self.norm).min(1.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::microfacet::quad::gauss_legendre_01;
    use crate::microfacet::testutil::simpson;
    use crate::rng::SplitMix64;

    /// `∫_{x0}^{x1} 2π w(x) dx` by Simpson in the variable `σ = ln τ(x)`,
    /// which straightens the GGX peak (`τ` runs from `(1+a)/2` down to `a`),
    /// so even `α = 10⁻³` is resolved; independent of the closed form.
    fn numeric_energy(a: f64, x0: f64, x1: f64) -> f64 {
        let tau = |x: f64| 0.5 * ((1.0 - x) + a * (1.0 + x));
        // x(τ) = ((1 + a) − 2τ)/(1 − a); dx = −2 dτ/(1 − a) = −2τ dσ/(1 − a)
        let (s0, s1) = (tau(x0).ln(), tau(x1).ln());
        let f = |s: f64| {
            let t = s.exp();
            let x = ((1.0 + a) - 2.0 * t) / (1.0 - a);
            2.0 * PI * a / (PI * t * t) * x * (2.0 * t / (1.0 - a))
        };
        simpson(f, s1, s0, 200_000)
    }

    #[test]
    fn normalization_closed_form_matches_numerical_integral() {
        for alpha in [1e-3, 0.01, 0.05, 0.1, 0.3, 0.5, 0.8, 0.95] {
            let a = alpha * alpha;
            let closed = normalization(Alpha(alpha)).unwrap();
            let numeric = numeric_energy(a, 0.0, 1.0);
            assert!((closed / numeric - 1.0).abs() < 1e-9, "α={alpha}: {closed} vs {numeric}");
            // The textbook form (a ≠ 1) agrees where it does not cancel.
            let b = a - 1.0;
            let textbook = 8.0 * a / (b * b) * (2.0 * a / (1.0 + a)).ln() - 4.0 / b;
            assert!((closed - textbook).abs() < 1e-9, "α={alpha}: {closed} vs {textbook}");
        }
        // α = 1: N = 1 exactly; α → 0: N → 4.
        assert!((normalization(Alpha(1.0)).unwrap() - 1.0).abs() < 1e-15);
        let n = normalization(Alpha(1e-6)).unwrap();
        assert!((n - 4.0).abs() < 1e-9, "{n}");
        // Near α = 1 the series branch and the closed form meet smoothly.
        let (n1, n2) = (normalization(Alpha(0.999)).unwrap(), normalization(Alpha(0.99899)).unwrap());
        assert!(n1 < 1.0 + 1e-2 && n1 > 1.0 - 1e-2 && (n1 - n2).abs() < 1e-4);
    }

    #[test]
    fn white_furnace_over_the_sphere() {
        // ∫ K(d·ω) dω over the whole sphere by an independent 2-D rule in
        // (θ, φ) about an arbitrary axis d, with θ graded towards d as
        // θ = Θ(t) = t⁴ · π/2 over the kernel's support θ ≤ π/2 (it is
        // concentrated near θ = 0).
        let (tx, tw) = gauss_legendre_01(400);
        for alpha in [0.05, 0.2, 0.6, 1.0] {
            let lobe = GgxLobe::new(Alpha(alpha)).unwrap();
            let mut sum = 0.0;
            for (t, w) in tx.iter().zip(&tw) {
                let theta = 0.5 * PI * t.powi(4);
                let dtheta = 0.5 * PI * 4.0 * t.powi(3);
                // The azimuth integral of a radial kernel is 2π; the sphere
                // element is sin θ dθ dφ.
                sum += w * dtheta * theta.sin() * 2.0 * PI * lobe.kernel(theta.cos());
            }
            assert!((sum - 1.0).abs() < 1e-6, "α={alpha}: ∫K dω = {sum}");
        }
    }

    #[test]
    fn d_is_normalised_in_projected_half_vector_area() {
        // ∫ D(h) (n·h) dω_h = 1 over the hemisphere, in c = n·h (dω = 2π dc),
        // with the sampling map c² = (1 − ξ)/(1 + (a − 1)ξ) as the variable.
        for alpha in [0.02, 0.3, 1.0] {
            let a: f64 = alpha * alpha;
            let f = |c: f64| 2.0 * PI * d_ggx(c, alpha) * c;
            // Grade towards c = 1: c = 1 − (1 − t)^k.
            let g = |t: f64| {
                let k = 8.0;
                let c = 1.0 - (1.0 - t).powf(k);
                f(c) * k * (1.0 - t).powf(k - 1.0)
            };
            let total = simpson(g, 0.0, 1.0, 400_000);
            assert!((total - 1.0).abs() < 2e-6, "α={alpha} a={a}: {total}");
        }
    }

    #[test]
    fn alpha_one_is_the_clamped_cosine() {
        let lobe = GgxLobe::new(Alpha(1.0)).unwrap();
        for i in 0..=100 {
            let x = -1.0 + 2.0 * i as f64 / 100.0;
            assert!((lobe.kernel(x) - x.max(0.0) / PI).abs() < 1e-15, "x={x}");
            if x >= 0.0 {
                assert!((lobe.energy_below(x) - x * x).abs() < 1e-15);
            }
        }
        // So its truncation bound is Phong s = 1's: x_min = √ε.
        for eps in [1e-2, 1e-4, 1e-8] {
            let xm = lobe.truncation_cos(eps);
            assert!((xm - eps.sqrt()).abs() < 1e-12, "ε={eps}: {xm}");
        }
    }

    #[test]
    fn energy_below_matches_numerical_tail_and_truncation_drops_epsilon() {
        for alpha in [0.005, 0.02, 0.1, 0.4, 0.9] {
            let lobe = GgxLobe::new(Alpha(alpha)).unwrap();
            let a = alpha * alpha;
            for x in [0.1, 0.5, 0.9, 0.99] {
                let closed = lobe.energy_below(x);
                let numeric = numeric_energy(a, 0.0, x) / lobe.normalization();
                assert!((closed / numeric - 1.0).abs() < 1e-8, "α={alpha} x={x}: {closed} vs {numeric}");
            }
            for eps in [1e-2, 1e-4, 1e-6] {
                let xm = lobe.truncation_cos(eps);
                assert!((0.0..1.0).contains(&xm));
                let dropped = numeric_energy(a, 0.0, xm) / lobe.normalization();
                assert!(((dropped - eps) / eps).abs() < 1e-7, "α={alpha} ε={eps}: x_min={xm}, dropped {dropped}");
            }
        }
    }

    #[test]
    fn small_alpha_limit() {
        // As α → 0: the kernel's energy below any fixed x < 1 vanishes like
        // 2a (x/(1−x) + ln(1−x)), and x_min(ε) → 1 with 1 − x_min ≈ 2a/ε.
        for alpha in [1e-2, 1e-3, 1e-4] {
            let lobe = GgxLobe::new(Alpha(alpha)).unwrap();
            let a = alpha * alpha;
            for x in [0.5f64, 0.9] {
                let asym = 2.0 * a * (x / (1.0 - x) + (1.0 - x).ln());
                let got = lobe.energy_below(x);
                assert!((got / asym - 1.0).abs() < 20.0 * a / (1.0 - x).powi(2) + 1e-6, "α={alpha} x={x}: {got} vs {asym}");
            }
            // At x_min the asymptotic form equals ε: with δ = 1 − x_min,
            // 2a (1/δ − 1 + ln δ) = ε, so δ → 2a/ε once ε ≫ a.
            let eps = 1e-3;
            let delta = 1.0 - lobe.truncation_cos(eps);
            let asym = 2.0 * a * (1.0 / delta - 1.0 + delta.ln());
            assert!((asym / eps - 1.0).abs() < 20.0 * a / delta.powi(2) + 1e-6, "α={alpha}: δ = {delta}");
            if alpha <= 1e-3 {
                assert!((delta / (2.0 * a / eps) - 1.0).abs() < 0.02, "α={alpha}: 1−x_min = {delta}");
            }
        }
        assert_eq!(GgxLobe::new(Alpha(0.0)), Err(LobeError::AlphaOutOfRange(0.0)));
        assert!(GgxLobe::new(Alpha(f64::NAN)).is_err() && GgxLobe::new(Alpha(1.5)).is_err());
    }

    #[test]
    fn importance_sampler_mean_weight_is_n_over_4() {
        // glTF-IBL-Sampler's estimator: h ~ D(h)(n·h), l = reflect(−n, h),
        // weight (n·l)⁺. Its expectation is ∫ D/4 (n·l)⁺ dl = N/4.
        let mut rng = SplitMix64(12);
        for alpha in [0.1, 0.5, 1.0] {
            let a: f64 = alpha * alpha;
            let n = 400_000;
            let mut sum = 0.0;
            for _ in 0..n {
                let xi = rng.next_f64();
                let c2 = (1.0 - xi) / (1.0 + (a - 1.0) * xi);
                // With v = n, n·l = 2(n·h)² − 1, independent of the azimuth.
                sum += (2.0 * c2 - 1.0).max(0.0);
            }
            let mean = sum / n as f64;
            let want = normalization(Alpha(alpha)).unwrap() / 4.0;
            assert!((mean - want).abs() < 2e-3, "α={alpha}: {mean} vs {want}");
        }
    }
}

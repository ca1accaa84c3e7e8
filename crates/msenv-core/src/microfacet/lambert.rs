//! The Lambertian (clamped-cosine) kernel `K(x) = max(0, x)/π`.
//!
//! `∫ K dω = 2π ∫_0^1 x/π dx = 1`, so `∫ L K dω = E(d)/π`, the irradiance
//! about `d` over π: the outgoing radiance of a white Lambertian surface. It
//! is the GGX kernel at `α = 1` ([`super::ggx`]) and the normalised Phong
//! lobe at `s = 1` (`S(d, 1)`, DESIGN §2), so a Phong map's `s = 1` level
//! already holds it. Its energy below `x` is `x²`, so dropping `d·ω < √ε`
//! loses exactly `ε`, as for Phong `s = 1` (`ε^{1/(s+1)}`).
//!
//! For a compact form of the same convolution see [`super::sh`] (SH9, the
//! Ramamoorthi–Hanrahan band constants `π, 2π/3, π/4` are this kernel's
//! Legendre coefficients times `4π/(2l + 1)`).

use super::RadialLobe;
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LambertLobe;

impl RadialLobe for LambertLobe {
    #[inline]
    fn kernel(&self, x: f64) -> f64 {
        x.clamp(0.0, 1.0) / PI
    }

    fn energy_below(&self, x: f64) -> f64 {
        let x = x.clamp(0.0, 1.0);
        x * x
    }

    /// Closed form: `√ε`.
    fn truncation_cos(&self, energy_dropped: f64) -> f64 {
        energy_dropped.clamp(0.0, 1.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lobe;
    use crate::microfacet::testutil::simpson;

    #[test]
    fn normalised_and_equal_to_phong_s1() {
        let total = simpson(|x| 2.0 * PI * LambertLobe.kernel(x), -1.0, 1.0, 20_000);
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        for i in 0..=50 {
            let x = i as f64 / 50.0;
            assert!((LambertLobe.kernel(x) - lobe::normalization(1.0) * x).abs() < 1e-16);
        }
        for eps in [1e-3, 1e-9] {
            assert!((LambertLobe.truncation_cos(eps) - lobe::truncation_cos(1.0, eps)).abs() < 1e-15);
            let xm = LambertLobe.truncation_cos(eps);
            let dropped = simpson(|x| 2.0 * PI * LambertLobe.kernel(x), 0.0, xm, 1000);
            assert!((dropped - eps).abs() < 1e-12 * eps.max(1e-3));
        }
    }
}

//! Typed roughness parameters, with the one conversion between them.
//!
//! Three quantities are called "roughness" in the wild; here each has a type:
//! - [`Shininess`] `s`: the Phong exponent about the reflection vector, the
//!   native parameter of the multi-scale map;
//! - [`PerceptualRoughness`] `r`: glTF's `roughnessFactor`, in [0, 1];
//! - [`Alpha`] `α = r²`: the microfacet width.
//!
//! Conversion (DESIGN §2): `α = r²`; the Blinn–Phong exponent with the same
//! highlight width as a Beckmann/GGX lobe of width α is `n = 2/α² − 2`
//! (Walter et al. 2007, §5.2); a lobe about the reflection vector has about a
//! quarter of the half-vector exponent (the half vector moves half as fast as
//! the reflection vector, so angles double and exponents divide by 4), so
//! `s = n/4 = (2/α² − 2)/4`.

/// The smallest α the conversion to shininess takes (a mirror: s ≈ 5·10⁷).
pub const ALPHA_FLOOR: f64 = 1e-4;

/// The smallest perceptual roughness anything microfacet reads:
/// `√ALPHA_FLOOR` (α = r² = 10⁻⁴). The GGX references raise r to it (α = 0
/// is outside GGX, and a narrower lobe is a delta to any panorama), and the
/// split sum's DFG table starts there.
pub const MIN_ROUGHNESS: f64 = 0.01;

#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct Shininess(pub f64);

#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct PerceptualRoughness(pub f64);

#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct Alpha(pub f64);

impl PerceptualRoughness {
    pub fn alpha(self) -> Alpha {
        Alpha(self.0 * self.0)
    }
    pub fn shininess(self) -> Shininess {
        self.alpha().shininess()
    }
}

impl Alpha {
    pub fn perceptual(self) -> PerceptualRoughness {
        PerceptualRoughness(self.0.max(0.0).sqrt())
    }
    /// `s = (2/α² − 2)/4`, ≥ 0; α is floored at [`ALPHA_FLOOR`] (s ≈ 5·10⁷).
    pub fn shininess(self) -> Shininess {
        let a = self.0.max(ALPHA_FLOOR);
        Shininess(((2.0 / (a * a) - 2.0) / 4.0).max(0.0))
    }
}

impl Shininess {
    /// Inverse of [`Alpha::shininess`]: `α = √(2 / (4s + 2))`.
    pub fn alpha(self) -> Alpha {
        Alpha((2.0 / (4.0 * self.0.max(0.0) + 2.0)).sqrt())
    }
    pub fn perceptual(self) -> PerceptualRoughness {
        self.alpha().perceptual()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_round_trip() {
        for r in [0.05, 0.1, 0.3, 0.5, 0.8, 1.0] {
            let s = PerceptualRoughness(r).shininess();
            let back = s.perceptual().0;
            assert!((back - r).abs() < 1e-12, "{r} -> {s:?} -> {back}");
        }
        // Fully rough is s = 0 (the hemisphere mean); r = 0.5 is s = 7.5.
        assert_eq!(PerceptualRoughness(1.0).shininess().0, 0.0);
        assert!((PerceptualRoughness(0.5).shininess().0 - 7.5).abs() < 1e-12);
        assert_eq!(MIN_ROUGHNESS, ALPHA_FLOOR.sqrt());
        // Monotone: rougher means a smaller exponent.
        assert!(PerceptualRoughness(0.2).shininess() > PerceptualRoughness(0.3).shininess());
    }
}

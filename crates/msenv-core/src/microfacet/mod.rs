//! Microfacet image-based lighting, the pure maths (issue 12): the GGX and
//! Charlie prefilter lobes as radially symmetric kernels with their
//! normalisation and truncation bound, the Lambertian kernel and its SH9
//! irradiance, and the split-sum DFG table.
//!
//! **The prefilter lobes** (DESIGN §2, "Microfacet lobes"). With the split
//! sum's assumption `N = V = R = d`, a source direction `ω` is weighted by
//! `D(h) · max(0, d·ω)`, `h = (d + ω)/|d + ω|`. Since
//! `(d·h)² = (1 + d·ω)/2`, the weight is a function of `x = d·ω` alone, so
//! every lobe here is a [`RadialLobe`]: a kernel `K(x)` with `∫ K dω = 1`
//! (`dω = 2π dx` for a radial function), the fraction of its energy below a
//! cosine, and the cosine below which a filter may drop texels. The
//! prefiltered radiance is
//!
//! ```text
//! P(d, r) = ∫ L(ω) K(d·ω) dω
//! ```
//!
//! which is what glTF-IBL-Sampler's importance-sampled estimator converges
//! to (see [`ggx`] for the proof), so maps made with these kernels drop into
//! the glTF Sample Viewer.
//!
//! Roughness is typed ([`crate::shininess`]): materials give a
//! [`PerceptualRoughness`] `r` (glTF's `roughnessFactor`), the lobes take its
//! one conversion [`PerceptualRoughness::alpha`], `α = r²`.
//!
//! Modules: [`ggx`], [`charlie`], [`lambert`] (the lobes), [`sh`] (SH9
//! irradiance, EXT_lights_image_based's convention), [`dfg`] (the split-sum
//! table), [`quad`] (Gauss–Legendre nodes).

pub mod charlie;
pub mod dfg;
pub mod ggx;
pub mod lambert;
pub mod quad;
pub mod reference;
pub mod sh;

pub use crate::shininess::{Alpha, PerceptualRoughness};
pub use charlie::CharlieLobe;
pub use ggx::GgxLobe;
pub use lambert::LambertLobe;

use std::fmt;

/// A lobe that is a function of `x = d·ω` alone, normalised over the sphere.
pub trait RadialLobe {
    /// The normalised kernel `K(x)`, `∫_{S²} K(d·ω) dω = 2π ∫_{-1}^{1} K(x) dx = 1`.
    fn kernel(&self, x: f64) -> f64;

    /// The fraction of the lobe's energy at `d·ω < x`: 0 at `x ≤ 0` (every
    /// lobe here is zero below the horizon `x = 0`), 1 at `x ≥ 1`,
    /// nondecreasing in between.
    fn energy_below(&self, x: f64) -> f64;

    /// The cosine `x_min` below which a filter may drop texels: the largest
    /// `x` in [0, 1] with `energy_below(x) ≤ ε`, so dropping `d·ω < x_min`
    /// loses at most the fraction `ε` of the lobe's energy (with the kept
    /// weights renormalised, a constant environment stays exact and any other
    /// errs by at most `ε · (max L outside − mean L inside)`, as `lobe.rs`
    /// states for Phong).
    ///
    /// Default: bisection on the closed-form [`RadialLobe::energy_below`],
    /// which is monotone, to the last bit of `x` (at most ~1100 halvings:
    /// about 55 when `x_min` is near 1, more when it is near 0, as Charlie's
    /// is). It returns a point where the bound holds, never one just past it.
    fn truncation_cos(&self, energy_dropped: f64) -> f64 {
        if energy_dropped.is_nan() || energy_dropped <= 0.0 {
            return 0.0;
        }
        if energy_dropped >= 1.0 {
            return 1.0;
        }
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        while hi - lo > 0.0 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if self.energy_below(mid) <= energy_dropped {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

/// A roughness a lobe cannot take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LobeError {
    /// `α` must be finite and in (0, 1]. `α = 0` is the mirror: its "lobe"
    /// is a delta, `P(d, 0) = L(d)`, and a bake copies the source instead.
    AlphaOutOfRange(f64),
    /// `N·V` must be finite and in (0, 1].
    CosineOutOfRange(f64),
}

impl fmt::Display for LobeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LobeError::AlphaOutOfRange(a) => write!(
                f,
                "microfacet alpha {a} is outside (0, 1] (alpha = roughness²; roughness 0 is a mirror, copy the source)"
            ),
            LobeError::CosineOutOfRange(c) => write!(f, "N·V = {c} is outside (0, 1]"),
        }
    }
}

impl std::error::Error for LobeError {}

pub(crate) fn check_alpha(alpha: Alpha) -> Result<f64, LobeError> {
    let a = alpha.0;
    if a.is_finite() && a > 0.0 && a <= 1.0 { Ok(a) } else { Err(LobeError::AlphaOutOfRange(a)) }
}

#[cfg(test)]
pub(crate) mod testutil {
    //! Independent integrators for the tests: composite Simpson in `x`,
    //! nothing shared with the code under test.

    /// `∫_a^b f(x) dx` by composite Simpson with `n` (even) panels.
    pub fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        let n = n + n % 2;
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            let x = a + h * i as f64;
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(x);
        }
        s * h / 3.0
    }
}

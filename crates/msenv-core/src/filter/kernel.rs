//! The lobes the filter convolves with, as radial kernels of `x = d·ω`
//! (`microfacet` derives each one's normalisation and energy): how wide
//! each is (which pyramid level it reads), where it may be truncated, and
//! its per-texel weight in the form the inner loop evaluates, a function of
//! `q = 1 − x` (computed without cancellation near the peak, see `texel`).
//!
//! The weights drop constant factors: the filter renormalises by the kept
//! weights `Σ w ΔΩ`, so only the shape matters there (and a constant
//! environment comes back exactly: the white furnace at every roughness).

use crate::lobe;
use crate::microfacet::{Alpha, CharlieLobe, GgxLobe, LambertLobe, LobeError, RadialLobe};

/// One lobe at one width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kernel {
    /// The normalised Phong lobe `(s+1)/(2π) x^s` (DESIGN §2).
    Phong { s: f64 },
    /// GGX with `N = V = R = d`: `D(h) x / N(α)` (`microfacet::ggx`).
    Ggx(GgxLobe),
    /// Charlie (sheen): `D_Charlie(h) x / N(α)` (`microfacet::charlie`).
    Charlie(CharlieLobe),
    /// The clamped cosine `x/π`: `P(d) = E(d)/π` (`microfacet::lambert`).
    Lambert,
}

impl Kernel {
    pub fn phong(s: f64) -> Self {
        Kernel::Phong { s }
    }

    pub fn ggx(alpha: Alpha) -> Result<Self, LobeError> {
        GgxLobe::new(alpha).map(Kernel::Ggx)
    }

    pub fn charlie(alpha: Alpha) -> Result<Self, LobeError> {
        CharlieLobe::new(alpha).map(Kernel::Charlie)
    }

    /// The angular scale (radians) on which the kernel varies near where
    /// its weight is: the pyramid level read is the coarsest whose texels
    /// are at most `σ/k` apart (`FilterParams::texels_per_sigma`).
    ///
    /// - Phong: `1/√s` (`lobe::level_sigma`).
    /// - GGX: near the peak `D ∝ (1 + θ_h²/α²)^{−2} ≈ exp(−2θ_h²/α²)` and
    ///   `θ = 2θ_h`, so `exp(−θ²/(2α²))`: a Gaussian of deviation `α`.
    /// - Charlie: `K ∝ x (1 − x)^m ≈ x e^{−m x}` (`m = 1/(2α)`) near the
    ///   horizon where its weight lives: a Gamma(2) profile of scale
    ///   `1/m = 2α` in `x ≈ π/2 − θ`.
    /// - Lambert: the cosine, broad.
    ///
    /// Phong's is capped at `lobe::LEVEL_SIGMA_MAX`, GGX's and Lambert's at
    /// [`BROAD_SIGMA`], Charlie's at half that (its weight sits near the
    /// horizon, where a bright source read in a coarse texel straddling
    /// the kink of `max(0, x)` errs most).
    pub fn sigma(&self) -> f64 {
        match self {
            Kernel::Phong { s } => lobe::level_sigma(*s),
            Kernel::Ggx(g) => g.alpha().0.min(BROAD_SIGMA),
            Kernel::Charlie(c) => (2.0 * c.alpha().0).min(0.5 * BROAD_SIGMA),
            Kernel::Lambert => BROAD_SIGMA,
        }
    }

    /// The cosine below which texels may be dropped for the energy budget
    /// `ε`. GGX is never truncated (0: the whole hemisphere): its tail
    /// `D ∝ (1 − x)^{−2}` would need `1 − x_min ≈ 2α²/ε`, nearly the
    /// hemisphere anyway, and the filter reads it in rings of coarser
    /// levels instead ([`Kernel::ring_texels`]), so it costs little.
    pub fn truncation_cos(&self, energy_dropped: f64) -> f64 {
        match self {
            Kernel::Phong { s } => lobe::truncation_cos(*s, energy_dropped),
            Kernel::Ggx(_) => 0.0,
            Kernel::Charlie(c) => c.truncation_cos(energy_dropped),
            Kernel::Lambert => LambertLobe.truncation_cos(energy_dropped),
        }
    }

    /// The normalised kernel `K(x)` in f64 (`∫ K dω = 1`): what the exact
    /// reference sums.
    pub fn kernel(&self, x: f64) -> f64 {
        match self {
            Kernel::Phong { s } => {
                if x > 0.0 {
                    lobe::normalization(*s) * x.min(1.0).powf(*s)
                } else {
                    0.0
                }
            }
            Kernel::Ggx(g) => g.kernel(x),
            Kernel::Charlie(c) => c.kernel(x),
            Kernel::Lambert => LambertLobe.kernel(x),
        }
    }

    /// For a heavy-tailed kernel, how far (in texels of the level read) the
    /// filter reads each level before moving to the next, twice coarser: the
    /// cap is read as a disk at the finest level and rings of doubling radius
    /// at coarser ones, each ring `R` texels of its own level in radius (its
    /// inner edge `R/2`). `None`: one level (Phong, Charlie, Lambert, whose
    /// kernels have no long tail).
    ///
    /// Why rings are exact enough: a ring at angle θ from `d` reads texels
    /// `h ≈ θ/(R/2)` wide where GGX's tail `K ∝ θ^{−4}` has relative
    /// curvature ~`20/θ²`, so a texel's mean differs from its centroid value
    /// by ~`20h²/24θ² ≈ 3.3/R²` of the ring's share (~1 % at R = 15, and the
    /// tail holds a small share of the lobe); the levels' shares overlap in
    /// linear ramps (`filter::Window`), so a coarse texel on a ring's edge
    /// is weighted smoothly. The ring count is `log₂` of the cap over the
    /// core, so a sharp GGX lobe costs `~πR²` texels per ring instead of the
    /// whole hemisphere at the finest level. Rings stop coarsening at the
    /// level of [`BROAD_SIGMA`]: coarser texels straddle the horizon.
    pub fn ring_texels(&self, texels_per_sigma: f64) -> Option<f64> {
        match self {
            Kernel::Ggx(_) => Some(RING_TEXELS_PER_K * texels_per_sigma),
            _ => None,
        }
    }

    /// The one parameter of the per-texel weight `w(q)`: Phong's `s`; GGX's
    /// `a = α²` (`a/(π τ²)·x` with `τ = (q + a(2 − q))/2`, 4a/π dropped);
    /// Charlie's `m = 1/(2α)` (`x (1 − x)^m = (1 − q) q^m`); none for
    /// Lambert's `x`.
    pub fn weight_param(&self) -> f64 {
        match *self {
            Kernel::Phong { s } => s,
            Kernel::Ggx(g) => g.alpha().0 * g.alpha().0,
            Kernel::Charlie(c) => 0.5 / c.alpha().0,
            Kernel::Lambert => 0.0,
        }
    }

    /// The microfacet width `α` (`None` for Phong and Lambert).
    pub fn alpha(&self) -> Option<f64> {
        match self {
            Kernel::Ggx(g) => Some(g.alpha().0),
            Kernel::Charlie(c) => Some(c.alpha().0),
            Kernel::Phong { .. } | Kernel::Lambert => None,
        }
    }

    /// The code the GPU bake switches on (`KERNEL_*` in msenv-gpu's
    /// prelude, generated from these).
    pub const fn code(&self) -> u32 {
        match self {
            Kernel::Phong { .. } => Self::CODE_PHONG,
            Kernel::Ggx(_) => Self::CODE_GGX,
            Kernel::Charlie(_) => Self::CODE_CHARLIE,
            Kernel::Lambert => Self::CODE_LAMBERT,
        }
    }
    pub const CODE_PHONG: u32 = 0;
    pub const CODE_GGX: u32 = 1;
    pub const CODE_CHARLIE: u32 = 2;
    pub const CODE_LAMBERT: u32 = 3;

    /// The per-texel weight the inner loop evaluates.
    pub(super) fn weight(&self) -> Weight {
        let p = self.weight_param() as f32;
        match *self {
            Kernel::Phong { .. } => Weight::Phong(p),
            Kernel::Ggx(_) => Weight::Ggx(p),
            Kernel::Charlie(_) => Weight::Charlie(p),
            Kernel::Lambert => Weight::Lambert,
        }
    }
}

/// The widest σ a microfacet kernel reports: a broad lobe reads a level
/// whose rows are at most `BROAD_SIGMA/k` apart (a 256×128 level at the
/// default k = 2.5). A cosine-like kernel curves on the scale of the whole
/// hemisphere, but its kink at the horizon `max(0, x)` does not: a bright
/// source inside a coarse texel that straddles the horizon is counted whole
/// or not at all. Measured against the exact integral on a sky with a sun
/// 2000× the sky (tests/microfacet_bake.rs), GGX r = 6/7: p99 3.1 % at
/// σ ≤ 0.25 (a 64×32 level), 0.11 % at σ ≤ 0.1; Charlie r = 2/7 needs half
/// that (p99 2.0 % → 0.017 %).
pub const BROAD_SIGMA: f64 = 0.1;

/// The reach of each ring level in texels per unit of `texels_per_sigma`
/// (15 texels at the default quality's k = 2.5), chosen by measurement
/// against the exact prefilter integral (docs/PERFORMANCE.md, "GGX rings":
/// on courtyard, 100 directions, r = 1/7 … 1, the median error is 0.03–0.14 %
/// at 6, 0.06–0.32 % at 4, 0.3–1.5 % at 2).
pub const RING_TEXELS_PER_K: f64 = 6.0;

/// A kernel's weight as a function of `q = 1 − x`, in f32.
#[derive(Clone, Copy, Debug)]
pub(super) enum Weight {
    Phong(f32),
    Ggx(f32),
    Charlie(f32),
    Lambert,
}

//! The split-sum DFG table: GGX scale and bias with height-correlated Smith
//! visibility, Filament's multiple-scattering form of it, and Charlie's DG
//! term for sheen, by deterministic quadrature.
//!
//! **Definitions** (`μ = N·V`, `α = r²`, `a = α²`, `f_r = D V F` with
//! `V = G/(4 N·V N·L)` the visibility, Schlick's
//! `F = F0 + (1 − F0) F_c`, `F_c = (1 − V·H)⁵`):
//!
//! ```text
//! ∫ f_r (n·l) dl = F0 · A(μ, r) + B(μ, r)
//! A = ∫ D V (1 − F_c) (n·l) dl,   B = ∫ D V F_c (n·l) dl
//! V = 0.5 / (N·L √(μ²(1 − a) + a) + μ √((N·L)²(1 − a) + a))
//! C = ∫ D_Charlie V_N (n·l) dl,    V_N = min(1, 1/(4(N·L + μ − N·L μ)))
//! ```
//!
//! `V` is Heitz 2014's height-correlated `G₂ = 1/(1 + Λ(v) + Λ(l))`
//! ("Understanding the Masking-Shadowing Function in Microfacet-Based
//! BRDFs") with GGX's `Λ`, divided by `4 N·V N·L`.
//! `A + B = ∫ D V (n·l) dl` is the single-scattering directional albedo
//! (the F0 = 1 white furnace): `1 − (A + B)` is exactly the energy the
//! single-scattering BRDF loses to multiple scattering. Filament's
//! multiple-scattering LUT (Filament.md, "Pre-integration for
//! multiscattering") stores `DFG₁ = B` and `DFG₂ = A + B`, reconstructs the
//! same `F0·A + B = (1 − F0)·DFG₁ + F0·DFG₂` (it assumes `f90 = 1`), and
//! scales the specular lobe by `1 + F0 (1/DFG₂ − 1)` to restore the lost
//! energy: [`filament_multiscatter`], [`energy_compensation`]. `V_N` is
//! Neubelt & Pettineo's visibility (SIGGRAPH 2013, "Crafting a Next-Gen
//! Material Pipeline for The Order: 1886"), which Filament calls
//! `V_Neubelt` (guarding only half-float overflow) and glTF-IBL-Sampler
//! `V_Ashikhmin` (clamped to [0, 1], as here: the clamp acts only where
//! `N·L + μ − N·L μ < ¼`, so only for `μ < ¼`). glTF-IBL-Sampler writes
//! `C` into its LUT's third channel and the glTF Sample Viewer reads it as
//! the sheen scale (`u_CharlieLUT.b`).
//!
//! *Note on that tool (`filter.frag`, read 2026-12):* its Charlie LUT loop
//! samples `h` with the Charlie pdf (`α = r²`) but weights each sample as
//! if `h` were uniform over the hemisphere (`8π D V (n·l)(v·h)`), and
//! evaluates that `D` with `α = r`; what it converges to is therefore
//! `∫ p_h · 8π D_{α=r} V_N (n·l)(v·h) dω_h`, not the `C` its comments
//! describe (the test `gltf_ibl_sampler_charlie_estimator_differs` prints
//! both). msenv computes `C` as defined above. Its GGX channels are A and B.
//!
//! **Closed forms used as tests.** At `α = 1`: `D = 1/π`, `V = 0.5/(N·L + μ)`,
//! so `A + B = ∫_0^1 t/(t + μ) dt = 1 − μ ln((1 + μ)/μ)` (`1 − ln 2` at
//! `μ = 1`: GGX at roughness 1 loses 69 % at normal incidence). At `μ = 1`:
//! `V_N = ¼` and `C = N_Charlie(α)/4 = 2^{−1/(2α)}/(1/α + 4)`. As `r → 0`
//! (`μ > 0`): `G → 1`, `h → n`, `A → 1 − (1 − μ)⁵`, `B → (1 − μ)⁵`.
//!
//! **Quadrature.** Each integral is over half vectors,
//! `∫ f (n·l) dl = ∫ p_h(h) g(h) dω_h` with `p_h = D(h)(n·h)` and
//! `g = 4 V (n·l)(v·h)/(n·h)` (the Jacobian `dl = 4 (v·h) dω_h`; `D`
//! cancels), in the frame `n = z`, `v = (√(1 − μ²), 0, μ)`,
//! `h = (sin θ cos φ, sin θ sin φ, cos θ)`. The region `n·l > 0` is exact:
//! `n·l = 2(v·h) cos θ − μ > 0 ⇔ cos φ > κ(θ) = −cot θ_v cot 2θ`, which
//! is increasing in θ, so
//! - `θ < θ₁ = π/4 − θ_v/2`: every φ (the reflected `l` stays up);
//! - `θ₁ < θ < θ₂ = π/4 + θ_v/2`: `|φ| < acos κ(θ)`;
//! - `θ > θ₂`: none.
//!
//! On the first band `g` is smooth and 2π-periodic in φ, so the midpoint
//! rule on [0, π] converges geometrically; on the second, Gauss–Legendre on
//! [0, acos κ]; where the integrand has a kink at a known `n·l` (Charlie's
//! `V_N` reaching its clamp, at `μ < ¼`) the φ range is split there, as
//! `n·l` falls monotonically in φ. In θ, each band gets Gauss–Legendre in
//! a variable that flattens `p_h`: for GGX `σ = ln w` with
//! `w = 1 − P = a cos²θ/(sin²θ + a cos²θ)` its complementary CDF (inverse
//! `cos²θ = w/(w + a(1 − w))`, glTF-IBL-Sampler's sampling map), where
//! `ln` resolves both the peak (`w ∈ [½, 1]`) and the long tail (`w ~ a`);
//! for Charlie, θ itself while `p_h ∝ sin^{k+1}θ cos θ` is mild
//! (`k + 2 ≤ 16`), else its CDF `s = sin θ = sin θ₂ · t^{1/(k+2)}` with
//! `t = τ³`, which removes the `t^{1/(k+2)}` endpoint singularity to
//! `O(τ² ln τ)`. The θ range is further cut wherever the φ-integral is not
//! analytic (see `theta_nodes`), and each piece graded so its ends are
//! smooth: the rule then converges geometrically (measured at μ = 0.2,
//! α = 1: 6·10⁻⁷ with 16 nodes, 3·10⁻¹¹ with 32). [`STANDARD_NODES`]
//! (20 per θ piece, 16 per φ range) is within 1.1·10⁻⁶ of a 128 × 128 rule
//! everywhere on the table (test `a_finer_rule_agrees_over_the_table`), and
//! within 1.1·10⁻⁴ of a 10⁶-sample stratified Monte-Carlo integration at
//! seven points, as far as that estimate resolves (its standard error;
//! at grazing, `N·V ≲ 0.06`, its heavy tail makes Monte Carlo the weaker
//! of the two). f16 storage (a step of 4.9·10⁻⁴ below 1) dominates either.
//!
//! **Table layout.** [`dfg_table`]`(size)`: `size²` texels `[A, B, C]`,
//! texel `(i, j)` at index `j·size + i`, column `i` ↦ `N·V = (i + ½)/size`,
//! row `j` ↦ perceptual roughness `r = (j + ½)/size` (texel centres, so a
//! texture sampled at `uv = (N·V, r)` with linear filtering and clamp to
//! edge reproduces each value at its centre — the Sample Viewer's
//! `texture(u_GGXLUT, vec2(NdotV, perceptualRoughness))`; Filament indexes
//! its LUT by the same perceptual roughness). Row 0 (`r` smallest) is the
//! first row in memory, which Vulkan and WebGPU put at `v = 0`.
//! Computed in parallel over rows (rayon), deterministic. Timing: run
//! `cargo run --release -p msenv-core --example dfg_time`.

use super::{check_alpha, quad::gauss_legendre_01, Alpha, LobeError, PerceptualRoughness};
use rayon::prelude::*;
use std::f64::consts::{FRAC_PI_4, PI};
use std::sync::OnceLock;

/// Height-correlated Smith visibility `V = G₂/(4 N·V N·L)` for GGX,
/// `α = r²` (Heitz 2014, height-correlated form; Filament's
/// `V_SmithGGXCorrelated`).
#[inline]
pub fn v_smith_ggx_correlated(n_dot_v: f64, n_dot_l: f64, alpha: f64) -> f64 {
    let a = alpha * alpha;
    v_smith_ggx_correlated_with(smith_root(n_dot_v, a), n_dot_v, n_dot_l, a)
}

/// `√(c²(1 − a) + a)`, `a = α²`: the root of `V` for one side (a caller
/// with one N·V for many N·L computes it once).
#[inline(always)]
pub fn smith_root(c: f64, a: f64) -> f64 {
    (c * c * (1.0 - a) + a).sqrt()
}

/// [`v_smith_ggx_correlated`] with the view side's root given
/// (`root_v = smith_root(n_dot_v, a)`), `a = α²`.
#[inline(always)]
pub fn v_smith_ggx_correlated_with(root_v: f64, n_dot_v: f64, n_dot_l: f64, a: f64) -> f64 {
    0.5 / (n_dot_l * root_v + n_dot_v * smith_root(n_dot_l, a))
}

/// Neubelt & Pettineo 2013 visibility for cloth, `1/(4(N·L + N·V − N·L N·V))`
/// clamped to [0, 1] as glTF-IBL-Sampler's `V_Ashikhmin` does (Filament's
/// `V_Neubelt` is the same function without the clamp at 1).
#[inline]
pub fn v_neubelt(n_dot_v: f64, n_dot_l: f64) -> f64 {
    (1.0 / (4.0 * (n_dot_l + n_dot_v - n_dot_l * n_dot_v))).clamp(0.0, 1.0)
}

/// Schlick's `F_c = (1 − V·H)⁵`.
#[inline]
fn fresnel_c(v_dot_h: f64) -> f64 {
    let m = (1.0 - v_dot_h).clamp(0.0, 1.0);
    let m2 = m * m;
    m2 * m2 * m
}

/// Which half-vector distribution the θ variable flattens.
#[derive(Clone, Copy)]
enum HalfVector {
    /// `a = α²`
    Ggx(f64),
    /// `k = 1/α`
    Charlie(f64),
}

/// A quadrature rule for the DFG integrals: Gauss–Legendre of `n_theta`
/// nodes per θ band and of `n_phi` nodes on a partial φ range, `n_phi`
/// midpoints on a full one.
pub struct DfgQuadrature {
    theta: (Vec<f64>, Vec<f64>),
    phi: (Vec<f64>, Vec<f64>),
    cos_mid: Vec<f64>,
}

/// One half-vector node: `cos θ`, `sin θ`, its weight in `P`, and whether
/// its φ range is partial.
struct ThetaNode {
    c: f64,
    s: f64,
    w: f64,
    partial: bool,
}

/// Nodes per θ piece and per φ range of the standard rule.
pub const STANDARD_NODES: (usize, usize) = (20, 16);

impl DfgQuadrature {
    pub fn new(n_theta: usize, n_phi: usize) -> Self {
        let cos_mid = (0..n_phi).map(|j| (PI * (j as f64 + 0.5) / n_phi as f64).cos()).collect();
        Self { theta: gauss_legendre_01(n_theta), phi: gauss_legendre_01(n_phi), cos_mid }
    }

    /// The rule the table uses, [`STANDARD_NODES`].
    pub fn standard() -> &'static Self {
        static Q: OnceLock<DfgQuadrature> = OnceLock::new();
        Q.get_or_init(|| DfgQuadrature::new(STANDARD_NODES.0, STANDARD_NODES.1))
    }

    /// θ nodes for `μ` and a distribution (see the module comment for the
    /// variables). The θ range [0, θ₂] is cut at θ₁ and wherever the kink
    /// curve `n·l = kink_nl` meets φ = 0 (`n·l = cos(2θ − θ_v)`) or φ = π
    /// (`cos(2θ + θ_v)`): every point where the φ-integral `G(θ)` is not
    /// analytic (there it behaves like `|θ − θ*|^{3/2}`). Each piece gets
    /// Gauss–Legendre in the smoothstep-graded variable `y = x²(3 − 2x)`,
    /// which turns those `3/2` powers into cubes at the piece's ends.
    fn theta_nodes(&self, mu: f64, hv: HalfVector, kink_nl: Option<f64>, out: &mut Vec<ThetaNode>) {
        out.clear();
        let sv = (1.0 - mu * mu).max(0.0).sqrt();
        let theta_v = sv.atan2(mu);
        let (t1, t2) = (FRAC_PI_4 - 0.5 * theta_v, FRAC_PI_4 + 0.5 * theta_v);
        let mut cuts = vec![0.0, t1, t2];
        if let Some(nk) = kink_nl {
            let g = nk.clamp(-1.0, 1.0).acos();
            cuts.extend([(theta_v - g) / 2.0, (theta_v + g) / 2.0, (g - theta_v) / 2.0].into_iter().filter(|t| *t > 0.0 && *t < t2));
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|b, a| *b - *a < 1e-13);

        // The variable v(θ), and at v: (cos θ, sin θ, dP/dv).
        enum Var {
            LnW(f64),
            Theta(f64),
            Tau { k: f64, s2: f64, c2: f64, u2: f64 },
        }
        let var = match hv {
            HalfVector::Ggx(a) => Var::LnW(a),
            HalfVector::Charlie(k) if k + 2.0 <= 16.0 => Var::Theta(k),
            HalfVector::Charlie(k) => {
                let (s2, c2) = t2.sin_cos();
                let u2 = ((k + 2.0) * s2.ln()).exp();
                if u2 == 0.0 {
                    return; // the integral underflows: C = 0
                }
                Var::Tau { k, s2, c2, u2 }
            }
        };
        let v_of = |t: f64| match var {
            // w = a c²/(s² + a c²) = 1 − P
            Var::LnW(a) => {
                let (s, c) = t.sin_cos();
                (a * c * c / (s * s + a * c * c)).ln()
            }
            Var::Theta(_) => t,
            // P = s^{k+2} = u₂ τ³
            Var::Tau { k, s2, .. } => ((k + 2.0) / 3.0 * (t.sin() / s2).ln()).exp(),
        };
        let at = |v: f64| -> (f64, f64, f64) {
            match var {
                Var::LnW(a) => {
                    let w = v.exp();
                    let one_minus_w = -v.exp_m1();
                    let den = w + a * one_minus_w;
                    ((w / den).sqrt(), (a * one_minus_w / den).sqrt(), w)
                }
                Var::Theta(k) => {
                    let (s, c) = v.sin_cos();
                    (c, s, (k + 2.0) * s.powf(k + 1.0) * c)
                }
                Var::Tau { k, s2, c2, u2 } => {
                    // s = s₂ f, f = τ^{3/(k+2)}; 1 − s² = c₂² + s₂²(1 − f²).
                    let lnf = 3.0 / (k + 2.0) * v.ln();
                    let s = s2 * lnf.exp();
                    let c = (c2 * c2 - s2 * s2 * (2.0 * lnf).exp_m1()).sqrt();
                    (c, s, 3.0 * u2 * v * v)
                }
            }
        };
        let (xs, ws) = (&self.theta.0, &self.theta.1);
        for piece in cuts.windows(2) {
            let (lo, hi) = (piece[0], piece[1]);
            let partial = lo >= t1 - 1e-13;
            let (va, vb) = (v_of(lo), v_of(hi));
            let (v0, v1) = if va <= vb { (va, vb) } else { (vb, va) };
            if v0.is_nan() || v1 <= v0 {
                continue;
            }
            for (x, wt) in xs.iter().zip(ws) {
                let y = x * x * (3.0 - 2.0 * x);
                let dy = 6.0 * x * (1.0 - x);
                let (c, s, dp) = at(v0 + (v1 - v0) * y);
                out.push(ThetaNode { c, s, w: dp * (v1 - v0) * dy * wt, partial });
            }
        }
    }

    /// `∫ p_h g dω_h` for `K` integrands at once; `g` gets
    /// `(n·l, v·h, n·h)` of a node with `n·l > 0`. `kink_nl`: an `n·l` at
    /// which `g` has a kink (Charlie's clamped `V_N`); each φ range is split
    /// there (`n·l` falls monotonically with φ), so no rule straddles it.
    fn integrate<const K: usize>(
        &self,
        mu: f64,
        hv: HalfVector,
        nodes: &mut Vec<ThetaNode>,
        kink_nl: Option<f64>,
        g: impl Fn(f64, f64, f64) -> [f64; K],
    ) -> [f64; K] {
        self.theta_nodes(mu, hv, kink_nl, nodes);
        let sv = (1.0 - mu * mu).max(0.0).sqrt();
        let mut acc = [0.0; K];
        let mut add = |c: f64, s: f64, cos_phi: f64, w: f64| {
            let vh = sv * s * cos_phi + mu * c;
            let nl = 2.0 * vh * c - mu;
            if nl > 0.0 && c > 0.0 {
                let v = g(nl, vh, c);
                for i in 0..K {
                    acc[i] += w * v[i];
                }
            }
        };
        let (px, pw) = (&self.phi.0, &self.phi.1);
        for n in nodes.iter() {
            if n.w == 0.0 {
                continue;
            }
            // n·l = 2 c s sin θ_v cos φ + μ (2c² − 1): φ range [0, φ_end].
            let phi_end = if n.partial {
                // κ = −cot θ_v cot 2θ = μ (s² − c²)/(2 s c sin θ_v)
                let kappa = mu * (n.s * n.s - n.c * n.c) / (2.0 * n.s * n.c * sv);
                if kappa >= 1.0 {
                    continue;
                }
                kappa.max(-1.0).acos()
            } else {
                PI
            };
            let split = kink_nl.and_then(|nk| {
                let cos_k = (nk - mu * (2.0 * n.c * n.c - 1.0)) / (2.0 * n.c * n.s * sv);
                (cos_k < 1.0 && cos_k > phi_end.cos()).then(|| cos_k.acos())
            });
            match split {
                Some(phi_k) => {
                    for (lo, hi) in [(0.0, phi_k), (phi_k, phi_end)] {
                        for (x, wt) in px.iter().zip(pw) {
                            add(n.c, n.s, (lo + (hi - lo) * x).cos(), n.w * (hi - lo) / PI * wt);
                        }
                    }
                }
                None if !n.partial => {
                    // (1/π) ∫_0^π g dφ of a smooth periodic g: the midpoint mean.
                    let w = n.w / self.cos_mid.len() as f64;
                    for &cp in &self.cos_mid {
                        add(n.c, n.s, cp, w);
                    }
                }
                None => {
                    for (x, wt) in px.iter().zip(pw) {
                        add(n.c, n.s, (phi_end * x).cos(), n.w * phi_end / PI * wt);
                    }
                }
            }
        }
        acc
    }

    /// `(A, B)` for GGX at `N·V = μ` and `α` (both validated by the callers).
    fn ggx(&self, mu: f64, alpha: f64, nodes: &mut Vec<ThetaNode>) -> (f64, f64) {
        let a = alpha * alpha;
        let gv_mu = (mu * mu * (1.0 - a) + a).sqrt();
        let [sa, sb] = self.integrate(mu, HalfVector::Ggx(a), nodes, None, |nl, vh, nh| {
            let v = 0.5 / (nl * gv_mu + mu * (nl * nl * (1.0 - a) + a).sqrt());
            let g = 4.0 * v * nl * vh / nh;
            let fc = fresnel_c(vh);
            [(1.0 - fc) * g, fc * g]
        });
        (sa, sb)
    }

    /// `C` for Charlie at `N·V = μ` and `α`.
    fn charlie(&self, mu: f64, alpha: f64, nodes: &mut Vec<ThetaNode>) -> f64 {
        // V_N reaches its clamp 1 where n·l + μ − n·l μ = ¼.
        let kink = (mu < 0.25).then(|| (0.25 - mu) / (1.0 - mu));
        let [c] = self.integrate(mu, HalfVector::Charlie(1.0 / alpha), nodes, kink, |nl, vh, nh| {
            [4.0 * v_neubelt(mu, nl) * nl * vh / nh]
        });
        c
    }

    /// `(A, B)` of the GGX split sum with this rule.
    pub fn ggx_dfg(&self, n_dot_v: f64, alpha: Alpha) -> Result<(f64, f64), LobeError> {
        let mu = check_cos(n_dot_v)?;
        Ok(self.ggx(mu, check_alpha(alpha)?, &mut Vec::new()))
    }

    /// Charlie's DG term `C` with this rule.
    pub fn charlie_dg(&self, n_dot_v: f64, alpha: Alpha) -> Result<f64, LobeError> {
        let mu = check_cos(n_dot_v)?;
        Ok(self.charlie(mu, check_alpha(alpha)?, &mut Vec::new()))
    }
}

fn check_cos(c: f64) -> Result<f64, LobeError> {
    if c.is_finite() && c > 0.0 && c <= 1.0 { Ok(c) } else { Err(LobeError::CosineOutOfRange(c)) }
}

/// `(A, B)`: `∫ f_r (n·l) dl = F0·A + B` for GGX with height-correlated
/// Smith visibility, at `N·V` and `α` (standard rule).
pub fn ggx_dfg(n_dot_v: f64, alpha: Alpha) -> Result<(f64, f64), LobeError> {
    DfgQuadrature::standard().ggx_dfg(n_dot_v, alpha)
}

/// `C = ∫ D_Charlie V_N (n·l) dl` at `N·V` and `α` (standard rule).
pub fn charlie_dg(n_dot_v: f64, alpha: Alpha) -> Result<f64, LobeError> {
    DfgQuadrature::standard().charlie_dg(n_dot_v, alpha)
}

/// `(N·V, r)` at the centre of texel `(i, j)` of a `size²` table.
pub fn texel_coords(i: usize, j: usize, size: usize) -> (f64, PerceptualRoughness) {
    ((i as f64 + 0.5) / size as f64, PerceptualRoughness((j as f64 + 0.5) / size as f64))
}

/// The `size × size` table `[A, B, C]` (layout in the module comment), the
/// channel order of glTF-IBL-Sampler's LUT.
pub fn dfg_table(size: usize) -> Vec<[f32; 3]> {
    let q = DfgQuadrature::standard();
    (0..size)
        .into_par_iter()
        .flat_map_iter(|j| {
            let mut nodes = Vec::with_capacity(64);
            let alpha = texel_coords(0, j, size).1.alpha().0;
            (0..size)
                .map(|i| {
                    let mu = texel_coords(i, j, size).0;
                    let (a, b) = q.ggx(mu, alpha, &mut nodes);
                    let c = q.charlie(mu, alpha, &mut nodes);
                    [a as f32, b as f32, c as f32]
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Filament's multiple-scattering pair `(DFG₁, DFG₂) = (B, A + B)` of a
/// texel `[A, B, C]`: shaded as `(1 − F0)·DFG₁ + F0·DFG₂ = F0·A + B`.
pub fn filament_multiscatter(texel: [f32; 3]) -> [f32; 2] {
    [texel[1], texel[0] + texel[1]]
}

/// Filament's energy compensation for the specular lobe,
/// `1 + F0 (1/(A + B) − 1)` (Filament.md, "Energy loss in specular
/// reflectance"): the single-scattering lobe times this has albedo
/// `≈ F0·(A + B) · (1 + F0(1/(A+B) − 1))`, 1 at `F0 = 1`.
pub fn energy_compensation(f0: f64, texel: [f32; 3]) -> f64 {
    let e = (texel[0] + texel[1]) as f64;
    1.0 + f0 * (1.0 / e - 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::microfacet::charlie::{self, d_charlie};
    use crate::microfacet::ggx::d_ggx;
    use crate::microfacet::testutil::simpson;
    use crate::rng::SplitMix64;
    use glam::DVec3;

    fn alpha_of(r: f64) -> Alpha {
        PerceptualRoughness(r).alpha()
    }

    /// An independent estimate: half vectors from the pdf of `D` (GGX or
    /// Charlie, by their inverse CDFs) on a jittered `m × m` grid of the
    /// unit square, full vector algebra, `f (n·l)/p_l` with
    /// `p_l = D (n·h)/(4 v·h)` evaluated explicitly. `reps` independent
    /// replicates; returns (mean, standard error from the replicates) per
    /// integrand `[A, B, C]`.
    fn monte_carlo(mu: f64, r: f64, charlie_lobe: bool, m: usize, reps: usize, seed: u64) -> ([f64; 3], [f64; 3]) {
        let alpha = r * r;
        let n = DVec3::Z;
        let v = DVec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
        let mut rng = SplitMix64(seed);
        let mut means = Vec::new();
        for _ in 0..reps {
            let mut sum = [0.0; 3];
            for iy in 0..m {
                for ix in 0..m {
                    let x1 = (ix as f64 + rng.next_f64()) / m as f64;
                    let x2 = (iy as f64 + rng.next_f64()) / m as f64;
                    let (c, s) = if charlie_lobe {
                        let s = x1.powf(alpha / (2.0 * alpha + 1.0));
                        ((1.0 - s * s).sqrt(), s)
                    } else {
                        let a = alpha * alpha;
                        let c2 = (1.0 - x1) / (1.0 + (a - 1.0) * x1);
                        (c2.sqrt(), (1.0 - c2).max(0.0).sqrt())
                    };
                    let phi = 2.0 * PI * x2;
                    let h = DVec3::new(s * phi.cos(), s * phi.sin(), c);
                    let l = 2.0 * v.dot(h) * h - v;
                    let (nl, vh, nh) = (n.dot(l), v.dot(h), n.dot(h));
                    if nl > 0.0 && vh > 0.0 {
                        let d = if charlie_lobe { d_charlie(nh, alpha) } else { d_ggx(nh, alpha) };
                        let pdf_l = d * nh / (4.0 * vh);
                        if charlie_lobe {
                            sum[2] += d * v_neubelt(mu, nl) * nl / pdf_l;
                        } else {
                            let f = d * v_smith_ggx_correlated(mu, nl, alpha);
                            let fc = (1.0 - vh).powi(5);
                            sum[0] += f * (1.0 - fc) * nl / pdf_l;
                            sum[1] += f * fc * nl / pdf_l;
                        }
                    }
                }
            }
            means.push(sum.map(|s| s / (m * m) as f64));
        }
        let k = reps as f64;
        let mean = [0, 1, 2].map(|i| means.iter().map(|m| m[i]).sum::<f64>() / k);
        let se = [0, 1, 2].map(|i| {
            let var = means.iter().map(|m| (m[i] - mean[i]).powi(2)).sum::<f64>() / (k - 1.0);
            (var / k).sqrt()
        });
        (mean, se)
    }

    #[test]
    fn matches_a_million_sample_monte_carlo() {
        let mut worst = 0.0f64;
        for (k, &(mu, r)) in [(0.9, 0.3), (0.5, 0.5), (0.1, 0.1), (0.05, 0.8), (0.7, 1.0), (0.25, 0.05), (0.15, 0.4)]
            .iter()
            .enumerate()
        {
            let (a, b) = ggx_dfg(mu, alpha_of(r)).unwrap();
            let c = charlie_dg(mu, alpha_of(r)).unwrap();
            // 10 replicates of a 316² jittered grid: 998 560 samples each.
            let (m1, se1) = monte_carlo(mu, r, false, 316, 10, 100 + k as u64);
            let (m2, se2) = monte_carlo(mu, r, true, 316, 10, 200 + k as u64);
            for (got, want, se, name) in [(a, m1[0], se1[0], "A"), (b, m1[1], se1[1], "B"), (c, m2[2], se2[2], "C")] {
                let diff = (got - want).abs();
                eprintln!("  {name}(μ={mu}, r={r}): quadrature {got:.6}, Monte Carlo {want:.6} ± {se:.1e}");
                worst = worst.max(diff);
                assert!(diff < 1e-3, "{name}(μ={mu}, r={r}) = {got}, Monte Carlo {want} ± {se}");
                assert!(diff < 5.0 * se + 1e-5, "{name}(μ={mu}, r={r}) = {got}, Monte Carlo {want} ± {se}: beyond 5σ");
            }
        }
        eprintln!("DFG vs 10⁶-sample stratified Monte Carlo: worst |Δ| = {worst:.2e}");
    }

    #[test]
    fn a_finer_rule_agrees_over_the_table() {
        // The standard rule against a 128 × 128 one, on a 16 × 16 grid of
        // texel centres plus the corners and edges of a 128² table.
        let fine = DfgQuadrature::new(128, 128);
        let std = DfgQuadrature::standard();
        let mut pts: Vec<(f64, f64)> = Vec::new();
        for j in 0..16 {
            for i in 0..16 {
                pts.push(((i as f64 + 0.5) / 16.0, (j as f64 + 0.5) / 16.0));
            }
        }
        let e = 0.5 / 128.0;
        pts.extend([(e, e), (e, 1.0 - e), (1.0 - e, e), (1.0 - e, 1.0 - e), (1.0, e), (e, 0.5)]);
        let mut worst = [0.0f64; 3];
        for (mu, r) in pts {
            let al = alpha_of(r);
            let (a0, b0) = std.ggx_dfg(mu, al).unwrap();
            let (a1, b1) = fine.ggx_dfg(mu, al).unwrap();
            let (c0, c1) = (std.charlie_dg(mu, al).unwrap(), fine.charlie_dg(mu, al).unwrap());
            for (k, d) in [(a0 - a1).abs(), (b0 - b1).abs(), (c0 - c1).abs()].into_iter().enumerate() {
                worst[k] = worst[k].max(d);
                assert!(d < 5e-6, "channel {k} at μ={mu}, r={r}: {d:.2e}");
            }
        }
        eprintln!("DFG standard vs 128 × 128 rule: worst |Δ| A {:.1e} B {:.1e} C {:.1e}", worst[0], worst[1], worst[2]);
    }

    #[test]
    fn alpha_one_closed_form() {
        // A + B = 1 − μ ln((1 + μ)/μ) at α = 1.
        for mu in [1.0, 0.8, 0.5, 0.2, 0.05, 1.0 / 256.0] {
            let (a, b) = ggx_dfg(mu, Alpha(1.0)).unwrap();
            let want = 1.0 - mu * ((1.0 + mu) / mu).ln();
            assert!((a + b - want).abs() < 1e-6, "μ={mu}: {} vs {want}", a + b);
        }
        let (a, b) = ggx_dfg(1.0, Alpha(1.0)).unwrap();
        assert!((a + b - (1.0 - 2f64.ln())).abs() < 1e-9);
    }

    #[test]
    fn normal_incidence_against_one_dimensional_integrals() {
        // At μ = 1 every term is a function of t = n·l: v·h = n·h = √((1+t)/2),
        // V = 0.5/(t + √(t²(1−a) + a)), dl = 2π dt. Simpson in σ = ln τ as
        // in ggx.rs straightens the peak.
        for alpha in [0.01, 0.09, 0.25, 0.64, 1.0] {
            let a: f64 = alpha * alpha;
            let f = |t: f64, fres: bool| {
                let c = ((1.0 + t) / 2.0).sqrt();
                let v = 0.5 / (t + (t * t * (1.0 - a) + a).sqrt());
                let fc = (1.0 - c).powi(5);
                2.0 * PI * d_ggx(c, alpha) * v * t * if fres { fc } else { 1.0 - fc }
            };
            let tau = |t: f64| 0.5 * ((1.0 - t) + a * (1.0 + t));
            let integral = |fres: bool| {
                if a == 1.0 {
                    return simpson(|t| f(t, fres), 0.0, 1.0, 100_000);
                }
                let g = |sg: f64| {
                    let tt = sg.exp();
                    let t = ((1.0 + a) - 2.0 * tt) / (1.0 - a);
                    f(t, fres) * 2.0 * tt / (1.0 - a)
                };
                simpson(g, tau(1.0).ln(), tau(0.0).ln(), 200_000)
            };
            let (a_ref, b_ref) = (integral(false), integral(true));
            let (ga, gb) = ggx_dfg(1.0, Alpha(alpha)).unwrap();
            assert!((ga - a_ref).abs() < 1e-6 && (gb - b_ref).abs() < 1e-6, "α={alpha}: ({ga}, {gb}) vs ({a_ref}, {b_ref})");
            // Charlie at μ = 1: C = N/4.
            let c = charlie_dg(1.0, Alpha(alpha)).unwrap();
            let want = charlie::normalization(Alpha(alpha)).unwrap() / 4.0;
            assert!((c - want).abs() < 1e-7 + 1e-6 * want, "α={alpha}: C={c} vs {want}");
        }
    }

    #[test]
    fn smooth_limit_is_fresnel_at_normal_and_a_full_furnace() {
        // r → 0: A + B → 1 (no multiple-scattering loss), B → (1 − μ)⁵.
        for mu in [1.0, 0.7, 0.3, 0.1] {
            let (a, b) = ggx_dfg(mu, alpha_of(0.02)).unwrap();
            assert!((a + b - 1.0).abs() < 2e-4, "μ={mu}: A+B = {}", a + b);
            assert!((b - (1.0f64 - mu).powi(5)).abs() < 2e-4, "μ={mu}: B = {b}");
        }
        let (a, b) = ggx_dfg(1.0, alpha_of(1e-3)).unwrap();
        assert!(a + b > 1.0 - 1e-9 && a + b <= 1.0 + 1e-9 && b < 1e-12, "{a} {b}");
    }

    #[test]
    fn gltf_ibl_sampler_charlie_estimator_differs() {
        // What glTF-IBL-Sampler's Charlie LUT loop converges to, as read
        // (see the module comment): h ~ D_{r²}(h)(n·h), weight
        // 8π D_r(h) V_N (n·l)(v·h). Printed beside msenv's C.
        let q = DfgQuadrature::standard();
        let mut nodes = Vec::new();
        for (mu, r) in [(0.9, 0.3), (0.5, 0.5), (0.2, 0.8), (0.5, 1.0)] {
            let c = charlie_dg(mu, alpha_of(r)).unwrap();
            let kink = (mu < 0.25).then(|| (0.25 - mu) / (1.0 - mu));
            let [theirs] = q.integrate(mu, HalfVector::Charlie(1.0 / (r * r)), &mut nodes, kink, |nl, vh, nh| {
                [8.0 * PI * d_charlie(nh, r) * v_neubelt(mu, nl) * nl * vh]
            });
            eprintln!("  Charlie DG at N·V={mu}, r={r}: msenv C = {c:.4}, glTF-IBL-Sampler's estimator → {theirs:.4}");
            assert!((theirs - c).abs() > 0.1 * c, "N·V={mu}, r={r}: {theirs} vs {c}");
        }
    }

    #[test]
    fn table_layout_and_helpers() {
        let size = 8;
        let t = dfg_table(size);
        assert_eq!(t.len(), size * size);
        for j in 0..size {
            for i in 0..size {
                let (mu, r) = texel_coords(i, j, size);
                let (a, b) = ggx_dfg(mu, r.alpha()).unwrap();
                let c = charlie_dg(mu, r.alpha()).unwrap();
                assert_eq!(t[j * size + i], [a as f32, b as f32, c as f32]);
                let x = t[j * size + i];
                assert!(x.iter().all(|v| v.is_finite() && *v >= 0.0) && x[0] + x[1] <= 1.0 + 1e-6);
            }
        }
        // Single-scattering energy falls with roughness at fixed N·V.
        assert!(t[size - 1][0] + t[size - 1][1] > t[(size - 1) * size + size - 1][0] + t[(size - 1) * size + size - 1][1]);
        let x = t[3 * size + 5];
        let [d1, d2] = filament_multiscatter(x);
        let f0 = 0.3f32;
        assert!(((1.0 - f0) * d1 + f0 * d2 - (f0 * x[0] + x[1])).abs() < 1e-6);
        assert!((energy_compensation(1.0, x) * (d2 as f64) - 1.0).abs() < 1e-6);
        assert_eq!(energy_compensation(0.0, x), 1.0);
        assert!(ggx_dfg(0.0, Alpha(0.5)).is_err() && charlie_dg(0.5, Alpha(0.0)).is_err());
    }
}

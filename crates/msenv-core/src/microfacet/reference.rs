//! The truth the split sum approximates: GGX specular reflection of an
//! environment, integrated over every texel in f64, beside the split sum
//! evaluated with exact parts (issue 12, "the references").
//!
//! For a surface point with normal `N`, view direction `V` (towards the
//! viewer), perceptual roughness `r` (`α = r²`) and Schlick F0:
//!
//! ```text
//! full       L_s = Σⱼ Lⱼ ΔΩⱼ D(h) V(N·V, N·ωⱼ) F(V·h) max(0, N·ωⱼ),   h = (V + ωⱼ)/|V + ωⱼ|
//! split sum  L_s ≈ P(R, r) · (F0·A(N·V, r) + B(N·V, r)),               R = 2(N·V)N − V
//! ```
//!
//! with `D`, `V` (height-correlated Smith) and `F = F0 + (1 − F0)(1 − V·h)⁵`
//! as `dfg` defines them, `P` the exact prefilter integral
//! (`ExactReference::eval_kernel` with the GGX kernel) and `A`, `B` the DFG
//! integrals (`dfg::ggx_dfg`). Nothing is truncated: every texel above the
//! surface's horizon counts. For a constant environment both equal
//! `L·(F0·A + B)` — the split sum is exact there, by construction of `A`
//! and `B` — which the tests check against the discrete sum.

use super::dfg::{ggx_dfg, smith_root, v_smith_ggx_correlated_with};
use super::ggx::d_ggx_sq;
use super::{Alpha, LobeError, PerceptualRoughness};
use crate::env::Environment;
use glam::DVec3;

/// Every texel of an environment as (direction, `L·ΔΩ`), for the full
/// microfacet integral.
pub struct MicrofacetReference {
    texels: Vec<(DVec3, [f64; 3])>,
}

impl MicrofacetReference {
    pub fn new(env: &Environment) -> Self {
        let mut texels = Vec::with_capacity(env.texel_count());
        env.for_each_texel(|w, da, l| texels.push((w, l.map(|v| v as f64 * da))));
        Self { texels }
    }

    /// The full GGX specular radiance `Σⱼ Lⱼ ΔΩⱼ D V F (N·ωⱼ)⁺` (see the
    /// module notes). `n`, `v` need not be unit; `v` must be above the
    /// surface (`N·V > 0`).
    pub fn ggx_specular(&self, n: DVec3, v: DVec3, r: PerceptualRoughness, f0: [f64; 3]) -> Result<[f64; 3], LobeError> {
        ggx_specular_sum(n.normalize(), v.normalize(), r, f0, self.texels.iter().copied())
    }
}

/// `Σⱼ Lⱼ ΔΩⱼ D V F (N·ωⱼ)⁺` over `texels` (direction, `L·ΔΩ`), the sum
/// `MicrofacetReference` runs over every texel (`render::brute::Reference`
/// runs the same terms, [`GgxView::term`], lane by lane over the runs above
/// the surface, for lobes the texels resolve; a narrower lobe's near field
/// it integrates over the bilinear reconstruction instead, `near_field`:
/// this plain texel sum is the independent check of the wide case only).
/// `n`, `v` unit, `N·V` in (0, 1].
pub fn ggx_specular_sum(n: DVec3, v: DVec3, r: PerceptualRoughness, f0: [f64; 3], texels: impl IntoIterator<Item = (DVec3, [f64; 3])>) -> Result<[f64; 3], LobeError> {
    let g = GgxView::new(n, v, r)?;
    let (mut a, mut b) = ([0.0f64; 3], [0.0f64; 3]);
    for (w, l) in texels {
        let (dv, fc) = g.term(n.dot(w), v.dot(w));
        for c in 0..3 {
            a[c] += l[c] * dv * (1.0 - fc);
            b[c] += l[c] * dv * fc;
        }
    }
    Ok(GgxView::combine(a, b, f0))
}

/// One view of the full GGX integral: what is constant over its texels.
#[derive(Clone, Copy, Debug)]
pub struct GgxView {
    /// `N·V`, in (0, 1].
    pub nv: f64,
    /// `a = α²`.
    pub a: f64,
    /// `smith_root(N·V, a)`.
    pub root_v: f64,
}

impl GgxView {
    /// `n`, `v` unit, `v` above the surface (`N·V > 0`).
    pub fn new(n: DVec3, v: DVec3, r: PerceptualRoughness) -> Result<Self, LobeError> {
        let alpha = super::check_alpha(r.alpha())?;
        let nv = n.dot(v);
        if !(nv > 0.0 && nv <= 1.0 + 1e-12) {
            return Err(LobeError::CosineOutOfRange(nv));
        }
        let nv = nv.min(1.0);
        let a = alpha * alpha;
        Ok(Self { nv, a, root_v: smith_root(nv, a) })
    }

    /// One source direction's term, from `N·ω` and `V·ω`: `(D·V·(N·ω),
    /// (1 − V·h)⁵)`, so the texel adds `L ΔΩ · dv · (F0 (1 − fc) + fc)` —
    /// Schlick's `F0 + (1 − F0) fc`; dv = 0 below the surface (`N·ω ≤ 0`)
    /// or where `ω = −V` (no half vector). With `h = (V + ω)/|V + ω|`:
    /// `(N·h)² = (N·V + N·ω)²/(2(1 + V·ω))` and `V·h = √((1 + V·ω)/2)`, so h
    /// is never formed. Branch-free: it vectorises in the reference's lanes.
    #[inline(always)]
    pub fn term(&self, nl: f64, vw: f64) -> (f64, f64) {
        let one_vw = 1.0 + vw;
        let ok = nl > 0.0 && one_vw > 1e-300;
        let one_vw = if ok { one_vw } else { 1.0 };
        let nl_ok = if ok { nl } else { 1.0 };
        let s = self.nv + nl_ok;
        let nh2 = (s * s / (2.0 * one_vw)).min(1.0);
        let dv = d_ggx_sq(nh2, self.a) * v_smith_ggx_correlated_with(self.root_v, self.nv, nl_ok, self.a) * nl_ok;
        let vh = (0.5 * one_vw).sqrt().min(1.0);
        let t = 1.0 - vh;
        let t2 = t * t;
        (if ok { dv } else { 0.0 }, t2 * t2 * t)
    }

    /// `F0·A + B` per channel from `A = Σ L dv (1 − fc)`, `B = Σ L dv fc`.
    pub fn combine(a: [f64; 3], b: [f64; 3], f0: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|c| f0[c] * a[c] + b[c])
    }
}

/// The split sum with exact parts: `P · (F0·A + B)`, `P` the exact
/// prefilter value at `R` (from `ExactReference::eval_kernel`), `A`, `B` at
/// `(N·V, r)`.
pub fn split_sum(prefiltered: [f64; 3], n_dot_v: f64, r: PerceptualRoughness, f0: [f64; 3]) -> Result<[f64; 3], LobeError> {
    let (a, b) = ggx_dfg(n_dot_v, Alpha(r.alpha().0))?;
    Ok([0, 1, 2].map(|c| prefiltered[c] * (f0[c] * a + b)))
}

/// `R = 2(N·V)N − V` for unit `n`, `v`.
pub fn reflect(n: DVec3, v: DVec3) -> DVec3 {
    2.0 * n.dot(v) * n - v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::Kernel;
    use crate::image::Image;
    use crate::reference::ExactReference;
    use crate::rng::SplitMix64;

    fn view_at(n: DVec3, mu: f64, rng: &mut SplitMix64) -> DVec3 {
        let (t, b) = crate::dir::orthonormal_basis(n);
        let phi = 2.0 * std::f64::consts::PI * rng.next_f64();
        let s = (1.0 - mu * mu).max(0.0).sqrt();
        mu * n + s * (phi.cos() * t + phi.sin() * b)
    }

    /// White furnace: under a constant environment the full integral is
    /// `L (F0·A + B)` — the DFG table's own definition — and so is the split
    /// sum (P = L). Checked against the discrete sum over 1024×512 texels.
    #[test]
    fn constant_environment_gives_the_dfg_albedo() {
        let env = Environment::LatLong(Image::filled(1024, 512, [1.0, 1.0, 1.0]));
        let m = MicrofacetReference::new(&env);
        let ex = ExactReference::new(&env);
        let mut rng = SplitMix64(4);
        for &rough in &[0.3, 0.6, 1.0] {
            let r = PerceptualRoughness(rough);
            for &mu in &[0.2, 0.5, 0.9] {
                for f0 in [[1.0; 3], [0.04; 3]] {
                    let n = rng.unit_vector();
                    let v = view_at(n, mu, &mut rng);
                    let full = m.ggx_specular(n, v, r, f0).unwrap()[0];
                    let (a, b) = ggx_dfg(mu, r.alpha()).unwrap();
                    let want = f0[0] * a + b;
                    assert!((full - want).abs() <= 3e-3 * want, "r={rough} μ={mu} F0={}: {full} vs {want}", f0[0]);
                    let p = ex.eval_kernel(reflect(n, v), &Kernel::ggx(r.alpha()).unwrap());
                    let ss = split_sum(p, mu, r, f0).unwrap()[0];
                    assert!((ss - want).abs() <= 3e-3 * want, "split sum r={rough} μ={mu}: {ss} vs {want}");
                }
            }
        }
    }

    /// One bright texel: the full integral is that texel's `L ΔΩ D V F (N·ω)`
    /// written out independently here.
    #[test]
    fn single_texel_is_the_brdf_times_the_cosine() {
        let (w, h) = (64, 32);
        let mut im = Image::filled(w, h, [0.0; 3]);
        let (tx, ty) = (40, 12);
        im.data[ty * w + tx] = [7.0, 7.0, 7.0];
        let omega = crate::dir::latlong_texel_dir(tx, ty, w, h);
        let da = crate::dir::latlong_texel_solid_angle(ty, w, h);
        let env = Environment::LatLong(im);
        let m = MicrofacetReference::new(&env);
        let n = (omega + DVec3::new(0.2, 0.3, -0.1)).normalize();
        let v = (2.0 * n.dot(omega) * n - omega + DVec3::new(0.05, -0.02, 0.1)).normalize();
        let r = PerceptualRoughness(0.5);
        let a = 0.25f64;
        let hh = (v + omega).normalize();
        let (nh, nl, nv, vh) = (n.dot(hh), n.dot(omega), n.dot(v), v.dot(hh));
        let d = a * a / (std::f64::consts::PI * (nh * nh * (a * a - 1.0) + 1.0).powi(2));
        let vis = 0.5 / (nl * (nv * nv * (1.0 - a * a) + a * a).sqrt() + nv * (nl * nl * (1.0 - a * a) + a * a).sqrt());
        let f = 0.5 + 0.5 * (1.0 - vh).powi(5);
        let want = 7.0 * da * d * vis * f * nl;
        let got = m.ggx_specular(n, v, r, [0.5; 3]).unwrap()[1];
        assert!((got - want).abs() <= 1e-12 * want, "{got} vs {want}");
        assert!(m.ggx_specular(n, -n, r, [0.5; 3]).is_err(), "a view below the surface is an error");
    }
}

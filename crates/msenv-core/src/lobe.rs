//! The normalised Phong lobe `(s+1)/(2π) · max(0, d·ω)^s`: its truncation
//! bound, its width, and a fast, accurate evaluation of `x^s`.

use std::f64::consts::PI;

/// The lobe's normalisation: `∫_{d·ω>0} (s+1)/(2π) (d·ω)^s dω = 1`.
#[inline]
pub fn normalization(s: f64) -> f64 {
    (s + 1.0) / (2.0 * PI)
}

/// The lobe's Legendre coefficients `K_l = 2π ∫₋₁¹ K(x) P_l(x) dx` of
/// `K(x) = (s+1)/(2π) · max(0, x)^s`, for l = 0 … `l_max` — what the
/// spherical-harmonic convolution (`filter::harmonics`) multiplies degree l
/// by.
///
/// Derivation. `K_l = (s+1) a_l` with `a_l = ∫₀¹ xˢ P_l(x) dx`. For
/// `s > −1` (Gradshteyn & Ryzhik 7.126.2)
/// `a_l = √π Γ(s+1) / (2^(s+1) Γ(1 + (s−l)/2) Γ((s+l+3)/2))`, so
/// `a_{l+2}/a_l = (s − l)/(s + l + 3)` (Γ(z+1) = zΓ(z) on both factors),
/// with `a₀ = 1/(s+1)` and `a₁ = 1/(s+2)` directly. Hence `K₀ = 1` (the
/// white furnace), `K₁ = (s+1)/(s+2)`, and the recurrence; for integer s,
/// `K_l = 0` for every `l > s` with `l − s` even. The coefficients fall as
/// `exp(−l²/(2s))` for `l ≪ s` (the Gaussian near the peak) and as
/// `l^−(s+3/2)` beyond (the clip at the horizon, where `K` has s − 1
/// continuous derivatives): broad lobes need degrees past their width.
pub fn legendre_coefficients(s: f64, l_max: usize) -> Vec<f64> {
    let mut a = vec![0.0; l_max + 1];
    a[0] = 1.0 / (s + 1.0);
    if l_max >= 1 {
        a[1] = 1.0 / (s + 2.0);
    }
    for l in 0..l_max.saturating_sub(1) {
        let lf = l as f64;
        a[l + 2] = a[l] * (s - lf) / (s + lf + 3.0);
    }
    let mut k: Vec<f64> = a.iter().map(|&a| (s + 1.0) * a).collect();
    // Exactly (`(s+1)·(1/(s+1))` rounds off 1 for some s).
    k[0] = 1.0;
    k
}

/// Angular width of the lobe: `(cos θ)^s ≈ exp(−s θ²/2)` near its peak, a
/// Gaussian of standard deviation `1/√s`; capped at 1 rad for broad lobes.
/// (The pyramid level is chosen by [`level_sigma`], capped far lower.)
#[inline]
pub fn sigma(s: f64) -> f64 {
    (1.0 / s.max(SIGMA_S_FLOOR).sqrt()).min(1.0)
}

/// The width that picks the pyramid level the filter reads for s
/// (`filter::level_for`: the coarsest level whose rows are at most
/// `level_sigma(s)/k` apart): `σ(s)`, capped at [`LEVEL_SIGMA_MAX`].
#[inline]
pub fn level_sigma(s: f64) -> f64 {
    sigma(s).min(LEVEL_SIGMA_MAX)
}

/// The widest `σ` a Phong lobe's pyramid level is chosen for (s ≲ 44 all
/// read the level of s = 44: 128×64 texels at the default k = 2.5).
///
/// Why a broad lobe must not read the level its width alone would pick:
/// the filter places a coarse texel's radiance at its power centroid, and
/// where a small bright source shares a 20° texel with dim surroundings, or
/// straddles the edge of the cap (for s ≲ 5 the horizon `d·ω = 0`, where
/// `max(0, x)^s` has a kink), that texel's weight is wrong by a large part
/// of the source's. Measured against the exact reference (`phong_bands`
/// example, 1000 queries, s log-uniform in [1, 1024], the seven shared
/// panoramas, 2026-12-21), the filter's median error in s ∈ [1, 2):
/// 0.17–0.57 % with the 1 rad cap, 0.04–0.12 % at 0.25, 0.008–0.04 % at
/// 0.15, 0.004–0.009 % at 0.1; over all s 0.07–0.25 % → 0.02–0.09 % at
/// 0.15. The default 128³ volume's median (texel centres) then meets
/// 0.2 % on all seven (studio 0.32 → 0.18 %) for +13–22 % bake time;
/// 0.1 is more accurate still in the broad bands but doubles that bake time
/// and lowers no p99 that misses (docs/PERFORMANCE.md, "Broad Phong lobes
/// read finer levels"). GGX's own cap is `filter::BROAD_SIGMA`.
pub const LEVEL_SIGMA_MAX: f64 = 0.15;

/// The shininess whose lobe, blurred by the placement of a splatted
/// pyramid level's power (`pyramid::Level::spread`: a variance `spread`
/// rad² per axis about where it was), has the width of s's: near its peak
/// `x^s ≈ exp(−sθ²/2)` has variance 1/s per axis, and variances add, so
/// `1/s' = 1/s − spread`. The row kernels weigh a splatted level with s'
/// (`Filter::latlong_map`); without it the map is the lobe widened by the
/// splat, which measured 2–4× the error of the texel evaluator's
/// centroids (`rows_bands` example; docs/PERFORMANCE.md). `spread·s` is
/// at most `0.25/k²` (≤ 0.04 at k = 2.5: a level's rows are σ/k apart);
/// capped at ½ so s' stays finite whatever the level. The spread is the
/// same in θ and in radians of longitude, so across the lobe, where a
/// radian of longitude is `sin θ` of arc, this over-sharpens towards the
/// poles by up to `s·spread·cos²θ` (≤ 0.04); measured only in the mix of
/// the shared panoramas' lights, not near a pole on its own.
#[inline]
pub fn deblurred(s: f64, spread: f64) -> f64 {
    s / (1.0 - (s * spread).min(0.5))
}

/// The shininess below which `sigma` treats s as this (s = 0 would divide by 0).
pub const SIGMA_S_FLOOR: f64 = 1e-9;

/// The cosine below which the truncated lobe drops texels.
///
/// The energy of the normalised lobe outside the cap `θ > θc` is
///
/// ```text
/// ∫_{θc}^{π/2} (s+1) cos^s θ sin θ dθ = cos^{s+1} θc,
/// ```
///
/// so keeping `d·ω ≥ x_min = ε^{1/(s+1)}` drops exactly the fraction `ε` of
/// the lobe's energy. With the kept weights renormalised, a constant
/// environment is reproduced exactly and the error of any other is at most
/// `ε · (max L outside − mean L inside)`.
#[inline]
pub fn truncation_cos(s: f64, energy_dropped: f64) -> f64 {
    energy_dropped.powf(1.0 / (s + 1.0))
}

/// Chooses the dropped energy fraction ε from an accuracy target: the error
/// bound `ε · L_max` must stay below `tolerance · L_typical`, where
/// `L_typical` is the environment's median luminance (a floor for the values
/// of `S` over most directions) and `L_max` its peak. Clamped to
/// [1e-12, 1e-3].
pub fn energy_bound_for(tolerance: f64, l_typical: f64, l_max: f64) -> f64 {
    if l_max <= 0.0 {
        return 1e-3;
    }
    (tolerance * l_typical.max(l_max * 1e-12) / l_max).clamp(1e-12, 1e-3)
}

/// Blend weight towards `b` for a lobe of shininess `s` between two stored
/// shininess values `a` and `b`: linear in the lobe width `σ ∝ 1/√s`,
/// `t = (1/√a − 1/√s) / (1/√a − 1/√b)`, clamped to [0, 1]. A lobe blurs
/// detail in proportion to its width; measured on the bench panoramas this
/// is the weight that best matches the exact S between two cube levels.
/// Both the cube's levels and the volume's shells blend with it.
#[inline]
pub fn width_blend(a: f64, b: f64, s: f64) -> f64 {
    width_blend_widths(1.0 / a.sqrt(), 1.0 / b.sqrt(), s)
}

/// `width_blend(a, b, s)` given `1/√a` and `1/√b` (the same numbers: a
/// batch of queries on fixed levels computes them once).
#[inline(always)]
pub fn width_blend_widths(ia: f64, ib: f64, s: f64) -> f64 {
    let is = 1.0 / s.max(1e-12).sqrt();
    if ia == ib { 0.0 } else { ((ia - is) / (ia - ib)).clamp(0.0, 1.0) }
}

const LN2: f32 = std::f32::consts::LN_2;
const LOG2E: f32 = std::f32::consts::LOG2_E;

/// Natural log for `x > 0`, relative error ≲ 1e-7 everywhere, including near
/// `x = 1` where the lobe weights live (`ln x ≈ x − 1` is kept to full
/// relative precision: no cancellation).
///
/// `x = m·2^e` with `m ∈ [√½, √2)`; `ln m = 2 atanh z`, `z = (m−1)/(m+1)`,
/// `|z| ≤ 0.172`, series to `z⁹` (next term < 3e-9).
#[inline(always)]
pub fn fast_ln(x: f32) -> f32 {
    let bits = x.to_bits() as i32;
    let mut e = (bits >> 23) - 127;
    let mut m = f32::from_bits(((bits & 0x007f_ffff) | 0x3f80_0000) as u32);
    let big = m > std::f32::consts::SQRT_2;
    m = if big { m * 0.5 } else { m };
    e += big as i32;
    let z = (m - 1.0) / (m + 1.0);
    let z2 = z * z;
    let series = 2.0 * z * (1.0 + z2 * (1.0 / 3.0 + z2 * (1.0 / 5.0 + z2 * (1.0 / 7.0 + z2 * (1.0 / 9.0)))));
    e as f32 * LN2 + series
}

/// `e^y` for `y ≤ 0` (clamped at −87), relative error ≲ 2e-7.
/// `y·log₂e = n + f` with n the nearest integer and `f ∈ [−½, ½]`; `2^f =
/// e^{f ln 2}` by its Taylor series to degree 6 (`|f ln 2| ≤ 0.35`, next term
/// < 5e-8); `2^n` is built from the bits of `n + 127 + 1.5·2²³`, whose low
/// mantissa bits hold `n + 127` (float ops and one shift: no float→int
/// conversion, so it vectorises on plain SSE2).
#[inline(always)]
pub fn fast_exp_neg(y: f32) -> f32 {
    const MAGIC: f32 = 12_582_912.0 + 127.0; // 1.5·2²³ + exponent bias
    let t = y.max(-87.0) * LOG2E;
    let biased = t + MAGIC; // rounds t to the nearest integer, plus 127
    let n = biased - MAGIC;
    let u = (t - n) * LN2;
    let p = 1.0 + u * (1.0 + u * (0.5 + u * (1.0 / 6.0 + u * (1.0 / 24.0 + u * (1.0 / 120.0 + u * (1.0 / 720.0))))));
    f32::from_bits(biased.to_bits() << 23) * p
}

/// `ln(1 − q)` for `0 ≤ q ≤ 0.1`: `−q(1 + q/2 + q²/3 + q³/4 + q⁴/5)`; the
/// first omitted term is `q⁶/6`, a relative error ≤ 2e-6 (and `s·ln` is at
/// most ln(1/ε) ≈ 30 inside a truncated lobe, so ≤ 6e-5 in the exponent).
/// No division, no bit tricks: the cheap form for sharp lobes, whose cap has
/// `1 − x ≤ 0.1`.
#[inline(always)]
pub fn ln_one_minus(q: f32) -> f32 {
    -q * (1.0 + q * (0.5 + q * (1.0 / 3.0 + q * (0.25 + q * 0.2))))
}

/// `x^s` for `0 < x ≤ 1`, `s ≥ 0`.
#[inline(always)]
pub fn fast_pow(x: f32, s: f32) -> f32 {
    fast_exp_neg(s * fast_ln(x))
}

/// `x^s` for `x ∈ (0, 1]`, `s ≥ 0`, as `exp(s·ln x)` in f64 arithmetic the
/// compiler can vectorise (no libm calls, no branches), relative error
/// ≲ 2e-13 (tested against `powf`; the conditioning of exp(s·ln x) at
/// |s·ln x| ≈ 700).
///
/// `ln x`: `x = m·2^e`, `m ∈ [√½, √2)`, `ln m = 2·atanh z`, `z = (m−1)/(m+1)`,
/// `|z| ≤ 0.172`, series to `z¹⁹` (next term < 1e-16).
/// `exp y` (`y ≤ 0`, clamped at −708): `y = k·ln 2 + t`, `|t| ≤ ln2/2`,
/// Taylor to `t¹³` (next term < 1e-17), times `2^k` built from its bits.
#[inline(always)]
pub fn pow_unit(x: f64, s: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5·2^52: round to integer
    let bits = x.to_bits();
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    // Exponent as f64 without an int→float instruction: 2^52 + e_biased.
    let mut e =
        f64::from_bits(0x4330_0000_0000_0000 | (bits >> 52)) - 4_503_599_627_370_496.0 - 1023.0;
    let big = m > std::f64::consts::SQRT_2;
    m = if big { 0.5 * m } else { m };
    e = if big { e + 1.0 } else { e };
    let z = (m - 1.0) / (m + 1.0);
    let z2 = z * z;
    let mut p = 1.0 / 19.0;
    for k in [17.0, 15.0, 13.0, 11.0, 9.0, 7.0, 5.0, 3.0, 1.0] {
        p = p * z2 + 1.0 / k;
    }
    let ln = 2.0 * z * p + e * LN2_HI + e * LN2_LO;
    let y = (s * ln).max(-708.0);
    let kt = y * std::f64::consts::LOG2_E + MAGIC;
    let kf = kt - MAGIC;
    let t = (y - kf * LN2_HI) - kf * LN2_LO;
    let mut q = 1.0 / 6_227_020_800.0; // 1/13!
    for d in [
        479_001_600.0,
        39_916_800.0,
        3_628_800.0,
        362_880.0,
        40_320.0,
        5_040.0,
        720.0,
        120.0,
        24.0,
        6.0,
        2.0,
        1.0,
        1.0,
    ] {
        q = q * t + 1.0 / d;
    }
    let k = (kt.to_bits() as i64).wrapping_sub(MAGIC.to_bits() as i64);
    q * f64::from_bits(((k + 1023) as u64) << 52)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form's recurrence against `2π ∫₀¹ K(x) P_l(x) dx` by
    /// composite Simpson on 200 001 points (Legendre's recurrence per
    /// point), integer and non-integer s, to degree 40; integer s's zeros.
    #[test]
    fn legendre_coefficients_are_the_integrals() {
        let l_max = 40;
        for s in [0.0, 1.0, 2.5, 7.3, 40.0] {
            let k = legendre_coefficients(s, l_max);
            assert_eq!(k[0], 1.0, "K₀ = 1: the white furnace");
            let n = 200_000;
            let mut integral = vec![0.0f64; l_max + 1];
            for i in 0..=n {
                let x = i as f64 / n as f64;
                let w = if i == 0 || i == n { 1.0 } else if i % 2 == 1 { 4.0 } else { 2.0 } / (3.0 * n as f64);
                let kx = 2.0 * PI * normalization(s) * x.powf(s);
                let (mut p0, mut p1) = (1.0, x);
                for (l, acc) in integral.iter_mut().enumerate() {
                    let p = match l {
                        0 => 1.0,
                        1 => x,
                        _ => {
                            let lf = l as f64;
                            let p2 = ((2.0 * lf - 1.0) * x * p1 - (lf - 1.0) * p0) / lf;
                            (p0, p1) = (p1, p2);
                            p2
                        }
                    };
                    *acc += w * kx * p;
                }
            }
            for l in 0..=l_max {
                assert!((k[l] - integral[l]).abs() < 1e-9, "s {s} l {l}: {} vs {}", k[l], integral[l]);
            }
            if s == 1.0 {
                assert!(k[3] == 0.0 && k[5] == 0.0 && k[2] != 0.0, "x^1: every odd l > 1 vanishes");
            }
        }
    }

    #[test]
    fn fast_pow_is_accurate_over_the_lobe() {
        let mut worst = 0.0f64;
        for s in [1.0f32, 2.5, 17.0, 100.0, 1000.0, 4096.0, 20000.0] {
            let xmin = truncation_cos(s as f64, 1e-12) as f32;
            for k in 0..=2000 {
                let x = xmin + (1.0 - xmin) * k as f32 / 2000.0;
                let want = (x as f64).powf(s as f64);
                let got = fast_pow(x, s) as f64;
                // x itself is only known to f32 precision; compare against the
                // exact power of the f32 value.
                worst = worst.max(((got - want) / want).abs());
            }
        }
        assert!(worst < 2e-5, "worst relative error {worst}");
    }

    #[test]
    fn truncation_drops_the_stated_energy() {
        // Integrate the normalised lobe numerically over the kept cap.
        for (s, eps) in [(1.0, 1e-3), (10.0, 1e-4), (300.0, 1e-6), (3000.0, 1e-9)] {
            let xmin = truncation_cos(s, eps);
            let n = 200_000;
            let mut kept = 0.0;
            // ∫ (s+1) x^s dx over [xmin, 1] (dω = 2π dx, times (s+1)/(2π)).
            for i in 0..n {
                let x = xmin + (1.0 - xmin) * (i as f64 + 0.5) / n as f64;
                kept += (s + 1.0) * x.powf(s) * (1.0 - xmin) / n as f64;
            }
            assert!(((1.0 - kept) - eps).abs() < eps * 1e-3 + 1e-9, "s={s}: dropped {}", 1.0 - kept);
        }
    }

    #[test]
    fn lobe_is_normalised() {
        // ∫ over the hemisphere of (s+1)/(2π) cos^s θ dω = 1 for any s.
        for s in [0.0, 1.0, 7.3, 250.0] {
            let n = 100_000;
            let mut acc = 0.0;
            for i in 0..n {
                let x = (i as f64 + 0.5) / n as f64; // x = cos θ, dω = 2π dx
                acc += normalization(s) * x.powf(s) * 2.0 * PI / n as f64;
            }
            assert!((acc - 1.0).abs() < 1e-6, "s={s}: {acc}");
        }
    }

    #[test]
    fn pow_unit_matches_powf() {
        let mut worst = 0.0f64;
        for i in 1..=2000 {
            let x = (i as f64 / 2000.0).powi(3);
            for s in [0.0, 0.5, 1.0, 2.0, 7.3, 100.0, 1000.0, 5000.0] {
                let want = x.powf(s);
                if want < 1e-290 {
                    continue;
                }
                let got = super::pow_unit(x, s);
                worst = worst.max(((got - want) / want).abs());
            }
        }
        // exp(y) turns an absolute error in y = s·ln x into a relative one: at
        // |y| ≈ 700 one ulp of y is 1.1e-13.
        assert!(worst < 1e-12, "worst relative error {worst}");
        assert_eq!(super::pow_unit(1.0, 1000.0), 1.0);
    }
}

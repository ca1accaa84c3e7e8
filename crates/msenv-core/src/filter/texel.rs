//! `S(d, s)` at one direction: per row the cap's azimuth interval in closed
//! form, per texel two multiply-adds and `x^s`, 8 lanes (AVX2 where the CPU
//! has it, chosen at run time). The reference evaluator of the bake.

use crate::lobe;
use crate::pyramid::Level;
use glam::DVec3;
use std::f64::consts::PI;

pub(super) const LANES: usize = 8;

/// Rows of an H-row lat-long level whose centre lies within `theta_c` of
/// polar angle `theta` — plus one row each side; the per-texel cap test is
/// the exact one.
#[inline]
pub(super) fn cap_rows(theta: f64, theta_c: f64, h: usize) -> (usize, usize) {
    let row_of = |t: f64| t * h as f64 / PI - 0.5;
    let r0 = (row_of(theta - theta_c).ceil() as i64 - 1).max(0) as usize;
    let r1 = ((row_of(theta + theta_c).floor() as i64 + 1).max(0) as usize).min(h - 1);
    (r0, r1)
}

/// Grows `[c0, c1)` to a multiple of `LANES` texels inside `[0, w)` where it can.
#[inline]
pub(super) fn widen_to_lanes((c0, c1): (usize, usize), w: usize) -> (usize, usize) {
    let want = (c1 - c0).div_ceil(LANES) * LANES;
    let c1n = (c0 + want).min(w);
    let c0n = c1n.saturating_sub(want).min(c0);
    (c0n, c1n)
}

/// Sums `w·L` and `w` over one contiguous run of columns, `w = x^s` where
/// `x = d·ω ≥ x_min`, else 0. At level 0 (`CENTROID = false`) `ω` is the
/// texel centre and `1 − x = a − bc·cos φ − bs·sin φ` (`a` = 1 − A); at
/// coarser levels `ω` is the texel's power centroid and `1 − x = 1 − d·ω`.
/// `NEAR` (the cap has `1 − x ≤ 0.1`) takes `ln x` from its series in
/// `1 − x`; otherwise the general `fast_ln`. Written as fixed-width lanes so
/// the compiler vectorises it.
#[inline(always)]
fn row_span<const CENTROID: bool, const NEAR: bool>(
    level: &Level,
    start: usize,
    (c0, c1): (usize, usize),
    (a, bc, bs): (f32, f32, f32),
    d: [f32; 3],
    s: f32,
    q_max: f32,
) -> [f32; 4] {
    let (cp, sp) = if CENTROID {
        (&level.wx[start + c0..start + c1], &level.wy[start + c0..start + c1])
    } else {
        (&level.cos_phi[c0..c1], &level.sin_phi[c0..c1])
    };
    let wz = if CENTROID { &level.wz[start + c0..start + c1] } else { cp };
    let r = &level.r[start + c0..start + c1];
    let g = &level.g[start + c0..start + c1];
    let b = &level.b[start + c0..start + c1];
    let one_minus_x = |p: f32, q: f32, z: f32| {
        if CENTROID { 1.0 - (d[0] * p + d[1] * q + d[2] * z) } else { a - bc * p - bs * q }
    };
    let weight = |q: f32| {
        let ln = if NEAR { lobe::ln_one_minus(q) } else { lobe::fast_ln(1.0 - q) };
        let w = lobe::fast_exp_neg(s * ln);
        if q < q_max { w } else { 0.0 }
    };
    let mut acc = [[0.0f32; LANES]; 4];
    let n = cp.len() / LANES * LANES;
    for k in (0..n).step_by(LANES) {
        let (cp, sp, wz) = (&cp[k..k + LANES], &sp[k..k + LANES], &wz[k..k + LANES]);
        let (r, g, b) = (&r[k..k + LANES], &g[k..k + LANES], &b[k..k + LANES]);
        for l in 0..LANES {
            let w = weight(one_minus_x(cp[l], sp[l], wz[l]));
            acc[0][l] += w * r[l];
            acc[1][l] += w * g[l];
            acc[2][l] += w * b[l];
            acc[3][l] += w;
        }
    }
    let mut out = [0.0f32; 4];
    for k in n..cp.len() {
        let w = weight(one_minus_x(cp[k], sp[k], wz[k]));
        out[0] += w * r[k];
        out[1] += w * g[k];
        out[2] += w * b[k];
        out[3] += w;
    }
    for (o, lanes) in out.iter_mut().zip(acc) {
        *o += lanes.iter().sum::<f32>();
    }
    out
}

/// `S(d, s)` from one level over the cap `d·ω ≥ x_min`, normalised by the
/// kept weights. `d` must be unit. Runs the AVX2 build of the loop where the
/// CPU has it (same arithmetic, no FMA contraction, so the same result).
pub fn eval_level(level: &Level, d: DVec3, s: f64, x_min: f64) -> [f32; 3] {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { eval_level_avx2(level, d, s, x_min) };
        }
    }
    eval_level_impl(level, d, s, x_min)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn eval_level_avx2(level: &Level, d: DVec3, s: f64, x_min: f64) -> [f32; 3] {
    eval_level_impl(level, d, s, x_min)
}

#[inline(always)]
fn eval_level_impl(level: &Level, d: DVec3, s: f64, x_min: f64) -> [f32; 3] {
    let (w, h) = (level.width, level.height);
    let ct = d.y.clamp(-1.0, 1.0);
    let st = (1.0 - ct * ct).max(0.0).sqrt();
    let (cpd, spd) = if st > 1e-12 { (-d.z / st, d.x / st) } else { (1.0, 0.0) };
    let phi_d = spd.atan2(cpd);
    let theta_d = ct.acos();
    let theta_c = x_min.clamp(-1.0, 1.0).acos();
    let (r0, r1) = cap_rows(theta_d, theta_c, h);
    let centroid = !level.wx.is_empty();
    let q_max = 1.0 - x_min;
    let near = q_max <= 0.1;
    let df = [d.x as f32, d.y as f32, d.z as f32];
    let mut acc = [0.0f64; 4];
    for row in r0..=r1 {
        let a = ct * level.cos_theta[row];
        let b = st * level.sin_theta[row];
        // Columns with a + b cos Δφ ≥ x_min.
        let full = if b <= 1e-12 {
            if a < x_min {
                continue;
            }
            true
        } else {
            let t = (x_min - a) / b;
            if t > 1.0 {
                continue;
            }
            t <= -1.0
        };
        let mut spans = [(0usize, 0usize); 2];
        let nspans = if full {
            spans[0] = (0, w);
            1
        } else {
            let dphi = ((x_min - a) / b).acos();
            let col_of = |p: f64| (p / (2.0 * PI) + 0.5) * w as f64 - 0.5;
            let lo = col_of(phi_d - dphi).ceil() as i64 - 1;
            let hi = col_of(phi_d + dphi).floor() as i64 + 1;
            if hi - lo + 1 >= w as i64 {
                spans[0] = (0, w);
                1
            } else {
                let (lo_w, hi_w) = (lo.rem_euclid(w as i64) as usize, hi.rem_euclid(w as i64) as usize);
                if lo_w <= hi_w {
                    spans[0] = (lo_w, hi_w + 1);
                    1
                } else {
                    spans[0] = (lo_w, w);
                    spans[1] = (0, hi_w + 1);
                    2
                }
            }
        };
        let (bc, bs) = ((b * cpd) as f32, (b * spd) as f32);
        // Widen to whole lanes (the cap test zeroes the extra texels): a cap
        // is often 20–40 texels wide, and a scalar tail of up to 7 texels
        // would cost as much as the vector body. The two spans of a cap that
        // wraps past φ = ±π may then overlap, and an overlap would count
        // texels twice: the whole row (cap-tested) replaces them.
        let mut nspans = nspans;
        for sp in &mut spans[..nspans] {
            *sp = widen_to_lanes(*sp, w);
        }
        if nspans == 2 && spans[1].1 > spans[0].0 {
            spans[0] = (0, w);
            nspans = 1;
        }
        let mut row_acc = [0.0f32; 4];
        for &span in &spans[..nspans] {
            let abc = ((1.0 - a) as f32, bc, bs);
            let (sf, qm) = (s as f32, q_max as f32);
            let part = match (centroid, near) {
                (true, true) => row_span::<true, true>(level, row * w, span, abc, df, sf, qm),
                (true, false) => row_span::<true, false>(level, row * w, span, abc, df, sf, qm),
                (false, true) => row_span::<false, true>(level, row * w, span, abc, df, sf, qm),
                (false, false) => row_span::<false, false>(level, row * w, span, abc, df, sf, qm),
            };
            for k in 0..4 {
                row_acc[k] += part[k];
            }
        }
        let da = level.solid_angle[row];
        for k in 0..4 {
            acc[k] += row_acc[k] as f64 * da;
        }
    }
    if acc[3] <= 0.0 {
        // The cap holds no texel centre (a lobe far sharper than this level):
        // the nearest texel is the limit value.
        let (u, v) = crate::dir::latlong_uv(d);
        let x = ((u * w as f64) as usize).min(w - 1);
        let y = ((v * h as f64) as usize).min(h - 1);
        let i = y * w + x;
        return [level.r[i], level.g[i], level.b[i]];
    }
    let inv = 1.0 / acc[3];
    [(acc[0] * inv) as f32, (acc[1] * inv) as f32, (acc[2] * inv) as f32]
}


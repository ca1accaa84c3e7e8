//! `S(d, s)` at one direction: per row the cap's azimuth interval in closed
//! form, per texel two multiply-adds and `x^s`, 8 lanes (AVX2 where the CPU
//! has it, chosen at run time). The reference evaluator of the bake.

use super::kernel::{Kernel, Weight};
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

/// A kernel's weight `w(q)`, `q = 1 − x`, `x = d·ω` (constant factors
/// dropped: the sums are normalised by the kept weights).
pub(super) trait RowWeight: Copy {
    fn w(self, q: f32) -> f32;
}

/// Phong `x^s` with `ln x` from its series in `q` (`q ≤ 0.1`).
#[derive(Clone, Copy)]
struct PhongNear(f32);
/// Phong `x^s` with the general `fast_ln`.
#[derive(Clone, Copy)]
struct PhongFar(f32);
/// GGX: `x/τ²`, `τ = q + a(2 − q)` (`a = α²`), no cancellation at the peak.
#[derive(Clone, Copy)]
struct GgxW(f32);
/// Charlie: `x q^m`, `m = 1/(2α)`.
#[derive(Clone, Copy)]
struct CharlieW(f32);
/// Lambert: `x`.
#[derive(Clone, Copy)]
struct LambertW;

impl RowWeight for PhongNear {
    #[inline(always)]
    fn w(self, q: f32) -> f32 {
        lobe::fast_exp_neg(self.0 * lobe::ln_one_minus(q))
    }
}
impl RowWeight for PhongFar {
    #[inline(always)]
    fn w(self, q: f32) -> f32 {
        lobe::fast_exp_neg(self.0 * lobe::fast_ln(1.0 - q))
    }
}
impl RowWeight for GgxW {
    #[inline(always)]
    fn w(self, q: f32) -> f32 {
        let q = q.max(0.0);
        let t = q + self.0 * (2.0 - q);
        (1.0 - q) / (t * t)
    }
}
impl RowWeight for CharlieW {
    #[inline(always)]
    fn w(self, q: f32) -> f32 {
        let q = q.max(1e-30);
        (1.0 - q) * lobe::fast_exp_neg(self.0 * lobe::fast_ln(q))
    }
}
impl RowWeight for LambertW {
    #[inline(always)]
    fn w(self, q: f32) -> f32 {
        1.0 - q
    }
}

/// A soft partition of a kernel between pyramid levels (see
/// `Filter::eval_kernel`): a texel's weight is multiplied by `rise(q)·fall(q)`,
/// each a linear ramp in `q = 1 − d·ω` clamped to [0, 1], so the levels'
/// shares sum to the kernel everywhere and no texel boundary decides
/// which level counts a direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    /// From 0 at `q = rise.0` to 1 at `rise.1` (`None`: 1 everywhere).
    pub rise: Option<(f64, f64)>,
    /// From 1 at `q = fall.0` to 0 at `fall.1` (`None`: 1 everywhere).
    pub fall: Option<(f64, f64)>,
}

impl Window {
    pub const WHOLE: Window = Window { rise: None, fall: None };

    /// `(slope, offset)` pairs of the two ramps, `clamp(q·slope + offset, 0, 1)`
    /// (what the GPU bake's kernel parts hold too).
    pub fn ramps_f64(&self) -> [(f64, f64); 2] {
        let rise = self.rise.map_or((0.0, 1.0), |(a, b)| {
            let k = 1.0 / (b - a);
            (k, -a * k)
        });
        let fall = self.fall.map_or((0.0, 1.0), |(a, b)| {
            let k = 1.0 / (b - a);
            (-k, b * k)
        });
        [rise, fall]
    }

    /// The ramps in the f32 the texel loop evaluates.
    fn ramps(&self) -> [(f32, f32); 2] {
        self.ramps_f64().map(|(k, o)| (k as f32, o as f32))
    }

    /// The share at `q = 1 − d·ω`, `rise(q)·fall(q)`, in f64 (the row maps'),
    /// from the ramps (`ramps_f64`, computed once per window).
    #[inline(always)]
    pub(crate) fn share_at([(rs, ro), (fs, fo)]: [(f64, f64); 2], q: f64) -> f64 {
        (q * rs + ro).clamp(0.0, 1.0) * (q * fs + fo).clamp(0.0, 1.0)
    }

    /// The cosine past which the share is 0 (the fall ramp's end), or
    /// `x_min` if that is larger.
    pub fn x_min(&self, x_min: f64) -> f64 {
        match self.fall {
            Some((_, q1)) => x_min.max(1.0 - q1),
            None => x_min,
        }
    }
}

/// Sums `w·L` and `w` over one contiguous run of columns, `w = w(q)` where
/// `q = 1 − d·ω < q_max`, else 0; times the window's ramps where `WINDOW`. At level 0 (`CENTROID = false`)
/// `ω` is the texel centre and `1 − x = a − bc·cos φ − bs·sin φ` (`a` = 1 −
/// A); at coarser levels `ω` is the texel's power centroid and `1 − x = 1 −
/// d·ω`. Written as fixed-width lanes so the compiler vectorises it.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn row_span<const CENTROID: bool, const WINDOW: bool, W: RowWeight>(
    level: &Level,
    start: usize,
    (c0, c1): (usize, usize),
    (a, bc, bs): (f32, f32, f32),
    d: [f32; 3],
    wf: W,
    q_max: f32,
    [(rs, ro), (fs, fo)]: [(f32, f32); 2],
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
        let mut w = wf.w(q);
        if WINDOW {
            w *= (q * rs + ro).clamp(0.0, 1.0) * (q * fs + fo).clamp(0.0, 1.0);
        }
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

/// The arguments of one `row_span` call but its weight.
type SpanArgs<'a> = (&'a Level, usize, (usize, usize), (f32, f32, f32), [f32; 3], f32, [(f32, f32); 2]);

/// `row_span` with its two const parameters chosen at run time.
#[inline(always)]
fn span_sums<W: RowWeight>(centroid: bool, window: bool, (level, start, span, abc, d, q_max, ramps): SpanArgs, w: W) -> [f32; 4] {
    match (centroid, window) {
        (true, true) => row_span::<true, true, W>(level, start, span, abc, d, w, q_max, ramps),
        (true, false) => row_span::<true, false, W>(level, start, span, abc, d, w, q_max, ramps),
        (false, true) => row_span::<false, true, W>(level, start, span, abc, d, w, q_max, ramps),
        (false, false) => row_span::<false, false, W>(level, start, span, abc, d, w, q_max, ramps),
    }
}

/// `S(d, s)` from one level over the cap `d·ω ≥ x_min`, normalised by the
/// kept weights. `d` must be unit. Runs the AVX2 build of the loop where the
/// CPU has it (same arithmetic, no FMA contraction, so the same result).
pub fn eval_level(level: &Level, d: DVec3, s: f64, x_min: f64) -> [f32; 3] {
    let sums = level_sums(level, d, &Kernel::phong(s), x_min, &Window::WHOLE);
    normalise(level, d, sums)
}

/// `Σ w·L·ΔΩ` (RGB) and `Σ w·ΔΩ` over the texels of one level with
/// `d·ω ≥ x_min`, for any kernel, weighted by `window`. `d` must be unit.
pub fn level_sums(level: &Level, d: DVec3, kernel: &Kernel, x_min: f64, window: &Window) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { level_sums_avx2(level, d, kernel, x_min, window) };
        }
    }
    level_sums_impl(level, d, kernel, x_min, window)
}

/// The normalised value from `level_sums`; where the cap held no texel
/// centre (a lobe far sharper than this level), the nearest texel, the
/// limit value.
pub fn normalise(level: &Level, d: DVec3, acc: [f64; 4]) -> [f32; 3] {
    if acc[3] <= 0.0 {
        let (w, h) = (level.width, level.height);
        let (u, v) = crate::dir::latlong_uv(d);
        let x = ((u * w as f64) as usize).min(w - 1);
        let y = ((v * h as f64) as usize).min(h - 1);
        let i = y * w + x;
        return [level.r[i], level.g[i], level.b[i]];
    }
    let inv = 1.0 / acc[3];
    [(acc[0] * inv) as f32, (acc[1] * inv) as f32, (acc[2] * inv) as f32]
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn level_sums_avx2(level: &Level, d: DVec3, kernel: &Kernel, x_min: f64, window: &Window) -> [f64; 4] {
    level_sums_impl(level, d, kernel, x_min, window)
}

#[inline(always)]
fn level_sums_impl(level: &Level, d: DVec3, kernel: &Kernel, x_min: f64, window: &Window) -> [f64; 4] {
    let (w, h) = (level.width, level.height);
    let ct = d.y.clamp(-1.0, 1.0);
    let st = (1.0 - ct * ct).max(0.0).sqrt();
    let (cpd, spd) = if st > 1e-12 { (-d.z / st, d.x / st) } else { (1.0, 0.0) };
    let phi_d = spd.atan2(cpd);
    let theta_d = ct.acos();
    // Past the fall ramp's end every weight is 0: visit only the texels before it.
    let x_min = window.x_min(x_min);
    let theta_c = x_min.clamp(-1.0, 1.0).acos();
    let (r0, r1) = cap_rows(theta_d, theta_c, h);
    let centroid = !level.wx.is_empty();
    let q_max = 1.0 - x_min;
    let near = q_max <= 0.1;
    let qm = q_max as f32;
    let ramps = window.ramps();
    let win = *window != Window::WHOLE;
    let weight = kernel.weight();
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
            let start = row * w;
            let args = (level, start, span, abc, df, qm, ramps);
            let part = match weight {
                Weight::Phong(s) if near => span_sums(centroid, false, args, PhongNear(s)),
                Weight::Phong(s) => span_sums(centroid, false, args, PhongFar(s)),
                Weight::Ggx(a) => span_sums(centroid, win, args, GgxW(a)),
                Weight::Charlie(m) => span_sums(centroid, win, args, CharlieW(m)),
                Weight::Lambert => span_sums(centroid, win, args, LambertW),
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
    acc
}

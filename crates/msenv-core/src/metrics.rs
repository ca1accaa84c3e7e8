//! Error measures shared by tests, `msenv bench` and `msenv compare`.
//!
//! Display comparison (DESIGN §2): `round(255 · srgb_oetf(clamp(exposure·L, 0, 1)))`
//! per channel; "mean difference" is the mean absolute difference of those.

use crate::env::Environment;
use crate::image::luminance;

/// The sRGB transfer function (IEC 61966-2-1), linear [0,1] → encoded [0,1].
#[inline]
pub fn srgb_oetf(x: f64) -> f64 {
    if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
}

/// Its inverse, encoded → linear.
#[inline]
pub fn srgb_eotf(v: f64) -> f64 {
    if v <= 0.040_45 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) }
}

/// The 8-bit display value of linear radiance `l` at `exposure`.
#[inline]
pub fn to_8bit(l: f64, exposure: f64) -> u8 {
    display_level(l, exposure).round() as u8
}

/// [`to_8bit`] before its rounding: `255·srgb(clamp(exposure·l))`.
#[inline]
pub fn display_level(l: f64, exposure: f64) -> f64 {
    255.0 * srgb_oetf((exposure * l).clamp(0.0, 1.0))
}

/// The mean over channels of `|display_level(a) − display_level(b)|`:
/// the 8-bit difference unrounded, for errors of a fraction of a level,
/// which rounding would hide (the measurement examples' "mean 8-bit").
pub fn level_difference(a: [f64; 3], b: [f64; 3], exposure: f64) -> f64 {
    (0..3).map(|c| (display_level(a[c], exposure) - display_level(b[c], exposure)).abs()).sum::<f64>() / 3.0
}

/// Display pixels of linear RGB at `exposure` ([`to_8bit`] per channel).
pub fn to_rgb8_pixels(data: &[[f32; 3]], exposure: f64) -> Vec<[u8; 3]> {
    data.iter().map(|p| p.map(|v| to_8bit(v as f64, exposure))).collect()
}

/// [`to_rgb8_pixels`] as tightly packed bytes (R, G, B, R, …), what PNG writers take.
pub fn to_rgb8(data: &[[f32; 3]], exposure: f64) -> Vec<u8> {
    to_rgb8_pixels(data, exposure).into_iter().flatten().collect()
}

/// Exposure that maps the environment's log-average luminance to middle grey
/// 0.18 (Reinhard et al. 2002, "key value"), weighted by solid angle so a
/// lat-long image's stretched poles do not count extra.
pub fn auto_exposure(env: &Environment) -> f64 {
    let (mut acc, mut total) = (0.0f64, 0.0f64);
    env.for_each_texel(|_, da, l| {
        acc += da * (1e-4 + luminance(l) as f64).ln();
        total += da;
    });
    0.18 / (acc / total).exp()
}

/// Relative error of an RGB value: `Σ|a − b| / Σ|b|` over channels.
#[inline]
pub fn relative_error(approx: [f64; 3], exact: [f64; 3]) -> f64 {
    let num: f64 = (0..3).map(|c| (approx[c] - exact[c]).abs()).sum();
    let den: f64 = exact.iter().map(|v| v.abs()).sum();
    if den > 0.0 { num / den } else if num == 0.0 { 0.0 } else { f64::INFINITY }
}

/// Value at quantile q ∈ [0,1] (nearest rank) of unsorted data.
pub fn quantile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let idx = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[idx]
}

/// Summary of a set of query errors against the exact reference.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ErrorSummary {
    pub count: usize,
    pub median_rel: f64,
    pub p99_rel: f64,
    pub max_rel: f64,
    /// Mean absolute 8-bit difference over queries and channels.
    pub mean_8bit: f64,
    pub max_8bit: u8,
}

impl ErrorSummary {
    pub fn new(approx: &[[f64; 3]], exact: &[[f64; 3]], exposure: f64) -> Self {
        assert_eq!(approx.len(), exact.len());
        let rel: Vec<f64> = approx.iter().zip(exact).map(|(a, e)| relative_error(*a, *e)).collect();
        let (mut sum8, mut max8) = (0u64, 0u8);
        for (a, e) in approx.iter().zip(exact) {
            for c in 0..3 {
                let d = to_8bit(a[c], exposure).abs_diff(to_8bit(e[c], exposure));
                sum8 += d as u64;
                max8 = max8.max(d);
            }
        }
        Self {
            count: rel.len(),
            median_rel: quantile(&rel, 0.5),
            p99_rel: quantile(&rel, 0.99),
            max_rel: rel.iter().cloned().fold(0.0, f64::max),
            mean_8bit: sum8 as f64 / (3 * approx.len().max(1)) as f64,
            max_8bit: max8,
        }
    }
}

/// Per-channel statistics of the absolute 8-bit difference of two images
/// (DESIGN §2: `round(255·srgb(clamp(exposure·L)))` per channel), over the
/// pixels a mask selects.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImageDiff {
    pub pixels: usize,
    pub mean: [f64; 3],
    pub p99: [f64; 3],
    pub p999: [f64; 3],
    pub max: [u8; 3],
    /// PSNR of the 8-bit images over the selected pixels, dB (∞ if equal).
    pub psnr: f64,
}

impl ImageDiff {
    /// `a`, `b`: 8-bit values per pixel; `mask[i]` selects pixel i.
    pub fn from_8bit(a: &[[u8; 3]], b: &[[u8; 3]], mask: Option<&[bool]>) -> Self {
        assert_eq!(a.len(), b.len());
        let mut per: [Vec<f64>; 3] = Default::default();
        let mut sq = 0.0f64;
        for i in 0..a.len() {
            if mask.is_some_and(|m| !m[i]) {
                continue;
            }
            for c in 0..3 {
                let d = a[i][c].abs_diff(b[i][c]);
                per[c].push(d as f64);
                sq += (d as f64).powi(2);
            }
        }
        let n = per[0].len();
        let mean = std::array::from_fn(|c| per[c].iter().sum::<f64>() / n.max(1) as f64);
        let p99 = std::array::from_fn(|c| if n == 0 { 0.0 } else { quantile(&per[c], 0.99) });
        let p999 = std::array::from_fn(|c| if n == 0 { 0.0 } else { quantile(&per[c], 0.999) });
        let max = std::array::from_fn(|c| per[c].iter().cloned().fold(0.0, f64::max) as u8);
        let mse = sq / (3 * n.max(1)) as f64;
        let psnr = if mse == 0.0 { f64::INFINITY } else { 10.0 * (255.0f64 * 255.0 / mse).log10() };
        Self { pixels: n, mean, p99, p999, max, psnr }
    }

    /// Linear images, converted with `exposure` first.
    pub fn from_linear(a: &[[f32; 3]], b: &[[f32; 3]], mask: Option<&[bool]>, exposure: f64) -> Self {
        let q = |im: &[[f32; 3]]| im.iter().map(|p| p.map(|v| to_8bit(v as f64, exposure))).collect::<Vec<_>>();
        Self::from_8bit(&q(a), &q(b), mask)
    }

    pub fn mean_max_channel(&self) -> f64 {
        self.mean.iter().cloned().fold(0.0, f64::max)
    }
}

/// A perceptually ordered colour map for difference images ("inferno"-like,
/// black → purple → orange → yellow), `t` in [0, 1]; sRGB 8-bit out.
pub fn heat_colour(t: f64) -> [u8; 3] {
    // Control points of matplotlib's inferno at t = 0, .25, .5, .75, 1.
    const P: [[f64; 3]; 5] = [[0.0, 0.0, 4.0], [87.0, 16.0, 110.0], [188.0, 55.0, 84.0], [249.0, 142.0, 9.0], [252.0, 255.0, 164.0]];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let k = (t.floor() as usize).min(3);
    let f = t - k as f64;
    std::array::from_fn(|c| (P[k][c] + f * (P[k + 1][c] - P[k][c])).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unrounded level rounds to `to_8bit`; the difference is 0 for
    /// equal colours, and a channel's full range is 255 (85 over three).
    #[test]
    fn display_level_is_to_8bit_unrounded() {
        for i in 0..=1000 {
            let l = i as f64 / 700.0;
            assert_eq!(display_level(l, 0.8).round() as u8, to_8bit(l, 0.8));
        }
        assert_eq!(level_difference([0.3, 0.2, 0.1], [0.3, 0.2, 0.1], 1.0), 0.0);
        assert!((level_difference([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 1.0) - 85.0).abs() < 1e-12);
    }

    #[test]
    fn srgb_round_trip_and_known_points() {
        for i in 0..=100 {
            let x = i as f64 / 100.0;
            assert!((srgb_eotf(srgb_oetf(x)) - x).abs() < 1e-12);
        }
        assert_eq!(to_8bit(1.0, 1.0), 255);
        assert_eq!(to_8bit(0.0, 1.0), 0);
        assert_eq!(to_8bit(0.18, 1.0), 118); // middle grey
        assert_eq!(to_8bit(5.0, 1.0), 255); // clamped
    }

    #[test]
    fn quantiles() {
        let v: Vec<f64> = (1..=100).map(|i| i as f64).collect();
        assert_eq!(quantile(&v, 0.5), 50.0);
        assert_eq!(quantile(&v, 0.99), 99.0);
        assert_eq!(quantile(&v, 1.0), 100.0);
        assert_eq!(quantile(&v, 0.0), 1.0);
    }

    #[test]
    fn image_diff_counts_only_masked_pixels() {
        let a = [[10u8, 20, 30], [0, 0, 0], [100, 100, 100]];
        let b = [[12u8, 20, 27], [255, 255, 255], [100, 100, 100]];
        let m = [true, false, true];
        let d = ImageDiff::from_8bit(&a, &b, Some(&m));
        assert_eq!(d.pixels, 2);
        assert_eq!(d.mean, [1.0, 0.0, 1.5]);
        assert_eq!(d.max, [2, 0, 3]);
        let same = ImageDiff::from_8bit(&a, &a, None);
        assert!(same.psnr.is_infinite() && same.mean == [0.0; 3]);
    }
}

//! Comparing two display images: 8-bit differences per channel (mean, p99,
//! p99.9, max), PSNR, FLIP (NVIDIA's perceptual metric, the `nv-flip`
//! crate) and the heat map — what `msenv compare`, `demo` and the Python
//! `compare` report.

use msenv_core::metrics::{ImageDiff, heat_colour};

pub struct Comparison {
    pub diff: ImageDiff,
    /// FLIP (LDR), mean over the compared pixels.
    pub flip_mean: f64,
    pub width: usize,
    pub height: usize,
    pub a8: Vec<[u8; 3]>,
    pub b8: Vec<[u8; 3]>,
    pub mask: Option<Vec<bool>>,
}

/// Compares two `w`×`h` images of 8-bit display values, over `mask` where given.
pub fn compare_8bit(w: usize, h: usize, a8: Vec<[u8; 3]>, b8: Vec<[u8; 3]>, mask: Option<Vec<bool>>) -> Comparison {
    let diff = ImageDiff::from_8bit(&a8, &b8, mask.as_deref());
    let flat = |v: &[[u8; 3]]| v.iter().flatten().copied().collect::<Vec<u8>>();
    let fa = nv_flip::FlipImageRgb8::with_data(w as u32, h as u32, &flat(&a8));
    let fb = nv_flip::FlipImageRgb8::with_data(w as u32, h as u32, &flat(&b8));
    let err = nv_flip::flip(fa, fb, nv_flip::DEFAULT_PIXELS_PER_DEGREE).to_vec();
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (i, e) in err.iter().enumerate() {
        if mask.as_ref().is_none_or(|m| m[i]) {
            sum += *e as f64;
            n += 1;
        }
    }
    Comparison { diff, flip_mean: sum / n.max(1) as f64, width: w, height: h, a8, b8, mask }
}

/// The heat map: max over channels of |a − b| (8-bit) through a perceptual
/// colour scale, `scale` at the top; pixels outside the mask dimmed grey.
pub fn heatmap(c: &Comparison, scale: f64) -> Vec<u8> {
    let mut out = Vec::with_capacity(c.width * c.height * 3);
    for i in 0..c.a8.len() {
        if c.mask.as_ref().is_some_and(|m| !m[i]) {
            let g = (c.a8[i].iter().map(|&v| v as u32).sum::<u32>() / 12) as u8;
            out.extend_from_slice(&[g, g, g]);
            continue;
        }
        let d = (0..3).map(|k| c.a8[i][k].abs_diff(c.b8[i][k])).max().unwrap() as f64;
        out.extend_from_slice(&heat_colour(d / scale));
    }
    out
}

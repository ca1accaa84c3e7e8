//! `msenv compare A B`: how far apart two renders are, in the display
//! values people see (DESIGN §2) and perceptually (FLIP).

use anyhow::{Result, bail};
use msenv_core::metrics::{ImageDiff, heat_colour, to_8bit};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Reference image (EXR/HDR: linear; PNG/JPEG: display values as they are).
    pub a: PathBuf,
    /// Test image.
    pub b: PathBuf,
    /// Compare only where this image's first channel is > 0.5 (e.g. a G-buffer's mask.exr).
    #[arg(long)]
    pub mask: Option<PathBuf>,
    /// Exposure applied to linear inputs before the sRGB curve.
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f64,
    /// Write a colour-mapped difference image (max over channels of the 8-bit difference).
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
    /// The 8-bit difference that maps to the top of the heat map's colour scale.
    #[arg(long, default_value_t = 8.0)]
    pub heat_scale: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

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

fn is_display(p: &Path) -> bool {
    matches!(p.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref(), Some("png" | "jpg" | "jpeg"))
}

/// 8-bit display values of an image file.
pub fn load_8bit(p: &Path, exposure: f64) -> Result<(usize, usize, Vec<[u8; 3]>)> {
    let im = msenv_io::load::load_image(p, 1 << 28)?;
    // PNG/JPEG are decoded to linear by the loader; re-encoding at exposure
    // 1 gives back their exact 8-bit values.
    let e = if is_display(p) { 1.0 } else { exposure };
    Ok((im.width, im.height, im.data.iter().map(|c| c.map(|v| to_8bit(v as f64, e))).collect()))
}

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

pub fn load_mask(p: &Path, w: usize, h: usize) -> Result<Vec<bool>> {
    let m = msenv_io::load::load_image(p, 1 << 28)?;
    if (m.width, m.height) != (w, h) {
        bail!("{}: mask is {}×{}, images are {w}×{h}", p.display(), m.width, m.height);
    }
    Ok(m.data.iter().map(|c| c[0] > 0.5).collect())
}

pub fn compare_files(a: &Path, b: &Path, mask: Option<&Path>, exposure: f64) -> Result<Comparison> {
    let (wa, ha, a8) = load_8bit(a, exposure)?;
    let (wb, hb, b8) = load_8bit(b, exposure)?;
    if (wa, ha) != (wb, hb) {
        bail!("{} is {wa}×{ha} but {} is {wb}×{hb}", a.display(), b.display());
    }
    let mask = mask.map(|m| load_mask(m, wa, ha)).transpose()?;
    Ok(compare_8bit(wa, ha, a8, b8, mask))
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

pub fn json(c: &Comparison) -> serde_json::Value {
    let d = &c.diff;
    serde_json::json!({
        "pixels": d.pixels,
        "mean_8bit": d.mean,
        "p99_8bit": d.p99,
        "p999_8bit": d.p999,
        "max_8bit": d.max,
        "psnr_db": if d.psnr.is_finite() { serde_json::json!(d.psnr) } else { serde_json::json!("inf") },
        "flip_mean": c.flip_mean,
    })
}

pub fn run(a: Args) -> Result<()> {
    if !(a.exposure > 0.0 && a.exposure.is_finite()) {
        bail!("--exposure {}: must be positive", a.exposure);
    }
    let c = compare_files(&a.a, &a.b, a.mask.as_deref(), a.exposure)?;
    if let Some(h) = &a.heatmap {
        crate::common::check_not_input(h, &[a.a.clone(), a.b.clone()])?;
        msenv_io::save::write_png_rgb8(h, c.width, c.height, &heatmap(&c, a.heat_scale))?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&json(&c))?);
        return Ok(());
    }
    let d = &c.diff;
    println!("{} vs {}: {} pixels compared{}", a.a.display(), a.b.display(), d.pixels, if a.mask.is_some() { " (inside the mask)" } else { "" });
    println!("  8-bit |difference|   R       G       B");
    println!("  mean             {:7.3} {:7.3} {:7.3}", d.mean[0], d.mean[1], d.mean[2]);
    println!("  p99              {:7.0} {:7.0} {:7.0}", d.p99[0], d.p99[1], d.p99[2]);
    println!("  p99.9            {:7.0} {:7.0} {:7.0}", d.p999[0], d.p999[1], d.p999[2]);
    println!("  max              {:7} {:7} {:7}", d.max[0], d.max[1], d.max[2]);
    println!("  PSNR {:.2} dB, FLIP mean {:.4}", d.psnr, c.flip_mean);
    Ok(())
}

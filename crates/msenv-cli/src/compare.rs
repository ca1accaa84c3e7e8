//! `msenv compare A B`: how far apart two renders are, in the display
//! values people see (DESIGN §2) and perceptually (FLIP).

use anyhow::{Result, bail};
pub use msenv::compare::{BAND_EDGES, Bands, Comparison, bands, compare_8bit, heatmap};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Test image (EXR/HDR: linear; PNG/JPEG: display values as they are),
    /// or a map (.ktx2): two maps are compared level by level, in relative terms.
    pub a: PathBuf,
    /// Reference image (or map).
    pub b: PathBuf,
    /// Compare only where this image's first channel is > 0.5 (e.g. a G-buffer's mask.exr).
    #[arg(long)]
    pub mask: Option<PathBuf>,
    /// A G-buffer directory (`render --gbuffer`): compare inside its mask
    /// (unless --mask is given) and break the difference down by roughness
    /// and N·V (N.exr, V.exr, roughness.exr).
    #[arg(long)]
    pub gbuffer: Option<PathBuf>,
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

fn is_display(p: &Path) -> bool {
    matches!(p.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref(), Some("png" | "jpg" | "jpeg"))
}

/// 8-bit display values of an image file.
pub fn load_8bit(p: &Path, exposure: f64) -> Result<(usize, usize, Vec<[u8; 3]>)> {
    let im = msenv_io::load::load_image(p, 1 << 28)?;
    // PNG/JPEG are decoded to linear by the loader; re-encoding at exposure
    // 1 gives back their exact 8-bit values.
    let e = if is_display(p) { 1.0 } else { exposure };
    Ok((im.width, im.height, msenv_core::metrics::to_rgb8_pixels(&im.data, e)))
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

/// Median, p99 and max of |a − b| / max(|b|, floor) over every channel.
pub fn relative_stats(a: &[[f32; 3]], b: &[[f32; 3]], floor: f32) -> (f64, f64, f64) {
    let mut r: Vec<f64> = a.iter().zip(b).flat_map(|(p, q)| (0..3).map(move |c| ((p[c] - q[c]).abs() / q[c].abs().max(floor)) as f64)).collect();
    if r.is_empty() {
        return (0.0, 0.0, 0.0);
    }
    r.sort_by(f64::total_cmp);
    (r[r.len() / 2], r[r.len() * 99 / 100], r[r.len() - 1])
}

/// A map's texels part by part (cube levels, or the volume), each with its
/// label, and the map's shape in words: its layout, size and mapping, so
/// that maps whose texels mean different things are refused, not compared.
struct MapParts {
    shape: String,
    parts: Vec<(String, Vec<[f32; 3]>)>,
}

/// Reads any map msenv writes: a Phong cube chain or volume (by shininess),
/// a microfacet chain or the GGX volume (by roughness).
fn map_parts(path: &std::path::Path) -> Result<MapParts> {
    let k = msenv_io::ktx2::Ktx2::read_file(path)?;
    let microfacet = k.meta().and_then(|m| m.ok()).is_some_and(|m| m.shininess.is_microfacet().is_some());
    Ok(match (microfacet, k.depth > 0) {
        (true, true) => {
            let (v, _) = msenv_io::ktx2::read_ibl_volume(path)?;
            let r = v.radius;
            let label = format!("{} volume {}³", v.lobe.name(), v.size);
            MapParts { shape: format!("{label} (r {} … 1, ρ {} from {})", r.r_min, r.kind.name(), r.rho_min), parts: vec![(label, v.data)] }
        }
        (true, false) => {
            let (c, _) = msenv_io::ktx2::read_ibl(path)?;
            let labels: Vec<String> = (0..c.levels.len()).map(|k| format!("level {k} (r = {:.3})", c.roughness(k))).collect();
            let shape = format!("{} {}² × {} cube ({} mapping)", c.lobe.name(), c.size, c.levels.len(), c.mapping.name());
            MapParts { shape, parts: labels.into_iter().zip(c.levels).collect() }
        }
        (false, _) => match msenv_io::ktx2::read_map(path)?.0 {
            msenv_io::ktx2::Map::Cube(c) => {
                let labels: Vec<String> = (0..c.levels.len()).map(|k| format!("level {k} (s = {:.3})", c.map.shininess(k))).collect();
                let shape = format!("{}² × {} cube (s {} … {})", c.size, c.levels.len(), c.map.shininess(0), c.map.shininess(c.levels.len() - 1));
                MapParts { shape, parts: labels.into_iter().zip(c.levels).collect() }
            }
            msenv_io::ktx2::Map::Volume(v) => {
                let label = format!("{}³ volume", v.size);
                let m = v.map;
                MapParts { shape: format!("{label} (s 1 … {}, ρ {} from {})", m.s_max, m.kind.name(), m.rho_min), parts: vec![(label, v.data)] }
            }
        },
    })
}

/// `compare A.ktx2 B.ktx2`: two maps of the same layout and size (say the
/// GPU bake and the CPU bake), level by level: relative differences, B the
/// reference. The floor is 1e-3 of B's median so black texels do not divide by 0.
fn compare_maps(a: &Args) -> Result<()> {
    let (ma, mb) = (map_parts(&a.a)?, map_parts(&a.b)?);
    if ma.shape != mb.shape {
        bail!("{} is a {}, {} a {}: compare maps of one layout, lobe and size", a.a.display(), ma.shape, a.b.display(), mb.shape);
    }
    let rows: Vec<(String, (f64, f64, f64))> =
        ma.parts.iter().zip(&mb.parts).map(|((label, x), (_, y))| (label.clone(), relative_stats(x, y, median_lum(y) * 1e-3))).collect();
    if a.json {
        let v: Vec<serde_json::Value> =
            rows.iter().map(|(n, (m, p, x))| serde_json::json!({ "part": n, "median_rel": m, "p99_rel": p, "max_rel": x })).collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("relative difference of {} against {} (per channel, over texels):", a.a.display(), a.b.display());
        println!("  {:<28} {:>10} {:>10} {:>10}", "", "median", "p99", "max");
        for (n, (m, p, x)) in &rows {
            println!("  {n:<28} {:>9.3e} {:>10.3e} {:>10.3e}", m, p, x);
        }
    }
    Ok(())
}

fn median_lum(d: &[[f32; 3]]) -> f32 {
    let mut l: Vec<f32> = d.iter().map(|&c| msenv_core::image::luminance(c)).filter(|v| *v > 0.0).collect();
    if l.is_empty() {
        return 1e-6;
    }
    let mid = l.len() / 2;
    *l.select_nth_unstable_by(mid, f32::total_cmp).1
}

pub fn run(a: Args) -> Result<()> {
    let ktx = |p: &Path| {
        p.extension().is_some_and(|e| e.eq_ignore_ascii_case("ktx2"))
            || std::fs::File::open(p).is_ok_and(|mut f| {
                let mut magic = [0u8; 12];
                std::io::Read::read_exact(&mut f, &mut magic).is_ok() && magic == *b"\xABKTX 20\xBB\r\n\x1A\n"
            })
    };
    if ktx(&a.a) || ktx(&a.b) {
        return compare_maps(&a);
    }
    if !(a.exposure > 0.0 && a.exposure.is_finite()) {
        bail!("--exposure {}: must be positive", a.exposure);
    }
    let mask = a.mask.clone().or_else(|| a.gbuffer.as_ref().map(|g| g.join("mask.exr")));
    let c = compare_files(&a.a, &a.b, mask.as_deref(), a.exposure)?;
    let banded = a.gbuffer.as_ref().map(|g| gbuffer_bands(&c, g)).transpose()?;
    if let Some(h) = &a.heatmap {
        crate::common::check_not_input(h, &[a.a.clone(), a.b.clone()])?;
        msenv_io::save::write_png_rgb8(h, c.width, c.height, &heatmap(&c, a.heat_scale))?;
    }
    if a.json {
        let mut v = json(&c);
        if let Some(b) = &banded {
            v["bands"] = bands_json(b);
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let d = &c.diff;
    println!("{} vs {}: {} pixels compared{}", a.a.display(), a.b.display(), d.pixels, if mask.is_some() { " (inside the mask)" } else { "" });
    println!("  8-bit |difference|   R       G       B");
    println!("  mean             {:7.3} {:7.3} {:7.3}", d.mean[0], d.mean[1], d.mean[2]);
    println!("  p99              {:7.0} {:7.0} {:7.0}", d.p99[0], d.p99[1], d.p99[2]);
    println!("  p99.9            {:7.0} {:7.0} {:7.0}", d.p999[0], d.p999[1], d.p999[2]);
    println!("  max              {:7} {:7} {:7}", d.max[0], d.max[1], d.max[2]);
    println!("  PSNR {:.2} dB, FLIP mean {:.4}", d.psnr, c.flip_mean);
    if let Some(b) = &banded {
        print_bands(b);
    }
    Ok(())
}

/// The G-buffer's per-pixel roughness and N·V, and the comparison broken
/// down by them.
fn gbuffer_bands(c: &Comparison, dir: &Path) -> Result<Bands> {
    let read = |name: &str| -> Result<Vec<[f32; 3]>> {
        let p = dir.join(name);
        let im = msenv_io::load::load_image(&p, 1 << 28).map_err(|e| anyhow::anyhow!("--gbuffer: {e} (write it with render --gbuffer)"))?;
        if (im.width, im.height) != (c.width, c.height) {
            bail!("{}: G-buffer is {}×{}, images are {}×{}", p.display(), im.width, im.height, c.width, c.height);
        }
        Ok(im.data)
    };
    let (n, v, r) = (read("N.exr")?, read("V.exr")?, read("roughness.exr")?);
    let nv: Vec<f32> = n.iter().zip(&v).map(|(n, v)| n[0] * v[0] + n[1] * v[1] + n[2] * v[2]).collect();
    let r: Vec<f32> = r.iter().map(|p| p[0]).collect();
    Ok(bands(c, &r, &nv, &BAND_EDGES, &BAND_EDGES))
}

fn bands_json(b: &Bands) -> serde_json::Value {
    let cell = |c: &msenv::compare::Cell| serde_json::json!({ "pixels": c.pixels, "mean_8bit": c.mean });
    serde_json::json!({
        "roughness_edges": b.r_edges,
        "n_dot_v_edges": b.nv_edges,
        "cells": b.cells.iter().map(|row| row.iter().map(cell).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "by_roughness": b.by_roughness.iter().map(cell).collect::<Vec<_>>(),
        "by_n_dot_v": b.by_nv.iter().map(cell).collect::<Vec<_>>(),
    })
}

/// The breakdown as a table: the worst channel's mean 8-bit |difference|
/// (pixels in brackets) per roughness band (with the shininess it is for
/// the Phong models) and N·V band.
fn print_bands(b: &Bands) {
    use msenv_core::shininess::PerceptualRoughness;
    let fmt = |c: &msenv::compare::Cell| if c.pixels == 0 { format!("{:>14}", "—") } else { format!("{:>7.3} ({:>5})", c.worst(), c.pixels) };
    println!("  mean 8-bit |difference| (worst channel; pixels) by roughness r and N·V:");
    let mut head = format!("  {:<26}", "r (s)  \\  N·V");
    for j in 0..b.by_nv.len() {
        head += &format!(" {:>14}", format!("{:.1}–{:.1}", b.nv_edges[j], b.nv_edges[j + 1]));
    }
    println!("{head} {:>14}", "all");
    for (i, row) in b.cells.iter().enumerate() {
        let (r0, r1) = (b.r_edges[i], b.r_edges[i + 1]);
        let s = |r: f64| match PerceptualRoughness(r).shininess().0 {
            _ if r <= 0.0 => "∞".to_string(),
            v if v >= 10.0 => format!("{v:.0}"),
            v => format!("{v:.2}"),
        };
        let label = format!("{r0:.1}–{r1:.1} (s {}–{})", s(r1), s(r0));
        let cells: String = row.iter().map(|c| format!(" {}", fmt(c))).collect();
        println!("  {label:<26}{cells} {}", fmt(&b.by_roughness[i]));
    }
    let all: String = b.by_nv.iter().map(|c| format!(" {}", fmt(c))).collect();
    println!("  {:<26}{all}", "all");
}

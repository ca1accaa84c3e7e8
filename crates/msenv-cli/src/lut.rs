//! `msenv lut -o dfg.ktx2`: the split-sum DFG table engines pair with a
//! prefiltered GGX chain (`bake --lobe ggx`), the table `render` shades a
//! `brdf = "ggx"` scene with (`render::split_sum::DfgTable`). Texel (i, j) of a size² table holds, at N·V = (i+½)/size and
//! perceptual roughness r = (j+½)/size (α = r²), the GGX scale A and bias B
//! (height-correlated Smith visibility; `F0·A + B` is the specular
//! albedo), and Charlie's DG term C for sheen (`msenv_core::microfacet::dfg`
//! states each integral and its accuracy). Row 0 (the smoothest) is first:
//! sample it at (N·V, r). A .png output is 16-bit, values ×65535.

use anyhow::{Result, bail};
use clap::ValueEnum;
use msenv_core::pixel::Format;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LutFormat {
    Rgba16f,
    Rgba32f,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output: .ktx2 (RGBA16F or RGBA32F, one 2-D level) or .png (16-bit RGB).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Table side (texels per axis).
    #[arg(long, default_value_t = msenv_core::render::split_sum::DFG_SIZE)]
    pub size: usize,
    /// Texel format of a .ktx2 output.
    #[arg(long, value_enum, default_value = "rgba16f")]
    pub format: LutFormat,
}

/// What the table's `msenv` metadata says (the conventions above, as data).
pub fn meta_json(size: usize) -> String {
    serde_json::json!({
        "msenv": env!("CARGO_PKG_VERSION"),
        "table": "dfg",
        "size": size,
        "channels": ["A: GGX split-sum scale (height-correlated Smith)", "B: GGX split-sum bias", "C: Charlie DG (sheen, V_Neubelt)"],
        "x": "N.V = (i + 0.5) / size",
        "y": "perceptual roughness r = (j + 0.5) / size, alpha = r^2; row 0 first",
        "specular_albedo": "F0 * A + B",
    })
    .to_string()
}

pub fn run(a: Args) -> Result<()> {
    if !(2..=4096).contains(&a.size) {
        bail!("--size {}: must be 2 to 4096", a.size);
    }
    let ext = a.out.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "ktx2" && ext != "png" {
        bail!("{}: the table is written as .ktx2 or .png", a.out.display());
    }
    let t = std::time::Instant::now();
    let table = msenv_core::microfacet::dfg::dfg_table(a.size);
    let dt = t.elapsed().as_secs_f64();
    if ext == "png" {
        let rgb: Vec<u16> = table.iter().flat_map(|p| p.map(|v| (v.clamp(0.0, 1.0) * 65535.0).round() as u16)).collect();
        msenv_io::save::write_png_rgb16(&a.out, a.size, a.size, &rgb)?;
    } else {
        let format = match a.format {
            LutFormat::Rgba16f => Format::Rgba16f,
            LutFormat::Rgba32f => Format::Rgba32f,
        };
        msenv_io::save::atomic_write(&a.out, &msenv_io::ktx2::table_bytes(a.size, a.size, &table, format, &meta_json(a.size)))?;
    }
    eprintln!("msenv: DFG table {0}×{0} (A, B, C) computed in {dt:.3} s → {1}", a.size, a.out.display());
    Ok(())
}

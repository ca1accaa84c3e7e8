//! `msenv project`: draw an environment in a disk projection (angular map,
//! mirror ball, fisheye, dual fisheye) — a thin shell over
//! `msenv_core::projection::from_latlong`, for making test inputs and for
//! users who need one of these files.

use crate::common::{self, LensArgs, ProjectionArg};
use anyhow::{Result, bail};
use msenv_core::projection::Mapping;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The environment to draw (any input `bake` reads; none: the embedded default).
    pub input: Vec<PathBuf>,
    /// Output image: .exr (linear float) or .hdr.
    #[arg(short, long)]
    pub out: PathBuf,
    /// The projection to draw in.
    #[arg(long, value_enum)]
    pub to: ProjectionArg,
    /// Output height in pixels (width = height, or twice it for dual-fisheye).
    #[arg(long, default_value_t = 512)]
    pub size: usize,
    /// How to read the input (detected from its shape when omitted).
    #[arg(long, value_enum)]
    pub projection: Option<ProjectionArg>,
    /// The output's lens (--fov, --lens-center, --lens-radius, --view-dir).
    #[command(flatten)]
    pub lens: LensArgs,
}

pub fn run(a: Args) -> Result<()> {
    let kind = match a.to.projection() {
        msenv_io::load::Projection::Disk(k) => k,
        p => bail!("--to {}: msenv project draws disk projections only (angular, mirrorball, fisheye, dual-fisheye)", p.name()),
    };
    if a.size == 0 || a.size > 16384 {
        bail!("--size {}: the output height is 1 … 16384 pixels", a.size);
    }
    let ext = a.out.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "exr" && ext != "hdr" {
        bail!("{}: the output is .exr or .hdr", a.out.display());
    }
    common::check_not_input(&a.out, &a.input)?;
    let h = a.size;
    let w = if kind.disks() == 2 { 2 * h } else { h };
    let mapping = Mapping::new(kind, &a.lens.params()?, w, h).map_err(|e| anyhow::anyhow!("{e}"))?;
    let input = common::InputArgs { projection: a.projection, max_pixels: msenv_io::load::DEFAULT_MAX_PIXELS, lens: Default::default() };
    let loaded = common::load(&a.input, &input)?;
    let ll = loaded.env.to_latlong();
    let im = msenv_core::projection::from_latlong(&ll, &mapping);
    let covered: f64 = mapping.solid_angles().iter().sum();
    if ext == "exr" {
        msenv_io::save::write_exr(&a.out, &im)?;
    } else {
        msenv_io::save::write_hdr(&a.out, &im)?;
    }
    println!(
        "{}: {w}×{h} {} of {}, covering {covered:.4} sr ({:.1} % of the sphere)",
        a.out.display(),
        kind.name(),
        loaded.source,
        100.0 * covered / (4.0 * std::f64::consts::PI)
    );
    Ok(())
}

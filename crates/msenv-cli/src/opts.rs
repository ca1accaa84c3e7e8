//! The options of a bake that change its output, as flags: shared by
//! `bake`, `bake-seq` and the commands that bake on the way; resolved into
//! the library's `BakeOptions` and `Plan`.

use crate::common::{EvalArg, FormatArg, LayoutArg, QualityArg, RadiusArg};
use anyhow::Result;
use msenv::{BakeOptions, Device, Plan};

/// The options of a bake that change its output (shared by `bake` and `bake-seq`).
#[derive(clap::Args, Clone, Debug)]
pub struct BakeOpts {
    /// Which maps to write: the 3-D volume, the cube mip chain, or both.
    #[arg(long, value_enum, default_value = "both")]
    pub layout: LayoutArg,
    /// Cube face size (default 256) or volume side (default 128); with
    /// --layout both, use --cube-size / --volume-size.
    #[arg(long)]
    pub size: Option<usize>,
    /// Cube face size of level 0 (default 256).
    #[arg(long)]
    pub cube_size: Option<usize>,
    /// Volume side N of the N³ texture (default 128).
    #[arg(long)]
    pub volume_size: Option<usize>,
    /// Cube mip levels (default 8, at most log2(size)+1).
    #[arg(long)]
    pub levels: Option<usize>,
    /// Sharpest shininess stored (cube level 0 / the volume's outer shell).
    /// Default: 2048 for the cube, 1024 for the volume.
    #[arg(long)]
    pub shininess_max: Option<f64>,
    /// Filter effort: source texels per lobe width and truncation tolerance
    /// (draft 1.5 / 1e-2, default 2.5 / 1e-2, high 4 / 1e-3).
    #[arg(long, value_enum, default_value = "default")]
    pub quality: QualityArg,
    /// Texel format of the KTX2 files.
    #[arg(long, value_enum, default_value = "rgba16f")]
    pub format: FormatArg,
    /// Where the filter evaluates: directly at texel centres, by tabulated
    /// row kernels on a lat-long grid, or on geodesic domes (both resampled
    /// into the layout); auto = rows for the cube, texel for the volume.
    #[arg(long, value_enum, default_value = "auto")]
    pub eval: EvalArg,
    /// Where the filter runs: all CPU cores, or the GPU (WGSL compute; it
    /// evaluates at texel centres, `--eval texel`).
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: BakeDevice,
    /// Volume shininess↔radius function.
    #[arg(long, value_enum, default_value = "log")]
    pub radius: RadiusArg,
    /// Volume radius of s = 1 (the centre is singular: keep the roughest shell out).
    #[arg(long, default_value_t = msenv::defaults::VOLUME_RHO_MIN)]
    pub rho_min: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BakeDevice {
    Cpu,
    Gpu,
}

impl BakeDevice {
    pub fn device(self) -> Device {
        match self {
            BakeDevice::Cpu => Device::Cpu,
            BakeDevice::Gpu => Device::Gpu,
        }
    }
}

impl BakeOpts {
    /// The library's options for these flags.
    pub fn options(&self) -> BakeOptions {
        BakeOptions {
            layouts: self.layout.layouts(),
            size: self.size,
            cube_size: self.cube_size,
            volume_size: self.volume_size,
            levels: self.levels,
            shininess_max: self.shininess_max,
            quality: self.quality.quality(),
            format: self.format.format(),
            eval: self.eval.evaluation(),
            device: self.device.device(),
            radius: self.radius.kind(),
            rho_min: self.rho_min,
        }
    }

    /// The plan these flags ask for.
    pub fn plan(&self) -> Result<Plan> {
        Ok(Plan::from_options(&self.options())?)
    }
}

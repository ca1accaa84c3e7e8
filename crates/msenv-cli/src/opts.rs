//! The options of a bake that change its output, as flags: shared by
//! `bake`, `bake-seq` and the commands that bake on the way; resolved into
//! the library's `BakeOptions` and `Plan`.

use crate::common::{EvalArg, FormatArg, QualityArg, RadiusArg};
use anyhow::Result;
use msenv::{BakeOptions, Device, LayoutChoice, Layouts, Plan};
use msenv_core::ibl::{IblLobe, RoughnessMapping};

/// The options of a bake that change its output (shared by `bake` and `bake-seq`).
#[derive(clap::Args, Clone, Debug)]
pub struct BakeOpts {
    /// Which maps to write: the 3-D volume, the cube mip chain, or both
    /// (default: both for phong, the cube chain for a microfacet lobe);
    /// irradiance is `--lobe lambertian` (a 32² cube of E/π).
    #[arg(long, value_enum)]
    pub layout: Option<BakeLayout>,
    /// The lobe the maps are prefiltered with: phong (the paper's maps,
    /// indexed by shininess), or a cube chain for glTF's split sum, indexed
    /// by perceptual roughness: ggx (specular), charlie (sheen), lambertian
    /// (the irradiance cube). README: "Microfacet maps".
    #[arg(long, value_enum, default_value = "phong")]
    pub lobe: LobeArg,
    /// Roughness ↔ mip level of a ggx / charlie chain: gltf, lod = r·(levels−1)
    /// (glTF-IBL-Sampler, the glTF Sample Viewer), or filament,
    /// lod = (levels−1)·r·(2−r). Recorded in the file.
    #[arg(long, value_enum, default_value = "gltf")]
    pub roughness_mapping: MappingArg,
    /// The GGX volume's smallest roughness, held by its outer shell (rougher
    /// shells inward); sharper materials blend the mirror into it. Default
    /// 0.1486, the Phong volume's s_max = 1024 as roughness.
    #[arg(long)]
    pub roughness_min: Option<f64>,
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
    /// row kernels on a lat-long grid, on geodesic domes, or by spherical
    /// harmonics on lat-long grids (the last three resampled into the
    /// layout); auto = rows for the cube, harmonics for the volume
    /// (Phong), rows for the microfacet chains and the GGX volume.
    #[arg(long, value_enum, default_value = "auto")]
    pub eval: EvalArg,
    /// Where the filter runs: all CPU cores, or the GPU (WGSL compute; it
    /// evaluates at texel centres, `--eval texel`, for every lobe).
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: BakeDevice,
    /// Volume shininess↔radius function.
    #[arg(long, value_enum, default_value = "log")]
    pub radius: RadiusArg,
    /// Volume radius of s = 1 (Phong; default 0.15) or r = 1 (GGX; default
    /// 0.25): the centre is singular, so the roughest shell stays out of it.
    #[arg(long)]
    pub rho_min: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BakeLayout {
    Volume,
    Cube,
    Both,
    /// The Lambertian irradiance cube (the same as --lobe lambertian).
    Irradiance,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LobeArg {
    Phong,
    Ggx,
    Charlie,
    Lambertian,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MappingArg {
    Gltf,
    Filament,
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
    /// The microfacet lobe asked for (`None`: Phong) and the layouts, from
    /// --lobe and --layout (the library's rules, `msenv::lobe_and_layouts`).
    pub fn lobe_and_layouts(&self) -> Result<(Option<IblLobe>, Layouts)> {
        let lobe = match self.lobe {
            LobeArg::Phong => None,
            LobeArg::Ggx => Some(IblLobe::Ggx),
            LobeArg::Charlie => Some(IblLobe::Charlie),
            LobeArg::Lambertian => Some(IblLobe::Lambertian),
        };
        let layout = self.layout.map(|l| match l {
            BakeLayout::Volume => LayoutChoice::Volume,
            BakeLayout::Cube => LayoutChoice::Cube,
            BakeLayout::Both => LayoutChoice::Both,
            BakeLayout::Irradiance => LayoutChoice::Irradiance,
        });
        Ok(msenv::lobe_and_layouts(lobe, layout)?)
    }

    /// The library's options for these flags.
    pub fn options(&self) -> Result<BakeOptions> {
        let (lobe, layouts) = self.lobe_and_layouts()?;
        Ok(BakeOptions {
            layouts,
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
            lobe,
            roughness_min: self.roughness_min,
            roughness_mapping: match self.roughness_mapping {
                MappingArg::Gltf => RoughnessMapping::Gltf,
                MappingArg::Filament => RoughnessMapping::Filament,
            },
        })
    }

    /// The plan these flags ask for.
    pub fn plan(&self) -> Result<Plan> {
        Ok(Plan::from_options(&self.options()?)?)
    }
}

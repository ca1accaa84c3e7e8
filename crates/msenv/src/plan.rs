//! What a bake makes and how: a [`Plan`], resolved from [`BakeOptions`] and
//! the measured defaults, validated with errors that name the option.

use crate::defaults::*;
use crate::error::{Result, invalid};
use msenv_core::filter::{Evaluation, Quality};
use msenv_core::ibl::{IblLobe, RoughnessMapping, RoughnessRadius};
use msenv_core::layout::{LevelMap, RadiusKind, RadiusMap};
use msenv_core::pixel::Format;
use std::path::{Path, PathBuf};

/// Which maps a bake writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layouts {
    Volume,
    Cube,
    Both,
}

impl Layouts {
    pub fn cube(self) -> bool {
        matches!(self, Layouts::Cube | Layouts::Both)
    }
    pub fn volume(self) -> bool {
        matches!(self, Layouts::Volume | Layouts::Both)
    }
}

/// Where the filter runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Device {
    /// All CPU cores.
    Cpu,
    /// WGSL compute (evaluates at texel centres).
    Gpu,
}

/// The options of a bake that change its output — the CLI's `bake` flags,
/// the bindings' keyword arguments. `None` means the measured default.
#[derive(Clone, Debug)]
pub struct BakeOptions {
    pub layouts: Layouts,
    /// Cube face size or volume side (ambiguous with `Layouts::Both`).
    pub size: Option<usize>,
    pub cube_size: Option<usize>,
    pub volume_size: Option<usize>,
    pub levels: Option<usize>,
    pub shininess_max: Option<f64>,
    pub quality: Quality,
    pub format: Format,
    /// `None`: the measured best per layout ([`CUBE_EVAL`], [`VOLUME_EVAL`]).
    pub eval: Option<Evaluation>,
    pub device: Device,
    pub radius: RadiusKind,
    /// The volume radius of s = 1 (Phong) or r = 1 (GGX); `None`: the
    /// measured default of each ([`VOLUME_RHO_MIN`], [`GGX_VOLUME_RHO_MIN`]).
    pub rho_min: Option<f64>,
    /// `None`: the Phong lobe (the maps above). `Some`: a microfacet chain
    /// (`msenv_core::ibl`) instead: GGX or Charlie indexed by roughness, or
    /// the Lambertian irradiance cube.
    pub lobe: Option<IblLobe>,
    pub roughness_mapping: RoughnessMapping,
    /// The microfacet volume's smallest roughness (its outer shell).
    pub roughness_min: Option<f64>,
}

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions {
            layouts: Layouts::Both,
            size: None,
            cube_size: None,
            volume_size: None,
            levels: None,
            shininess_max: None,
            quality: Quality::Default,
            format: Format::Rgba16f,
            eval: None,
            device: Device::Cpu,
            radius: VOLUME_RADIUS,
            rho_min: None,
            lobe: None,
            roughness_mapping: RoughnessMapping::Gltf,
            roughness_min: None,
        }
    }
}

/// Microfacet maps to bake (`msenv_core::ibl`): the chain, the volume, or both.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IblPlan {
    pub lobe: IblLobe,
    pub mapping: RoughnessMapping,
    /// The cube chain's face size and levels.
    pub cube: Option<(usize, usize)>,
    /// The volume's side and roughness ↔ radius mapping (GGX only).
    pub volume: Option<(usize, RoughnessRadius)>,
}

impl IblPlan {
    /// The name the chain's files take (`NAME.ggx.ktx2`, `NNNN.irradiance.ktx2`).
    pub fn layout_name(&self) -> &'static str {
        match self.lobe {
            IblLobe::Ggx => "ggx",
            IblLobe::Charlie => "charlie",
            IblLobe::Lambertian => "irradiance",
        }
    }

    /// The name the volume's files take (`NAME.ggx-volume.ktx2`).
    pub fn volume_name(&self) -> &'static str {
        "ggx-volume"
    }
}

/// The `--layout` a caller asked for, before the lobe decides what it means:
/// the three layouts, or the Lambertian irradiance cube.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayoutChoice {
    Volume,
    Cube,
    Both,
    /// The Lambertian irradiance cube (the same as `--lobe lambertian`).
    Irradiance,
}

/// The microfacet lobe (`None`: Phong) and the layouts of a bake asked for
/// as `--lobe` (`None`: phong) and `--layout` (`None`: both for Phong, the
/// cube chain for a microfacet lobe); `Irradiance` is the Lambertian cube.
pub fn lobe_and_layouts(lobe: Option<IblLobe>, layout: Option<LayoutChoice>) -> Result<(Option<IblLobe>, Layouts)> {
    let lobe = match (layout, lobe) {
        (Some(LayoutChoice::Irradiance), None | Some(IblLobe::Lambertian)) => Some(IblLobe::Lambertian),
        (Some(LayoutChoice::Irradiance), Some(l)) => invalid!("--layout irradiance is the Lambertian cube; it cannot hold --lobe {}", l.name()),
        (Some(LayoutChoice::Volume | LayoutChoice::Both), Some(IblLobe::Lambertian)) => {
            invalid!("--lobe lambertian makes the irradiance cube; it has no volume layout")
        }
        (_, l) => l,
    };
    let layouts = match (layout, lobe) {
        (Some(LayoutChoice::Volume), _) => Layouts::Volume,
        (Some(LayoutChoice::Cube | LayoutChoice::Irradiance), _) => Layouts::Cube,
        (Some(LayoutChoice::Both), _) | (None, None) => Layouts::Both,
        (None, Some(_)) => Layouts::Cube,
    };
    Ok((lobe, layouts))
}

/// Where a bake's files go ([`Plan::outputs`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outputs {
    /// The cube chain's file (Phong or microfacet).
    pub cube: Option<PathBuf>,
    /// The volume's file (Phong or GGX).
    pub volume: Option<PathBuf>,
}

/// (cube, volume) evaluations for a requested one (`None`: the defaults).
pub fn evaluations(eval: Option<Evaluation>) -> (Evaluation, Evaluation) {
    match eval {
        None => (CUBE_EVAL, VOLUME_EVAL),
        Some(e) => (e, e),
    }
}

/// The settings of one bake, resolved.
#[derive(Clone, Debug)]
pub struct Plan {
    pub quality: Quality,
    pub format: Format,
    pub cube_eval: Evaluation,
    pub volume_eval: Evaluation,
    pub cube: Option<(usize, LevelMap)>,
    pub volume: Option<(usize, RadiusMap)>,
    /// A microfacet chain, baked instead of the Phong maps.
    pub ibl: Option<IblPlan>,
    pub device: Device,
}

impl Plan {
    /// The measured defaults for these layouts.
    pub fn defaults(layouts: Layouts) -> Self {
        let cube = layouts.cube().then(|| (CUBE_SIZE, LevelMap::resolution_matched(CUBE_SIZE, CUBE_LEVELS, CUBE_S_MAX)));
        let volume = layouts.volume().then_some((VOLUME_SIZE, RadiusMap { kind: VOLUME_RADIUS, s_max: VOLUME_S_MAX, rho_min: VOLUME_RHO_MIN }));
        Plan { quality: Quality::Default, format: Format::Rgba16f, cube_eval: CUBE_EVAL, volume_eval: VOLUME_EVAL, cube, volume, ibl: None, device: Device::Cpu }
    }

    /// The defaults at a quality; `Draft` also shrinks the maps (the
    /// viewer's interactive re-bakes: [`DRAFT_CUBE_SIZE`], [`DRAFT_VOLUME_SIZE`]).
    pub fn at_quality(layouts: Layouts, quality: Quality) -> Self {
        let mut plan = Plan::defaults(layouts);
        plan.quality = quality;
        if quality == Quality::Draft {
            plan.cube = plan.cube.map(|_| (DRAFT_CUBE_SIZE, LevelMap::resolution_matched(DRAFT_CUBE_SIZE, CUBE_LEVELS, CUBE_S_MAX)));
            plan.volume = plan.volume.map(|(_, m)| (DRAFT_VOLUME_SIZE, m));
        }
        plan
    }

    /// The plan baked on the GPU, which evaluates at texel centres only.
    pub fn on_gpu(mut self) -> Self {
        self.device = Device::Gpu;
        self.cube_eval = Evaluation::TexelCentres;
        self.volume_eval = Evaluation::TexelCentres;
        self
    }

    /// Whether the plan makes (a cube chain, a volume), Phong or microfacet.
    pub fn makes(&self) -> (bool, bool) {
        match &self.ibl {
            Some(i) => (i.cube.is_some(), i.volume.is_some()),
            None => (self.cube.is_some(), self.volume.is_some()),
        }
    }

    /// The files `msenv bake -o` writes: with one map, `base` itself when
    /// `named` (the caller gave it) or `base.LAYOUT.ktx2` when it is the
    /// input's stem; with two, `base.LAYOUT.ktx2` each (a trailing `.ktx2`
    /// dropped first). LAYOUT is `cube` / `volume`, or `ggx`, `charlie`,
    /// `irradiance` and `ggx-volume` for the microfacet maps.
    pub fn outputs(&self, base: &Path, named: bool) -> Outputs {
        let (cube_name, volume_name) = match self.ibl {
            Some(ibl) => (ibl.layout_name(), ibl.volume_name()),
            None => ("cube", "volume"),
        };
        let (cube, volume) = self.makes();
        let stem = if base.extension().is_some_and(|e| e == "ktx2") { base.with_extension("") } else { base.to_path_buf() };
        let one = |name: &str| {
            if named && !(cube && volume) {
                base.to_path_buf()
            } else {
                let mut s = stem.clone().into_os_string();
                s.push(format!(".{name}.ktx2"));
                PathBuf::from(s)
            }
        };
        Outputs { cube: cube.then(|| one(cube_name)), volume: volume.then(|| one(volume_name)) }
    }

    /// Resolves options against the defaults; every bad value is an error
    /// naming its option.
    pub fn from_options(a: &BakeOptions) -> Result<Self> {
        if let Some(lobe) = a.lobe {
            return Self::microfacet(a, lobe);
        }
        if a.roughness_min.is_some() {
            invalid!("--roughness-min is for the GGX volume (--lobe ggx); the Phong maps are indexed by shininess (--shininess-max)");
        }
        if a.layouts == Layouts::Both && a.size.is_some() {
            invalid!("--size is ambiguous with --layout both: use --cube-size and --volume-size");
        }
        let cube = if a.layouts.cube() {
            let size = a.cube_size.or(a.size).unwrap_or(CUBE_SIZE);
            if !(1..=16384).contains(&size) {
                invalid!("cube size {size}: must be 1 to 16384");
            }
            let levels = a.levels.unwrap_or(CUBE_LEVELS.min(size.ilog2() as usize + 1));
            Some((size, level_map(size, levels, a.shininess_max.unwrap_or(CUBE_S_MAX))?))
        } else {
            None
        };
        let volume = if a.layouts.volume() {
            let size = a.volume_size.or(a.size).unwrap_or(VOLUME_SIZE);
            if !(2..=512).contains(&size) {
                invalid!("volume size {size}: must be 2 to 512");
            }
            Some((size, radius_map(a.radius, a.shininess_max.unwrap_or(VOLUME_S_MAX), a.rho_min.unwrap_or(VOLUME_RHO_MIN))?))
        } else {
            None
        };
        let (cube_eval, volume_eval) = match a.device {
            Device::Cpu => evaluations(a.eval),
            Device::Gpu => {
                if let Some(e) = a.eval.filter(|&e| e != Evaluation::TexelCentres) {
                    invalid!("--device gpu evaluates at texel centres; --eval {} is CPU-only", e.name());
                }
                (Evaluation::TexelCentres, Evaluation::TexelCentres)
            }
        };
        Ok(Plan { quality: a.quality, format: a.format, cube_eval, volume_eval, cube, volume, ibl: None, device: a.device })
    }

    /// A microfacet plan: the chain (`Layouts::Cube`), the GGX volume
    /// indexed by roughness (`Volume`), or both; baked on the CPU by rows
    /// ([`IBL_CUBE_EVAL`], [`IBL_VOLUME_EVAL`]) or at texel centres.
    fn microfacet(a: &BakeOptions, lobe: IblLobe) -> Result<Self> {
        let name = lobe.name();
        if a.shininess_max.is_some() {
            invalid!("--shininess-max is for the Phong lobe; --lobe {name} is indexed by roughness (--roughness-mapping, --roughness-min)");
        }
        let (cube_eval, volume_eval) = match (a.device, a.eval) {
            (_, Some(e @ (Evaluation::Domes | Evaluation::Harmonics))) => invalid!("--eval {} is for the Phong lobe; --lobe {name} evaluates at texel centres or by rows", e.name()),
            (Device::Gpu, Some(e)) if e != Evaluation::TexelCentres => {
                invalid!("--device gpu evaluates at texel centres; --eval {} is CPU-only", e.name())
            }
            (Device::Gpu, _) => (Evaluation::TexelCentres, Evaluation::TexelCentres),
            (Device::Cpu, None) => (IBL_CUBE_EVAL, IBL_VOLUME_EVAL),
            (Device::Cpu, Some(e)) => (e, e),
        };
        if a.layouts == Layouts::Both && a.size.is_some() {
            invalid!("--size is ambiguous with --layout both: use --cube-size and --volume-size");
        }
        if a.layouts.volume() && lobe != IblLobe::Ggx {
            invalid!("--lobe {name}: only GGX has a volume indexed by roughness (use --layout cube)");
        }
        let ibl_err = |e: msenv_core::ibl::IblError| crate::Error::Invalid(e.to_string());
        let lambertian = lobe == IblLobe::Lambertian;
        let cube = if a.layouts.cube() {
            let size = a.cube_size.or(a.size).unwrap_or(if lambertian { IRRADIANCE_SIZE } else { CUBE_SIZE });
            let levels = a.levels.unwrap_or(if lambertian { 1 } else { CUBE_LEVELS.min(size.max(1).ilog2() as usize + 1) });
            msenv_core::ibl::IblChain::check(size, lobe, levels).map_err(ibl_err)?;
            Some((size, levels))
        } else {
            if a.levels.is_some() {
                invalid!("--levels is for the cube chain; --layout volume has none");
            }
            None
        };
        let volume = if a.layouts.volume() {
            let size = a.volume_size.or(a.size).unwrap_or(VOLUME_SIZE);
            if !(2..=512).contains(&size) {
                invalid!("volume size {size}: must be 2 to 512");
            }
            let r_min = a.roughness_min.unwrap_or(GGX_VOLUME_R_MIN);
            if !(r_min.is_finite() && r_min > 0.0 && r_min < 1.0) {
                invalid!("--roughness-min {r_min}: must be in (0, 1)");
            }
            let rho_min = a.rho_min.unwrap_or(GGX_VOLUME_RHO_MIN);
            if !(0.0..0.9).contains(&rho_min) {
                invalid!("--rho-min {rho_min}: must be in [0, 0.9)");
            }
            Some((size, RoughnessRadius { kind: GGX_VOLUME_RADIUS, r_min, rho_min }))
        } else {
            if a.roughness_min.is_some() {
                invalid!("--roughness-min is for the GGX volume (--layout volume or both)");
            }
            None
        };
        let ibl = IblPlan { lobe, mapping: a.roughness_mapping, cube, volume };
        Ok(Plan {
            quality: a.quality,
            format: a.format,
            cube_eval,
            volume_eval,
            cube: None,
            volume: None,
            ibl: Some(ibl),
            device: a.device,
        })
    }
}

/// The cube's shininess schedule for `levels` levels of a `size`² chain.
pub fn level_map(size: usize, levels: usize, s_max: f64) -> Result<LevelMap> {
    if levels == 0 || levels > (size.max(1).ilog2() as usize + 1) {
        invalid!("--levels {levels}: a {size}² cube has 1 to {} mip levels", size.max(1).ilog2() + 1);
    }
    check_s_max(s_max)?;
    Ok(LevelMap::resolution_matched(size, levels, s_max))
}

/// The volume's shininess ↔ radius mapping.
pub fn radius_map(kind: RadiusKind, s_max: f64, rho_min: f64) -> Result<RadiusMap> {
    check_s_max(s_max)?;
    if !(0.0..0.9).contains(&rho_min) {
        invalid!("--rho-min {rho_min}: must be in [0, 0.9)");
    }
    Ok(RadiusMap { kind, s_max, rho_min })
}

fn check_s_max(s_max: f64) -> Result<()> {
    if !(s_max.is_finite() && s_max > 1.0 && s_max <= 1e7) {
        invalid!("--shininess-max {s_max}: must be in (1, 1e7]");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_resolve_to_the_defaults_and_bad_values_are_named() {
        let p = Plan::from_options(&BakeOptions::default()).unwrap();
        let d = Plan::defaults(Layouts::Both);
        assert_eq!((p.cube, p.volume, p.cube_eval, p.volume_eval), (d.cube, d.volume, d.cube_eval, d.volume_eval));
        let bad = |o: BakeOptions, what: &str| {
            let e = Plan::from_options(&o).unwrap_err().to_string();
            assert!(e.contains(what), "{e}");
        };
        bad(BakeOptions { size: Some(64), ..Default::default() }, "--size is ambiguous");
        bad(BakeOptions { layouts: Layouts::Cube, levels: Some(20), ..Default::default() }, "--levels 20");
        bad(BakeOptions { shininess_max: Some(0.5), ..Default::default() }, "--shininess-max");
        bad(BakeOptions { rho_min: Some(0.95), ..Default::default() }, "--rho-min");
        bad(BakeOptions { roughness_min: Some(0.3), ..Default::default() }, "--roughness-min is for the GGX volume");
        bad(BakeOptions { device: Device::Gpu, eval: Some(Evaluation::RowKernels), ..Default::default() }, "--eval rows is CPU-only");
        // Domes are Phong's, on either device.
        let ggx = Some(msenv_core::ibl::IblLobe::Ggx);
        bad(BakeOptions { lobe: ggx, layouts: Layouts::Cube, device: Device::Gpu, eval: Some(Evaluation::Domes), ..Default::default() }, "--eval domes is for the Phong lobe");
        bad(BakeOptions { lobe: ggx, layouts: Layouts::Cube, device: Device::Gpu, eval: Some(Evaluation::RowKernels), ..Default::default() }, "--eval rows is CPU-only");
        bad(BakeOptions { lobe: ggx, layouts: Layouts::Cube, eval: Some(Evaluation::Harmonics), ..Default::default() }, "--eval harmonics is for the Phong lobe");
        bad(BakeOptions { device: Device::Gpu, eval: Some(Evaluation::Harmonics), ..Default::default() }, "--eval harmonics is CPU-only");
        let p = Plan::from_options(&BakeOptions { lobe: ggx, layouts: Layouts::Volume, device: Device::Gpu, ..Default::default() }).unwrap();
        assert_eq!((p.device, p.volume_eval), (Device::Gpu, Evaluation::TexelCentres), "a microfacet plan keeps the device asked for");
        assert_eq!(p.ibl.unwrap().volume.unwrap().1.rho_min, GGX_VOLUME_RHO_MIN);
        // The draft quality is the viewer's: smaller maps, the draft filter.
        let q = Plan::at_quality(Layouts::Both, Quality::Draft);
        assert_eq!((q.cube.unwrap().0, q.volume.unwrap().0), (DRAFT_CUBE_SIZE, DRAFT_VOLUME_SIZE));
    }

    #[test]
    fn lobe_and_layout_defaults_and_conflicts() {
        use LayoutChoice as L;
        assert_eq!(lobe_and_layouts(None, None).unwrap(), (None, Layouts::Both));
        assert_eq!(lobe_and_layouts(Some(IblLobe::Ggx), None).unwrap(), (Some(IblLobe::Ggx), Layouts::Cube));
        assert_eq!(lobe_and_layouts(Some(IblLobe::Ggx), Some(L::Both)).unwrap(), (Some(IblLobe::Ggx), Layouts::Both));
        assert_eq!(lobe_and_layouts(None, Some(L::Irradiance)).unwrap(), (Some(IblLobe::Lambertian), Layouts::Cube));
        let e = lobe_and_layouts(Some(IblLobe::Ggx), Some(L::Irradiance)).unwrap_err().to_string();
        assert!(e.contains("cannot hold --lobe ggx"), "{e}");
        let e = lobe_and_layouts(Some(IblLobe::Lambertian), Some(L::Volume)).unwrap_err().to_string();
        assert!(e.contains("no volume layout"), "{e}");
    }

    #[test]
    fn output_names_follow_the_layouts_and_the_lobe() {
        let p = |s: &str| Some(PathBuf::from(s));
        let phong = Plan::from_options(&BakeOptions::default()).unwrap();
        assert_eq!(phong.outputs(Path::new("out/a.ktx2"), true), Outputs { cube: p("out/a.cube.ktx2"), volume: p("out/a.volume.ktx2") });
        let cube = Plan::from_options(&BakeOptions { layouts: Layouts::Cube, ..Default::default() }).unwrap();
        assert_eq!(cube.outputs(Path::new("a.ktx2"), true), Outputs { cube: p("a.ktx2"), volume: None });
        assert_eq!(cube.outputs(Path::new("sunset"), false), Outputs { cube: p("sunset.cube.ktx2"), volume: None });
        let ggx = |layouts| Plan::from_options(&BakeOptions { layouts, lobe: Some(IblLobe::Ggx), ..Default::default() }).unwrap();
        assert_eq!(ggx(Layouts::Both).outputs(Path::new("m"), true), Outputs { cube: p("m.ggx.ktx2"), volume: p("m.ggx-volume.ktx2") });
        assert_eq!(ggx(Layouts::Volume).outputs(Path::new("sunset"), false), Outputs { cube: None, volume: p("sunset.ggx-volume.ktx2") });
        let irr = Plan::from_options(&BakeOptions { layouts: Layouts::Cube, lobe: Some(IblLobe::Lambertian), ..Default::default() }).unwrap();
        assert_eq!(irr.outputs(Path::new("sky"), false).cube, p("sky.irradiance.ktx2"));
    }
}

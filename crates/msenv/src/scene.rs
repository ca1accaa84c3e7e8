//! A scene with its environment ready to shade: the scene file read, the
//! camera overridden where asked, the panorama loaded and baked into the
//! requested layout, or a baked map read from its file.

use crate::bake::{Bars, with_bar};
use crate::error::{Result, invalid};
use crate::defaults::IRRADIANCE_SIZE;
use crate::plan::{BakeOptions, Layouts, Plan, evaluations};
use msenv_core::env::Environment;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::ibl::{IblChain, IblLobe, IblVolume};
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, Map, Volume};
use msenv_core::render::scene::Scene;
use msenv_core::render::shade::Background;
use msenv_core::render::split_sum::{DfgTable, RoughLookup, SplitSum};
use msenv_core::sharp::{RungSchedule, SharpLadder};
use std::path::{Path, PathBuf};

/// What a caller may override in a scene file.
#[derive(Clone, Debug, Default)]
pub struct SceneOverrides {
    pub width: Option<usize>,
    pub height: Option<usize>,
    /// Display exposure (default: the scene's, else automatic).
    pub exposure: Option<f64>,
}

pub struct LoadedScene {
    pub scene: Scene,
    pub env_path: PathBuf,
    /// The panorama, when the scene names one (not for a baked map).
    pub env: Option<Environment>,
    pub exposure: f64,
    /// What the loaders repaired or ignored (repaired normals, NaN texels, …).
    pub warnings: Vec<String>,
}

/// Reads a scene file and its environment.
pub fn load_scene(path: &Path, o: &SceneOverrides) -> Result<LoadedScene> {
    let ls = msenv_io::scene::load_scene(path)?;
    let mut warnings = ls.warnings;
    let mut scene = ls.scene;
    if let Some(w) = o.width {
        scene.camera.width = w;
    }
    if let Some(h) = o.height {
        scene.camera.height = h;
    }
    let (w, h) = (scene.camera.width, scene.camera.height);
    if w == 0 || h == 0 || w > msenv_io::scene::MAX_SIDE || h > msenv_io::scene::MAX_SIDE {
        invalid!("image size {w}×{h}: must be 1…{} on each side", msenv_io::scene::MAX_SIDE);
    }
    let is_map = ls.environment.extension().is_some_and(|e| e.eq_ignore_ascii_case("ktx2"));
    let env = if is_map {
        None
    } else {
        let loaded = msenv_io::load::load_environment(std::slice::from_ref(&ls.environment), &Default::default())?;
        warnings.extend(loaded.warnings);
        Some(loaded.env)
    };
    let exposure = match (o.exposure, ls.exposure, &env) {
        (Some(e), _, _) | (None, Some(e), _) => e,
        (None, None, Some(env)) => msenv_core::metrics::auto_exposure(env),
        (None, None, None) => 1.0,
    };
    if !(exposure > 0.0 && exposure.is_finite()) {
        invalid!("--exposure {exposure}: must be positive");
    }
    scene.exposure = exposure;
    Ok(LoadedScene { scene, env_path: ls.environment, env, exposure, warnings })
}

/// The map to shade with: baked now from the panorama with the default plan
/// for `layout` (the volume for `Both`) and `eval` (`None`: the defaults),
/// or read from the scene's .ktx2 (which must hold `layout` unless `Both`).
pub fn map_for(l: &LoadedScene, layout: Layouts, eval: Option<Evaluation>, bars: &dyn Bars) -> Result<Map> {
    match &l.env {
        None => {
            let m = crate::map::read(&l.env_path)?.0;
            let want = if layout == Layouts::Cube { "cube" } else { "volume" };
            if layout != Layouts::Both && m.name() != want {
                invalid!("{}: holds a {} map, not the requested --layout {want}", l.env_path.display(), m.name());
            }
            Ok(m)
        }
        Some(env) => {
            let layout = if layout == Layouts::Both { Layouts::Volume } else { layout };
            let mut plan = Plan::defaults(layout);
            (plan.cube_eval, plan.volume_eval) = evaluations(eval);
            let ll = env.to_latlong();
            let filter = Filter::new(&ll, plan.quality.params());
            Ok(if let Some((size, map)) = plan.volume {
                Map::Volume(with_bar(bars, Volume::work_units(size), "volume", |p| Volume::bake(&filter, size, map, plan.volume_eval, p)).0)
            } else {
                let (size, map) = plan.cube.expect("a cube or a volume plan");
                Map::Cube(with_bar(bars, CubeChain::work_units(size, map.levels), "cube", |p| CubeChain::bake(&filter, size, map, plan.cube_eval, p)).0)
            })
        }
    }
}

/// What shows where no object is: the panorama (`ll`, its lat-long form)
/// when the scene has one, else the map at its sharpest.
pub fn background<'a>(l: &'a LoadedScene, ll: Option<&'a Image>, map: &'a Map) -> Background<'a> {
    match (&l.env, ll) {
        (Some(_), Some(im)) => Background::LatLong(im),
        _ => Background::Map(map, map.s_max()),
    }
}

/// What a render shades with: a Phong map (the multi-scale map), or the
/// split sum's three maps (a `brdf = "ggx"` scene).
pub enum ShadingMaps {
    Phong(Map),
    SplitSum(SplitSumMaps),
}

/// The GGX map a split-sum render reads: the chain (read at `lod(r)`) or
/// the volume indexed by roughness (one fetch at any r).
pub enum GgxMap {
    Chain(IblChain),
    Volume(IblVolume),
}

/// What a `brdf = "ggx"` scene shades with (`render::split_sum`): the GGX
/// map, the Lambertian irradiance cube (E/π) and the DFG table.
pub struct SplitSumMaps {
    pub specular: GgxMap,
    /// The volume's sharp band (`msenv_core::sharp`), for materials
    /// sharper than the ladder's `r_top`; `None` with a chain, and where no
    /// material is sharper than that.
    pub sharp: Option<SharpLadder>,
    pub irradiance: IblChain,
    pub dfg: DfgTable,
}

impl SplitSumMaps {
    pub fn split_sum(&self) -> SplitSum<'_> {
        let specular: &dyn RoughLookup = match &self.specular {
            GgxMap::Chain(c) => c,
            GgxMap::Volume(v) => v,
        };
        SplitSum { specular, sharp: self.sharp.as_ref(), irradiance: &self.irradiance, dfg: &self.dfg }
    }

    /// The renderer's view of the three (`msenv_gpu::Renderer::new_split_sum`).
    pub fn gpu(&self) -> msenv_gpu::SplitSumRef<'_> {
        let specular = match &self.specular {
            GgxMap::Chain(c) => msenv_gpu::MapRef::GgxCube(c),
            GgxMap::Volume(v) => msenv_gpu::MapRef::GgxVolume(v),
        };
        msenv_gpu::SplitSumRef { specular, sharp: self.sharp.as_ref(), irradiance: &self.irradiance, dfg: &self.dfg }
    }

    /// "ggx volume" or "ggx cube".
    pub fn name(&self) -> &'static str {
        match self.specular {
            GgxMap::Chain(_) => "ggx cube",
            GgxMap::Volume(_) => "ggx volume",
        }
    }
}

/// Bakes the split sum's maps from the scene's panorama with the defaults
/// of `bake --lobe ggx` for `layout` (the volume for `Both`), the
/// Lambertian irradiance cube of `bake --lobe lambertian` and the DFG
/// table of `msenv lut`, all from one pyramid ([`split_sum_maps`]).
pub fn split_sum_maps_for(l: &LoadedScene, layout: Layouts, bars: &dyn Bars) -> Result<SplitSumMaps> {
    let Some(env) = &l.env else {
        invalid!(
            "{}: a brdf = \"ggx\" scene bakes its GGX map, irradiance and DFG table from a panorama; a baked map cannot stand in for it",
            l.env_path.display()
        );
    };
    split_sum_maps(&env.to_latlong(), layout, Quality::Default, None, l.scene.min_roughness(), bars)
}

/// The split sum's maps of a lat-long panorama at a quality: `Default` and
/// `High` bake the `bake --lobe ggx` sizes with that filter; `Draft` the
/// viewer's draft sizes (a 128² chain, a 64³ volume) with the draft filter.
/// With a `baker` the GGX map and the irradiance bake on the GPU (at texel
/// centres, `GpuBaker::bake_ibl`), else on the CPU by the microfacet
/// defaults (rows). With the volume, its sharp ladder too, from the rung
/// at or below `sharpest` (the smallest roughness the maps will be read at,
/// `Scene::min_roughness`; 0 for any), on the CPU ([`sharp_ladder`]).
pub fn split_sum_maps(ll: &Image, layout: Layouts, quality: Quality, baker: Option<&msenv_gpu::bake::GpuBaker>, sharpest: f64, bars: &dyn Bars) -> Result<SplitSumMaps> {
    let layout = if layout == Layouts::Both { Layouts::Volume } else { layout };
    let draft = quality == Quality::Draft;
    let plan = Plan::from_options(&BakeOptions {
        layouts: layout,
        lobe: Some(IblLobe::Ggx),
        quality,
        cube_size: draft.then_some(crate::defaults::DRAFT_CUBE_SIZE),
        volume_size: draft.then_some(crate::defaults::DRAFT_VOLUME_SIZE),
        device: if baker.is_some() { crate::plan::Device::Gpu } else { crate::plan::Device::Cpu },
        ..Default::default()
    })?;
    let ibl = plan.ibl.expect("a microfacet plan");
    if let Some(b) = baker {
        let params = plan.quality.params();
        let eps = Filter::energy_dropped_for(ll, params);
        let g = b.bake_ibl(ll, params, eps, IblLobe::Ggx, ibl.cube.map(|(size, levels)| (size, ibl.mapping, levels)), ibl.volume)?;
        let specular = match (g.volume, g.chain) {
            (Some(v), _) => GgxMap::Volume(v),
            (None, Some(c)) => GgxMap::Chain(c),
            (None, None) => unreachable!("a GGX plan has a chain or a volume"),
        };
        let irr = b.bake_ibl(ll, params, eps, IblLobe::Lambertian, Some((IRRADIANCE_SIZE, ibl.mapping, 1)), None)?;
        let irradiance = irr.chain.expect("the irradiance chain was asked for");
        // The ladder bakes on the CPU, from its own pyramid.
        let sharp = match specular {
            GgxMap::Volume(_) => sharp_ladder(&Filter::new(ll, params), quality, sharpest, bars)?,
            GgxMap::Chain(_) => None,
        };
        return Ok(SplitSumMaps { specular, sharp, irradiance, dfg: DfgTable::standard().clone() });
    }
    let filter = Filter::new(ll, plan.quality.params());
    let err = |e: msenv_core::ibl::IblError| crate::Error::Invalid(e.to_string());
    let specular = match (ibl.volume, ibl.cube) {
        (Some((size, radius)), _) => {
            GgxMap::Volume(with_bar(bars, Volume::work_units(size), "ggx volume", |p| IblVolume::bake(&filter, size, IblLobe::Ggx, radius, plan.volume_eval, p)).0.map_err(err)?)
        }
        (None, Some((size, levels))) => GgxMap::Chain(
            with_bar(bars, IblChain::work_units(size, levels), "ggx", |p| IblChain::bake(&filter, size, IblLobe::Ggx, ibl.mapping, levels, plan.cube_eval, p)).0.map_err(err)?,
        ),
        (None, None) => unreachable!("a GGX plan has a chain or a volume"),
    };
    let irradiance = with_bar(bars, IblChain::work_units(IRRADIANCE_SIZE, 1), "irradiance", |p| {
        IblChain::bake(&filter, IRRADIANCE_SIZE, IblLobe::Lambertian, ibl.mapping, 1, plan.cube_eval, p)
    })
    .0
    .map_err(err)?;
    let sharp = match specular {
        GgxMap::Volume(_) => sharp_ladder(&filter, quality, sharpest, bars)?,
        GgxMap::Chain(_) => None,
    };
    // The DFG table depends on nothing but its size: integrated once per process.
    Ok(SplitSumMaps { specular, sharp, irradiance, dfg: DfgTable::standard().clone() })
}

/// The GGX volume's sharp ladder at a quality: the default schedule's
/// rungs from the one at or below `sharpest` (`RungSchedule::from_roughness`;
/// `None` where no material is sharper than its top), its layers at most
/// `sharp::MAX_WIDTH` wide (the viewer's draft: half that).
pub fn sharp_ladder(filter: &Filter, quality: Quality, sharpest: f64, bars: &dyn Bars) -> Result<Option<SharpLadder>> {
    let Some(schedule) = RungSchedule::DEFAULT.from_roughness(sharpest) else { return Ok(None) };
    let max_width = if quality == Quality::Draft { msenv_core::sharp::MAX_WIDTH / 2 } else { msenv_core::sharp::MAX_WIDTH };
    let src = &filter.pyramid.levels[0];
    let units = SharpLadder::work_units(src.width, src.height, schedule, max_width);
    with_bar(bars, units, "sharp ladder", |p| SharpLadder::bake(filter, schedule, max_width, p)).0.map(Some).map_err(crate::Error::Invalid)
}

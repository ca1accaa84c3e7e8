//! The bake: an environment and a [`Plan`] → the maps, filtered (on the CPU
//! or the GPU) and encoded as KTX2 with their metadata. Deterministic: the
//! same environment and plan give the same bytes.

use crate::error::Result;
use crate::plan::{Device, Plan};
use msenv_core::filter::Filter;
use msenv_core::ibl::{IblChain, IblLobe, IblVolume};
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, Map, Volume};
use msenv_core::progress::{NoProgress, Progress};
use msenv_io::meta::{DIRECTIONS, MapMeta, ShininessMeta};
use std::time::Instant;

/// Where long work reports progress: one counter per piece of work (the CLI
/// draws a bar for each; the bindings and the viewer report nothing). The
/// counter is dropped when its work ends.
pub trait Bars {
    fn bar(&self, units: u64, what: &str) -> Box<dyn Progress + '_>;
}

/// Reports nothing.
pub struct NoBars;
impl Bars for NoBars {
    fn bar(&self, _: u64, _: &str) -> Box<dyn Progress + '_> {
        Box::new(NoProgress)
    }
}

/// Runs `work` under a counter of `units`; its result and seconds.
pub fn with_bar<T>(bars: &dyn Bars, units: u64, what: &str, work: impl FnOnce(&dyn Progress) -> T) -> (T, f64) {
    let bar = bars.bar(units, what);
    let t = Instant::now();
    let out = work(&*bar);
    drop(bar);
    (out, t.elapsed().as_secs_f64())
}

pub struct BakedCube {
    pub chain: CubeChain,
    pub bytes: Vec<u8>,
    pub seconds: f64,
}

pub struct BakedVolume {
    pub volume: Volume,
    pub bytes: Vec<u8>,
    pub seconds: f64,
}

pub struct BakedIblVolume {
    pub volume: IblVolume,
    pub bytes: Vec<u8>,
    pub seconds: f64,
}

pub struct BakedIbl {
    pub chain: IblChain,
    pub bytes: Vec<u8>,
    pub seconds: f64,
}

/// The maps of a plan, filtered and encoded as KTX2.
pub struct Baked {
    pub cube: Option<BakedCube>,
    pub volume: Option<BakedVolume>,
    /// The microfacet chain of a plan with a microfacet lobe.
    pub ibl: Option<BakedIbl>,
    /// The GGX volume indexed by roughness.
    pub ibl_volume: Option<BakedIblVolume>,
    /// The GPU's passes and their times (empty on the CPU).
    pub passes: Vec<msenv_gpu::bake::PassTime>,
}

impl Baked {
    /// The one layout the bake made (the cube when it made both).
    pub fn into_map(self) -> Option<Map> {
        match (self.cube, self.volume) {
            (Some(c), _) => Some(Map::Cube(c.chain)),
            (_, Some(v)) => Some(Map::Volume(v.volume)),
            _ => None,
        }
    }
}

/// Where a bake runs.
pub enum Engine<'a> {
    /// The CPU filter (its pyramid built).
    Cpu(&'a Filter),
    /// The GPU bake, on the lat-long source.
    Gpu(&'a msenv_gpu::bake::GpuBaker<'a>, &'a Image),
}

/// The metadata a map file carries (`msenv info` prints it).
pub fn meta(layout: &str, shininess: ShininessMeta, source: &str, size: (usize, usize), plan: &Plan, energy_dropped: f64) -> MapMeta {
    let eval = if layout == "cube" { plan.cube_eval } else { plan.volume_eval };
    let quantity = match (shininess.is_microfacet().and_then(IblLobe::from_name), layout) {
        (Some(IblLobe::Lambertian), _) => IblLobe::Lambertian.quantity().to_string(),
        (Some(lobe), "cube") => format!("{}; level 0 (r=0) is the source, sampled bilinearly", lobe.quantity()),
        (Some(lobe), _) => format!("{}; r clamped to [r_min, 1]", lobe.quantity()),
        (None, _) => "S(d,s) = (s+1)/(2pi) * integral over d.w>0 of L(w) (d.w)^s dw: linear radiance, the normalised \
                      Phong lobe map; S(N,1) is irradiance/pi"
            .to_string(),
    };
    MapMeta {
        msenv: env!("CARGO_PKG_VERSION").into(),
        layout: layout.into(),
        quantity,
        directions: DIRECTIONS.into(),
        shininess,
        source: source.into(),
        source_size: [size.0, size.1],
        format: plan.format.name().into(),
        quality: plan.quality.name().into(),
        energy_dropped,
        texels_per_sigma: plan.quality.params().texels_per_sigma,
        evaluation: eval.name().into(),
    }
}

/// Filters and encodes every layout of `plan`. `energy_dropped`: the
/// truncation's ε (`Filter::energy_dropped_for`).
pub fn bake_maps(engine: &Engine, energy_dropped: f64, plan: &Plan, source: &str, file_size: (usize, usize), bars: &dyn Bars) -> Result<Baked> {
    let encode_cube = |chain: CubeChain, seconds: f64| {
        let m = meta("cube", ShininessMeta::cube(&chain.map), source, file_size, plan, energy_dropped);
        let bytes = msenv_io::ktx2::cube_bytes(&chain, plan.format, &m);
        BakedCube { chain, bytes, seconds }
    };
    let encode_volume = |volume: Volume, seconds: f64| {
        let m = meta("volume", ShininessMeta::volume(&volume.map), source, file_size, plan, energy_dropped);
        let bytes = msenv_io::ktx2::volume_bytes(&volume, plan.format, &m);
        BakedVolume { volume, bytes, seconds }
    };
    if let Some(ibl) = plan.ibl {
        let Engine::Cpu(filter) = engine else {
            crate::error::invalid!("--lobe {} bakes on the CPU only", ibl.lobe.name());
        };
        let ibl_err = |e: msenv_core::ibl::IblError| crate::Error::Invalid(e.to_string());
        // GGX is read whole (no truncation); Charlie and Lambert drop ε.
        let dropped = if ibl.lobe == IblLobe::Ggx { 0.0 } else { energy_dropped };
        let chain = match ibl.cube {
            Some((size, levels)) => {
                let (chain, seconds) = with_bar(bars, IblChain::work_units(size, levels), ibl.lobe.name(), |p| {
                    IblChain::bake(filter, size, ibl.lobe, ibl.mapping, levels, p)
                });
                let chain = chain.map_err(ibl_err)?;
                let m = meta("cube", ShininessMeta::roughness(&chain), source, file_size, plan, dropped);
                let bytes = msenv_io::ktx2::ibl_bytes(&chain, plan.format, &m);
                Some(BakedIbl { chain, bytes, seconds })
            }
            None => None,
        };
        let volume = match ibl.volume {
            Some((size, radius)) => {
                let (volume, seconds) = with_bar(bars, Volume::work_units(size), "ggx volume", |p| IblVolume::bake(filter, size, ibl.lobe, radius, p));
                let volume = volume.map_err(ibl_err)?;
                let m = meta("volume", ShininessMeta::roughness_volume(&volume), source, file_size, plan, dropped);
                let bytes = msenv_io::ktx2::ibl_volume_bytes(&volume, plan.format, &m);
                Some(BakedIblVolume { volume, bytes, seconds })
            }
            None => None,
        };
        return Ok(Baked { cube: None, volume: None, ibl: chain, ibl_volume: volume, passes: vec![] });
    }
    match engine {
        Engine::Cpu(filter) => {
            let cube = plan.cube.map(|(size, map)| {
                let (chain, seconds) = with_bar(bars, CubeChain::work_units(size, map.levels), "cube", |p| CubeChain::bake(filter, size, map, plan.cube_eval, p));
                encode_cube(chain, seconds)
            });
            let volume = plan.volume.map(|(size, map)| {
                let (volume, seconds) = with_bar(bars, Volume::work_units(size), "volume", |p| Volume::bake(filter, size, map, plan.volume_eval, p));
                encode_volume(volume, seconds)
            });
            Ok(Baked { cube, volume, ibl: None, ibl_volume: None, passes: vec![] })
        }
        Engine::Gpu(baker, ll) => {
            let g = baker.bake(ll, plan.quality.params(), energy_dropped, plan.cube, plan.volume)?;
            let sum = |prefix: &str| -> f64 { g.passes.iter().filter(|p| p.label.starts_with(prefix)).filter_map(|p| p.gpu_ms).sum::<f64>() * 1e-3 };
            let (cube_s, vol_s) = if g.gpu_s.is_some() { (sum("cube"), sum("volume")) } else { (g.wall_s, g.wall_s) };
            Ok(Baked { cube: g.cube.map(|c| encode_cube(c, cube_s)), volume: g.volume.map(|v| encode_volume(v, vol_s)), ibl: None, ibl_volume: None, passes: g.passes })
        }
    }
}

/// Bakes a lat-long environment with `plan`: on the GPU where `plan.device`
/// says so and a `baker` is given (its pipelines compiled once), else on the
/// CPU (building the pyramid); ε chosen as `Filter::new` does.
pub fn bake_latlong(ll: &Image, plan: &Plan, baker: Option<&msenv_gpu::bake::GpuBaker>, source: &str, file_size: (usize, usize), bars: &dyn Bars) -> Result<Baked> {
    let energy = Filter::energy_dropped_for(ll, plan.quality.params());
    match baker.filter(|_| plan.device == Device::Gpu) {
        Some(b) => bake_maps(&Engine::Gpu(b, ll), energy, plan, source, file_size, bars),
        None => {
            let filter = Filter::new(ll, plan.quality.params());
            bake_maps(&Engine::Cpu(&filter), energy, plan, source, file_size, bars)
        }
    }
}

//! The bake: an environment and a [`Plan`] → the maps, filtered (on the CPU
//! or the GPU) and encoded as KTX2 with their metadata. Deterministic: the
//! same environment and plan give the same bytes.

use crate::error::Result;
use crate::plan::{Device, Plan};
use msenv_core::env::Environment;
use msenv_core::filter::Filter;
use msenv_core::ibl::{IblChain, IblLobe, IblVolume};
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, Map, Volume};
use msenv_core::progress::{NoProgress, Progress};
use msenv_io::meta::{DIRECTIONS, MapMeta, ShininessMeta};
use std::path::Path;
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
    let lobe = shininess.is_microfacet().and_then(IblLobe::from_name);
    let mut quantity = match (lobe, layout) {
        (Some(IblLobe::Lambertian), _) => IblLobe::Lambertian.quantity().to_string(),
        (Some(lobe), "cube") => format!("{}; level 0 (r=0) is the source, sampled bicubically (Catmull-Rom)", lobe.quantity()),
        (Some(lobe), _) => format!("{}; r clamped to [r_min, 1]", lobe.quantity()),
        (None, _) => "S(d,s) = (s+1)/(2pi) * integral over d.w>0 of L(w) (d.w)^s dw: linear radiance, the normalised \
                      Phong lobe map; S(N,1) is irradiance/pi"
            .to_string(),
    };
    if layout == "cube" {
        quantity += &format!(
            "; filtered levels of {0}x{0} and less hold the texels whose seamless bilinear fetch best fits that (msenv_core::cube_fit), not point values",
            msenv_core::cube_fit::FIT_FACE
        );
    } else if let Some(a) = match lobe {
        Some(IblLobe::Ggx) => Some(msenv_core::ibl::GGX_VOLUME_SHARPEN),
        Some(_) => None,
        None => shininess.is_microfacet().is_none().then(|| msenv_core::layout::sharpening(eval)),
    } {
        quantity += &format!(
            "; each voxel holds max(0, V - {a}*lap V) of that field V at the voxel centres (lap: the 7-point Laplacian in voxels, the grid's edge clamped), which the trilinear fetch reads back closer to V than V itself (msenv_core::layout::Volume::sharpen_for_trilinear), not point values"
        );
    }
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
        let ibl_err = |e: msenv_core::ibl::IblError| crate::Error::Invalid(e.to_string());
        // GGX is read whole (no truncation); Charlie and Lambert drop ε.
        let dropped = if ibl.lobe == IblLobe::Ggx { 0.0 } else { energy_dropped };
        let encode_chain = |chain: IblChain, seconds: f64| {
            let m = meta("cube", ShininessMeta::roughness(&chain), source, file_size, plan, dropped);
            let bytes = msenv_io::ktx2::ibl_bytes(&chain, plan.format, &m);
            BakedIbl { chain, bytes, seconds }
        };
        let encode_volume = |volume: IblVolume, seconds: f64| {
            let m = meta("volume", ShininessMeta::roughness_volume(&volume), source, file_size, plan, dropped);
            let bytes = msenv_io::ktx2::ibl_volume_bytes(&volume, plan.format, &m);
            BakedIblVolume { volume, bytes, seconds }
        };
        return match engine {
            Engine::Cpu(filter) => {
                let chain = match ibl.cube {
                    Some((size, levels)) => {
                        let (chain, seconds) = with_bar(bars, IblChain::work_units(size, levels), ibl.lobe.name(), |p| {
                            IblChain::bake(filter, size, ibl.lobe, ibl.mapping, levels, plan.cube_eval, p)
                        });
                        Some(encode_chain(chain.map_err(ibl_err)?, seconds))
                    }
                    None => None,
                };
                let volume = match ibl.volume {
                    Some((size, radius)) => {
                        let (volume, seconds) = with_bar(bars, Volume::work_units(size), "ggx volume", |p| IblVolume::bake(filter, size, ibl.lobe, radius, plan.volume_eval, p));
                        Some(encode_volume(volume.map_err(ibl_err)?, seconds))
                    }
                    None => None,
                };
                Ok(Baked { cube: None, volume: None, ibl: chain, ibl_volume: volume, passes: vec![] })
            }
            Engine::Gpu(baker, ll) => {
                let chain = ibl.cube.map(|(size, levels)| (size, ibl.mapping, levels));
                let g = baker.bake_ibl(ll, plan.quality.params(), energy_dropped, ibl.lobe, chain, ibl.volume)?;
                let sum = |volume: bool| -> f64 { g.passes.iter().filter(|p| p.label.contains(" volume ") == volume && !p.label.starts_with("pyramid")).filter_map(|p| p.gpu_ms).sum::<f64>() * 1e-3 };
                // The chain's time: its GPU passes and what the CPU did after (fits, the source level).
                let (cube_s, vol_s) = if g.gpu_s.is_some() { (sum(false) + g.cpu_s, sum(true)) } else { (g.wall_s, g.wall_s) };
                Ok(Baked { cube: None, volume: None, ibl: g.chain.map(|c| encode_chain(c, cube_s)), ibl_volume: g.volume.map(|v| encode_volume(v, vol_s)), passes: g.passes })
            }
        };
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
            let (cube_s, vol_s) = if g.gpu_s.is_some() { (sum("cube") + g.cpu_s, sum("volume")) } else { (g.wall_s, g.wall_s) };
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

/// What [`bake`] did besides its maps, for the caller to report (the CLI
/// prints it; the library prints nothing).
#[derive(Clone, Debug)]
pub struct BakeReport {
    /// Levels of the source's pyramid (the CPU filter's, built for every bake).
    pub pyramid_levels: usize,
    /// Seconds to resample the source to lat-long and build the pyramid.
    pub pyramid_seconds: f64,
    /// The truncation's ε (`Filter::energy_dropped`).
    pub energy_dropped: f64,
    /// The GPU the bake ran on (`Gpu::describe`), when it ran on one.
    pub gpu: Option<String>,
}

/// The whole bake of one environment, as `msenv bake` and the Python
/// `bake` run it: the lat-long source and its pyramid (`Filter::new`), the
/// GPU opened where `plan.device` asks for it (its errors stay
/// [`crate::Error::Gpu`]), every map of the plan filtered and encoded
/// ([`bake_maps`]), and with `dump` every level as EXR and a contact sheet
/// written there ([`crate::dump::dump`], or [`crate::dump::dump_ibl`] for a
/// microfacet plan). Writing the maps is the caller's ([`Plan::outputs`]
/// names the files).
pub fn bake(env: &Environment, plan: &Plan, source: &str, file_size: (usize, usize), dump: Option<&Path>, bars: &dyn Bars) -> Result<(Baked, BakeReport)> {
    let t = Instant::now();
    let ll = env.to_latlong();
    let filter = Filter::new(&ll, plan.quality.params());
    let pyramid_seconds = t.elapsed().as_secs_f64();
    let gpu = match plan.device {
        Device::Gpu => Some(msenv_gpu::Gpu::new()?),
        Device::Cpu => None,
    };
    let baker = gpu.as_ref().map(msenv_gpu::bake::GpuBaker::new).transpose()?;
    let engine = match &baker {
        Some(b) => Engine::Gpu(b, &ll),
        None => Engine::Cpu(&filter),
    };
    let baked = bake_maps(&engine, filter.energy_dropped, plan, source, file_size, bars)?;
    if let Some(dir) = dump {
        match plan.ibl {
            Some(_) => crate::dump::dump_ibl(dir, env, &filter, baked.ibl.as_ref().map(|m| &m.chain), baked.ibl_volume.as_ref().map(|v| &v.volume))?,
            None => crate::dump::dump(dir, env, &filter, baked.cube.as_ref().map(|c| &c.chain), baked.volume.as_ref().map(|v| &v.volume))?,
        }
    }
    Ok((baked, BakeReport::of(&filter, pyramid_seconds, gpu.as_ref().map(|g| g.describe()))))
}

/// [`bake`] given the environment to keep, without a dump: where nothing
/// after the pyramid reads the decoded input (the CPU filter), it is freed
/// as soon as the pyramid holds its texels, so the filtering's peak memory
/// does not hold the input twice. A 1024×512 GGX cube bake's live heap at
/// its peak held the decoded panorama (6 MiB of 37.6, massif) beside the
/// pyramid's copy of it (docs/PERFORMANCE.md, "Peak memory"). On the GPU
/// the lat-long source stays (the GPU bake uploads it), as in [`bake`].
/// The maps are [`bake`]'s, byte for byte.
pub fn bake_owned(env: Environment, plan: &Plan, source: &str, file_size: (usize, usize), bars: &dyn Bars) -> Result<(Baked, BakeReport)> {
    if plan.device == Device::Gpu {
        return bake(&env, plan, source, file_size, None, bars);
    }
    let t = Instant::now();
    let filter = Filter::new(&env.to_latlong(), plan.quality.params());
    drop(env);
    let pyramid_seconds = t.elapsed().as_secs_f64();
    let baked = bake_maps(&Engine::Cpu(&filter), filter.energy_dropped, plan, source, file_size, bars)?;
    Ok((baked, BakeReport::of(&filter, pyramid_seconds, None)))
}

impl BakeReport {
    fn of(filter: &Filter, pyramid_seconds: f64, gpu: Option<String>) -> Self {
        BakeReport { pyramid_levels: filter.pyramid.levels.len(), pyramid_seconds, energy_dropped: filter.energy_dropped, gpu }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{BakeOptions, Layouts};
    use msenv_core::ibl::IblLobe;

    /// A small lat-long with structure (a bright blob on a gradient).
    fn sky() -> Environment {
        let (w, h) = (64, 32);
        let mut im = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let blob = if (x as i64 - 20).abs() < 3 && (y as i64 - 10).abs() < 3 { 40.0 } else { 0.0 };
                im.data[y * w + x] = [0.2 + y as f32 / h as f32 + blob, 0.5, 0.1 + x as f32 / w as f32];
            }
        }
        Environment::LatLong(im)
    }

    #[test]
    fn bake_is_bake_maps_on_the_cpu_filter_and_dumps_either_kind() {
        let env = sky();
        let tmp = std::env::temp_dir().join(format!("msenv-bake-test-{}", std::process::id()));
        for lobe in [None, Some(IblLobe::Ggx)] {
            let o = BakeOptions { layouts: Layouts::Both, cube_size: Some(16), volume_size: Some(8), levels: Some(3), lobe, ..Default::default() };
            let plan = Plan::from_options(&o).unwrap();
            let dir = tmp.join(lobe.map_or("phong", |l| l.name()));
            std::fs::create_dir_all(&dir).unwrap();
            let (baked, report) = bake(&env, &plan, "sky", (64, 32), Some(&dir), &NoBars).unwrap();
            let ll = env.to_latlong();
            let filter = Filter::new(&ll, plan.quality.params());
            let want = bake_maps(&Engine::Cpu(&filter), filter.energy_dropped, &plan, "sky", (64, 32), &NoBars).unwrap();
            assert_eq!((report.pyramid_levels, report.energy_dropped, report.gpu.is_none()), (filter.pyramid.levels.len(), filter.energy_dropped, true));
            let bytes = |b: &Baked| {
                [b.cube.as_ref().map(|c| c.bytes.clone()), b.volume.as_ref().map(|c| c.bytes.clone()), b.ibl.as_ref().map(|c| c.bytes.clone()), b.ibl_volume.as_ref().map(|c| c.bytes.clone())]
            };
            assert_eq!(bytes(&baked), bytes(&want));
            // The owned bake (the CLI's, freeing the input early) makes the same files.
            let (owned, owned_report) = bake_owned(env.clone(), &plan, "sky", (64, 32), &NoBars).unwrap();
            assert_eq!(bytes(&owned), bytes(&want));
            assert_eq!((owned_report.pyramid_levels, owned_report.energy_dropped, owned_report.gpu.is_none()), (filter.pyramid.levels.len(), filter.energy_dropped, true));
            let made = bytes(&baked).iter().filter(|b| b.is_some()).count();
            assert_eq!(made, 2, "{lobe:?}: a cube and a volume");
            assert!(dir.join("contact_sheet.png").is_file(), "{lobe:?}: the dump");
            let prefix = if lobe.is_some() { "ggx_level_0_" } else { "cube_level_0_" };
            let names: Vec<String> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
            assert!(names.iter().any(|n| n.starts_with(prefix)) && names.iter().any(|n| n == "source.exr"), "{lobe:?}: {names:?}");
        }
        let _ = std::fs::remove_dir_all(&tmp);
    }
}

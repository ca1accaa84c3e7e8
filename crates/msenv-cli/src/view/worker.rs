//! The bake worker: bakes and map reads off the window's thread, newest job first.

use super::ViewLayout;
use crate::common::QualityArg;
use anyhow::{Result, anyhow};
use msenv::{Device as BakeDevice, Layouts, Map, NoBars, Plan, bake_latlong};
use msenv::scene::ShadingMaps;
use msenv_core::filter::Quality;
use msenv_core::image::Image;
use msenv_core::render::material::Brdf;
use msenv_gpu::Gpu;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender};
use std::time::Instant;

/// What a bake makes: the Phong map (`plan`), or the split sum's three
/// maps for a `brdf = "ggx"` view (baked on the CPU).
pub(super) enum Recipe {
    Phong(Plan),
    SplitSum(Layouts, Quality),
}

/// What the panel says the maps are.
pub(super) fn describe(maps: &ShadingMaps) -> String {
    match maps {
        ShadingMaps::Phong(Map::Volume(v)) => format!("volume {}³", v.size),
        ShadingMaps::Phong(Map::Cube(c)) => format!("cube {}² × {}", c.size, c.levels.len()),
        ShadingMaps::SplitSum(m) => match &m.specular {
            msenv::scene::GgxMap::Volume(v) => format!("ggx volume {}³ + irradiance + DFG", v.size),
            msenv::scene::GgxMap::Chain(c) => format!("ggx cube {}² × {} + irradiance + DFG", c.size, c.levels.len()),
        },
    }
}

fn layouts(layout: ViewLayout) -> Layouts {
    match layout {
        ViewLayout::Volume => Layouts::Volume,
        ViewLayout::Cube => Layouts::Cube,
    }
}

/// The bake settings of a viewer quality (the library's, draft included).
pub(super) fn plan_for(layout: ViewLayout, quality: QualityArg, device: BakeDevice) -> Result<Plan> {
    let plan = Plan::at_quality(layouts(layout), quality.quality());
    Ok(if device == BakeDevice::Gpu { plan.on_gpu() } else { plan })
}

/// What a view of this BRDF, layout and quality bakes.
pub(super) fn recipe_for(brdf: Brdf, layout: ViewLayout, quality: QualityArg, device: BakeDevice) -> Result<Recipe> {
    Ok(match brdf {
        Brdf::Phong => Recipe::Phong(plan_for(layout, quality, device)?),
        Brdf::Ggx => Recipe::SplitSum(layouts(layout), quality.quality()),
    })
}

/// A finished bake from the worker.
pub(super) struct BakeDone {
    pub(super) serial: u64,
    /// The maps, and the environment to show behind them when it changes.
    pub(super) result: Result<(ShadingMaps, Option<Arc<Image>>), String>,
    pub(super) seconds: f64,
    pub(super) frame: Option<usize>,
}

/// What the worker is asked to do.
pub(super) enum Job {
    /// Bake this lat-long environment; with `background`, send it back as
    /// the new background too (a video frame).
    Env { serial: u64, env: Arc<Image>, plan: Recipe, frame: Option<usize>, background: bool },
    /// Load a panorama file, then bake it.
    File { serial: u64, path: PathBuf, plan: Recipe, frame: Option<usize> },
    /// Read a precomputed map.
    Map { serial: u64, path: PathBuf, frame: Option<usize> },
}

/// Bakes on the GPU when a Phong `plan` says so (with the pipelines
/// compiled once, in `baker`), else on the CPU.
pub(super) fn bake_env(baker: Option<&msenv_gpu::bake::GpuBaker>, ll: &Image, recipe: &Recipe) -> Result<ShadingMaps> {
    Ok(match recipe {
        Recipe::Phong(plan) => ShadingMaps::Phong(bake_latlong(ll, plan, baker, "viewer", (ll.width, ll.height), &NoBars)?.into_map().ok_or_else(|| anyhow!("the bake made no map"))?),
        // The split sum's maps bake by rows on the CPU (see render.rs: the
        // GPU's texel-centre GGX bake is unmeasured on hardware); the whole
        // sharp ladder, since the panel's slider takes any roughness.
        Recipe::SplitSum(layout, quality) => ShadingMaps::SplitSum(msenv::scene::split_sum_maps(ll, *layout, *quality, None, 0.0, &NoBars)?),
    })
}

pub(super) fn gpu_baker(gpu: &'static Gpu, device: BakeDevice) -> Result<Option<msenv_gpu::bake::GpuBaker<'static>>> {
    match device {
        BakeDevice::Gpu => Ok(Some(msenv_gpu::bake::GpuBaker::new(gpu).map_err(|e| anyhow!("GPU bake: {e}"))?)),
        BakeDevice::Cpu => Ok(None),
    }
}

pub(super) fn worker(baker: Option<msenv_gpu::bake::GpuBaker<'static>>, jobs: Receiver<Job>, done: Sender<BakeDone>) {
    let baker = baker.as_ref();
    while let Ok(mut job) = jobs.recv() {
        // Only the newest request matters: skip those superseded meanwhile.
        while let Ok(newer) = jobs.try_recv() {
            job = newer;
        }
        let t = Instant::now();
        let (serial, frame, result) = match job {
            Job::Env { serial, env, plan, frame, background } => (serial, frame, bake_env(baker, &env, &plan).map(|m| (m, background.then_some(env)))),
            Job::File { serial, path, plan, frame } => {
                let r = msenv_io::load::load_environment(std::slice::from_ref(&path), &Default::default())
                    .map_err(anyhow::Error::from)
                    .and_then(|l| {
                        let ll = l.env.to_latlong().into_owned();
                        bake_env(baker, &ll, &plan).map(|m| (m, Some(Arc::new(ll))))
                    });
                (serial, frame, r)
            }
            Job::Map { serial, path, frame } => {
                (serial, frame, msenv::map::read_map(&path).map(|m| (ShadingMaps::Phong(m), None)).map_err(anyhow::Error::from))
            }
        };
        let msg = BakeDone { serial, result: result.map_err(|e| format!("{e:#}")), seconds: t.elapsed().as_secs_f64(), frame };
        if done.send(msg).is_err() {
            return;
        }
    }
}


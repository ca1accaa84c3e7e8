//! The bake worker: bakes and map reads off the window's thread, newest job first.

use super::ViewLayout;
use crate::common::QualityArg;
use anyhow::{Result, anyhow};
use msenv::{Device as BakeDevice, Layouts, Map, NoBars, Plan, bake_latlong};
use msenv_core::image::Image;
use msenv_gpu::Gpu;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender};
use std::time::Instant;

/// The bake settings of a viewer quality (the library's, draft included).
pub(super) fn plan_for(layout: ViewLayout, quality: QualityArg, device: BakeDevice) -> Result<Plan> {
    let l = match layout {
        ViewLayout::Volume => Layouts::Volume,
        ViewLayout::Cube => Layouts::Cube,
    };
    let plan = Plan::at_quality(l, quality.quality());
    Ok(if device == BakeDevice::Gpu { plan.on_gpu() } else { plan })
}

/// A finished bake from the worker.
pub(super) struct BakeDone {
    pub(super) serial: u64,
    /// The map, and the environment to show behind it when it changes.
    pub(super) result: Result<(Map, Option<Arc<Image>>), String>,
    pub(super) seconds: f64,
    pub(super) frame: Option<usize>,
}

/// What the worker is asked to do.
pub(super) enum Job {
    /// Bake this lat-long environment; with `background`, send it back as
    /// the new background too (a video frame).
    Env { serial: u64, env: Arc<Image>, plan: Plan, frame: Option<usize>, background: bool },
    /// Load a panorama file, then bake it.
    File { serial: u64, path: PathBuf, plan: Plan, frame: Option<usize> },
    /// Read a precomputed map.
    Map { serial: u64, path: PathBuf, frame: Option<usize> },
}

/// Bakes on the GPU when `plan` says so (with the pipelines compiled once,
/// in `baker`), else on the CPU.
pub(super) fn bake_env(baker: Option<&msenv_gpu::bake::GpuBaker>, ll: &Image, plan: &Plan) -> Result<Map> {
    bake_latlong(ll, plan, baker, "viewer", (ll.width, ll.height), &NoBars)?.into_map().ok_or_else(|| anyhow!("the bake made no map"))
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
                (serial, frame, msenv::map::read_map(&path).map(|m| (m, None)).map_err(anyhow::Error::from))
            }
        };
        let msg = BakeDone { serial, result: result.map_err(|e| format!("{e:#}")), seconds: t.elapsed().as_secs_f64(), frame };
        if done.send(msg).is_err() {
            return;
        }
    }
}


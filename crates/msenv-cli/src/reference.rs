//! `msenv reference`: brute force per G-buffer pixel over every texel.

use crate::common::Bar;
use crate::scene_env::{self, SceneArgs};
use anyhow::{Result, bail};
use clap::ValueEnum;
use msenv_core::render::brute::{Model, Reference, render_reference};
use msenv_core::render::raster::GBuffer;
use msenv_core::render::shade::sample_latlong_bilinear;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum RefModel {
    /// The prefilterable model integrated exactly (isolates the map's error).
    Exact,
    /// The paper's Phong model: both integrals over the upper hemisphere.
    Phong,
    /// Energy-normalised Phong: N·ω inside the specular lobe.
    Modified,
}

impl RefModel {
    pub fn model(self) -> Model {
        match self {
            RefModel::Exact => Model::Exact,
            RefModel::Phong => Model::Phong,
            RefModel::Modified => Model::Modified,
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Output: .exr (linear, with a display .png beside it) or .png.
    #[arg(short, long)]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value_t = RefModel::Exact)]
    pub model: RefModel,
    /// Also write the G-buffer the reference integrated.
    #[arg(long)]
    pub gbuffer: Option<PathBuf>,
}

pub fn run(a: Args) -> Result<()> {
    let l = scene_env::load_scene(&a.scene)?;
    let Some(env) = &l.env else {
        bail!("{}: the reference integrates the captured panorama; a baked map cannot stand in for it", l.env_path.display());
    };
    let t = Instant::now();
    let g = GBuffer::new(&l.scene);
    let t_g = t.elapsed().as_secs_f64();
    let reference = Reference::new(env);
    let ll = env.to_latlong();
    let bg = |d: msenv_core::DVec3| sample_latlong_bilinear(&ll, d);
    let bar = Bar::new(g.height as u64, &format!("{} ref", a.model.model().name()));
    let t1 = Instant::now();
    let img = render_reference(&l.scene, &g, &reference, a.model.model(), &bg, &bar);
    bar.finish();
    let dt = t1.elapsed().as_secs_f64();
    let inputs = vec![a.scene.scene.clone(), l.env_path.clone()];
    let written = scene_env::write_outputs(&a.out, &img, l.exposure, &inputs)?;
    if let Some(dir) = &a.gbuffer {
        scene_env::write_gbuffer(dir, &g)?;
    }
    let (w, h) = env.width_height();
    eprintln!(
        "msenv: {} reference of {} covered pixels over {}×{} texels in {dt:.2} s ({} threads; G-buffer {t_g:.3} s) → {}",
        a.model.model().name(),
        g.covered(),
        w,
        h,
        rayon::current_num_threads(),
        written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    );
    Ok(())
}

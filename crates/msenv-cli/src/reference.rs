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
    /// glTF metallic-roughness, the full GGX microfacet integral (D,
    /// height-correlated Smith V, Schlick F, Lambertian diffuse): the truth
    /// the split sum approximates.
    Ggx,
    /// The split sum with exact parts (exact GGX prefilter integral, exact
    /// DFG integrals): isolates the maps' own error.
    SplitSum,
}

impl RefModel {
    pub fn model(self) -> Model {
        match self {
            RefModel::Exact => Model::Exact,
            RefModel::Phong => Model::Phong,
            RefModel::Modified => Model::Modified,
            RefModel::Ggx => Model::Ggx,
            RefModel::SplitSum => Model::SplitSum,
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
    /// The integral (default: `exact` for a Phong scene, `ggx` for a
    /// `brdf = "ggx"` one).
    #[arg(long, value_enum)]
    pub model: Option<RefModel>,
    /// Also write the G-buffer the reference integrated.
    #[arg(long)]
    pub gbuffer: Option<PathBuf>,
}

pub fn run(a: Args) -> Result<()> {
    let l = scene_env::load_scene(&a.scene)?;
    let Some(env) = &l.env else {
        bail!("{}: the reference integrates the captured panorama; a baked map cannot stand in for it", l.env_path.display());
    };
    let model = a.model.map_or(Model::default_for(l.scene.brdf), RefModel::model);
    if model.is_microfacet() != (l.scene.brdf == msenv_core::render::material::Brdf::Ggx) {
        eprintln!(
            "msenv: note: --model {} on a brdf = \"{}\" scene reads kd and ks as {} and the {}",
            model.name(),
            l.scene.brdf.name(),
            if model.is_microfacet() { "c_diff and F0" } else { "the Phong kd and ks" },
            if model.is_microfacet() { "shininess as perceptual roughness (one conversion)" } else { "roughness as shininess (one conversion)" }
        );
    }
    let t = Instant::now();
    let g = GBuffer::new(&l.scene);
    let t_g = t.elapsed().as_secs_f64();
    let reference = Reference::new(env);
    let ll = env.to_latlong();
    let bg = |d: msenv_core::DVec3| sample_latlong_bilinear(&ll, d);
    let bar = Bar::new(g.height as u64, &format!("{} ref", model.name()));
    let t1 = Instant::now();
    let img = render_reference(&l.scene, &g, &reference, model, &bg, &bar);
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
        model.name(),
        g.covered(),
        w,
        h,
        rayon::current_num_threads(),
        written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    );
    Ok(())
}

//! A scene with its environment ready to shade: the panorama loaded and
//! baked into the requested layout, or a baked map read from its file.

use crate::bake::Plan;
use crate::common::{self, Bar, LayoutArg};
use anyhow::{Result, bail};
use msenv_core::env::Environment;
use msenv_core::filter::Filter;
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, Volume};
use msenv_core::render::scene::Scene;
use msenv_core::render::shade::{Background, Lookup};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub enum Map {
    Volume(Volume),
    Cube(CubeChain),
}

impl Map {
    /// A baked map file (.ktx2).
    pub fn read(path: &Path) -> Result<Map> {
        Ok(match msenv_io::ktx2::read_map(path)?.0 {
            msenv_io::ktx2::Map::Cube(c) => Map::Cube(c),
            msenv_io::ktx2::Map::Volume(v) => Map::Volume(v),
        })
    }

    /// The one layout a bake made (the cube when it made both).
    pub fn from_baked(b: crate::bake::Baked) -> Result<Map> {
        match (b.cube, b.volume) {
            (Some(c), _) => Ok(Map::Cube(c.chain)),
            (_, Some(v)) => Ok(Map::Volume(v.volume)),
            _ => bail!("the bake made no map"),
        }
    }

    pub fn lookup(&self) -> &dyn Lookup {
        match self {
            Map::Volume(v) => v,
            Map::Cube(c) => c,
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            Map::Volume(_) => "volume",
            Map::Cube(_) => "cube",
        }
    }
    pub fn s_max(&self) -> f64 {
        match self {
            Map::Volume(v) => v.map.s_max,
            Map::Cube(c) => c.map.s_max,
        }
    }
    pub fn gpu(&self) -> msenv_gpu::MapRef<'_> {
        match self {
            Map::Volume(v) => msenv_gpu::MapRef::Volume(v),
            Map::Cube(c) => msenv_gpu::MapRef::Cube(c),
        }
    }
}

/// Scene overrides shared by `render` and `reference`.
#[derive(clap::Args, Clone, Debug)]
pub struct SceneArgs {
    /// Scene file (TOML; see the README).
    pub scene: PathBuf,
    /// Override the camera's image width.
    #[arg(long)]
    pub width: Option<usize>,
    /// Override the camera's image height.
    #[arg(long)]
    pub height: Option<usize>,
    /// Display exposure for the PNG (default: the scene's, else automatic).
    #[arg(long)]
    pub exposure: Option<f64>,
}

pub struct Loaded {
    pub scene: Scene,
    pub env_path: PathBuf,
    /// The panorama, when the scene names one (not for a baked map).
    pub env: Option<Environment>,
    pub exposure: f64,
}

pub fn load_scene(a: &SceneArgs) -> Result<Loaded> {
    let t = Instant::now();
    let ls = msenv_io::scene::load_scene(&a.scene)?;
    for w in &ls.warnings {
        eprintln!("msenv: warning: {w}");
    }
    let mut scene = ls.scene;
    if let Some(w) = a.width {
        scene.camera.width = w;
    }
    if let Some(h) = a.height {
        scene.camera.height = h;
    }
    let (w, h) = (scene.camera.width, scene.camera.height);
    if w == 0 || h == 0 || w > msenv_io::scene::MAX_SIDE || h > msenv_io::scene::MAX_SIDE {
        bail!("image size {w}×{h}: must be 1…{} on each side", msenv_io::scene::MAX_SIDE);
    }
    let is_map = ls.environment.extension().is_some_and(|e| e.eq_ignore_ascii_case("ktx2"));
    let env = if is_map {
        None
    } else {
        let loaded = msenv_io::load::load_environment(std::slice::from_ref(&ls.environment), &Default::default())?;
        for w in &loaded.warnings {
            eprintln!("msenv: warning: {w}");
        }
        Some(loaded.env)
    };
    let exposure = match (a.exposure, ls.exposure, &env) {
        (Some(e), _, _) | (None, Some(e), _) => e,
        (None, None, Some(env)) => msenv_core::metrics::auto_exposure(env),
        (None, None, None) => 1.0,
    };
    if !(exposure > 0.0 && exposure.is_finite()) {
        bail!("--exposure {exposure}: must be positive");
    }
    scene.exposure = exposure;
    eprintln!(
        "msenv: scene {}: {} object(s), {} triangles, {}×{}, loaded in {:.3} s",
        a.scene.display(),
        scene.objects.len(),
        scene.triangle_count(),
        w,
        h,
        t.elapsed().as_secs_f64()
    );
    Ok(Loaded { scene, env_path: ls.environment, env, exposure })
}

/// The map to shade with: baked now from the panorama with the default plan
/// for `layout` (and `eval`), or read from the scene's .ktx2.
pub fn map_for(l: &Loaded, layout: LayoutArg, eval: common::EvalArg) -> Result<(Map, f64)> {
    let t = Instant::now();
    match &l.env {
        None => {
            let m = Map::read(&l.env_path)?;
            if layout != LayoutArg::Both && m.name() != layout_name(layout) {
                bail!("{}: holds a {} map, not the requested --layout {}", l.env_path.display(), m.name(), layout_name(layout));
            }
            Ok((m, t.elapsed().as_secs_f64()))
        }
        Some(env) => {
            let layout = if layout == LayoutArg::Both { LayoutArg::Volume } else { layout };
            let mut plan = Plan::defaults(layout)?;
            let (ce, ve) = eval.evaluations();
            plan.cube_eval = ce;
            plan.volume_eval = ve;
            let ll = env.to_latlong();
            let filter = Filter::new(&ll, plan.quality.params());
            let m = if let Some((size, map)) = plan.volume {
                let bar = Bar::new(Volume::work_units(size), "volume");
                let v = Volume::bake(&filter, size, map, plan.volume_eval, &bar);
                bar.finish();
                Map::Volume(v)
            } else {
                let (size, map) = plan.cube.unwrap();
                let bar = Bar::new(CubeChain::work_units(size, map.levels), "cube");
                let c = CubeChain::bake(&filter, size, map, plan.cube_eval, &bar);
                bar.finish();
                Map::Cube(c)
            };
            let dt = t.elapsed().as_secs_f64();
            eprintln!("msenv: baked the {} map from {} in {dt:.2} s", m.name(), l.env_path.display());
            Ok((m, dt))
        }
    }
}

pub fn layout_name(l: LayoutArg) -> &'static str {
    match l {
        LayoutArg::Cube => "cube",
        _ => "volume",
    }
}

/// What shows where no object is.
pub fn background<'a>(l: &'a Loaded, ll: Option<&'a Image>, map: &'a Map) -> Background<'a> {
    match (&l.env, ll) {
        (Some(_), Some(im)) => Background::LatLong(im),
        _ => Background::Map(map.lookup(), map.s_max()),
    }
}

/// Writes `im` as linear EXR at `path` (if it ends in .exr) and as a
/// display PNG beside it (or at `path` if it ends in .png).
pub fn write_outputs(path: &Path, im: &Image, exposure: f64, inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let mut written = vec![];
    let png = match ext.as_str() {
        "exr" => {
            common::check_not_input(path, inputs)?;
            msenv_io::save::write_exr(path, im)?;
            written.push(path.to_path_buf());
            path.with_extension("png")
        }
        "png" => path.to_path_buf(),
        _ => bail!("{}: output must end in .exr (linear, plus a .png beside it) or .png", path.display()),
    };
    common::check_not_input(&png, inputs)?;
    let rgb: Vec<u8> = im.data.iter().flat_map(|p| p.map(|v| msenv_core::metrics::to_8bit(v as f64, exposure))).collect();
    msenv_io::save::write_png_rgb8(&png, im.width, im.height, &rgb)?;
    written.push(png);
    Ok(written)
}

/// Writes the G-buffer: N, V, kd, ks, shininess (s in the first channel)
/// and mask as EXR.
pub fn write_gbuffer(dir: &Path, g: &msenv_core::render::raster::GBuffer) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", dir.display()))?;
    let im = |data: Vec<[f32; 3]>| Image { width: g.width, height: g.height, data };
    msenv_io::save::write_exr(&dir.join("N.exr"), &im(g.n.clone()))?;
    msenv_io::save::write_exr(&dir.join("V.exr"), &im(g.v.clone()))?;
    msenv_io::save::write_exr(&dir.join("kd.exr"), &im(g.kd.clone()))?;
    msenv_io::save::write_exr(&dir.join("ks.exr"), &im(g.ks.clone()))?;
    msenv_io::save::write_exr(&dir.join("shininess.exr"), &im(g.s.iter().map(|&s| [s, s, s]).collect()))?;
    msenv_io::save::write_exr(&dir.join("mask.exr"), &im(g.mask.iter().map(|&m| [m, m, m]).collect()))?;
    Ok(())
}

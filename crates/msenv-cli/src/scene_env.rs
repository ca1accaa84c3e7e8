//! The command line's side of scenes: their arguments, the library's
//! loading and baking with progress and summary lines, and the outputs
//! (`write_outputs`, `write_gbuffer`).

use crate::common::{self, LayoutArg, TermBars};
use anyhow::{Result, bail};
use msenv::Map;
use msenv::scene::{LoadedScene, SceneOverrides};
use msenv_core::image::Image;
use std::path::{Path, PathBuf};
use std::time::Instant;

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

/// The scene the command line names, with its environment (the library's
/// `load_scene`), warnings and a summary line printed.
pub fn load_scene(a: &SceneArgs) -> Result<LoadedScene> {
    let t = Instant::now();
    let l = msenv::scene::load_scene(&a.scene, &SceneOverrides { width: a.width, height: a.height, exposure: a.exposure })?;
    for w in &l.warnings {
        eprintln!("msenv: warning: {w}");
    }
    eprintln!(
        "msenv: scene {}: {} object(s), {} triangles, {}×{}, loaded in {:.3} s",
        a.scene.display(),
        l.scene.objects.len(),
        l.scene.triangle_count(),
        l.scene.camera.width,
        l.scene.camera.height,
        t.elapsed().as_secs_f64()
    );
    Ok(l)
}

/// The map to shade with (the library's `map_for`), with progress bars and
/// a line saying what was baked; and its seconds.
pub fn map_for(l: &LoadedScene, layout: LayoutArg, eval: common::EvalArg) -> Result<(Map, f64)> {
    let t = Instant::now();
    let m = msenv::scene::map_for(l, layout.layouts(), eval.evaluation(), &TermBars)?;
    let dt = t.elapsed().as_secs_f64();
    if l.env.is_some() {
        eprintln!("msenv: baked the {} map from {} in {dt:.2} s", m.name(), l.env_path.display());
    }
    Ok((m, dt))
}

pub fn layout_name(l: LayoutArg) -> &'static str {
    match l {
        LayoutArg::Cube => "cube",
        _ => "volume",
    }
}

pub use msenv::scene::background;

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
    let rgb = msenv_core::metrics::to_rgb8(&im.data, exposure);
    msenv_io::save::write_png_rgb8(&png, im.width, im.height, &rgb)?;
    written.push(png);
    Ok(written)
}

/// Writes the G-buffer: N, V, kd, ks, shininess (s in the first channel),
/// roughness (perceptual r) and mask as EXR.
pub fn write_gbuffer(dir: &Path, g: &msenv_core::render::raster::GBuffer) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", dir.display()))?;
    let im = |data: Vec<[f32; 3]>| Image { width: g.width, height: g.height, data };
    msenv_io::save::write_exr(&dir.join("N.exr"), &im(g.n.clone()))?;
    msenv_io::save::write_exr(&dir.join("V.exr"), &im(g.v.clone()))?;
    msenv_io::save::write_exr(&dir.join("kd.exr"), &im(g.kd.clone()))?;
    msenv_io::save::write_exr(&dir.join("ks.exr"), &im(g.ks.clone()))?;
    msenv_io::save::write_exr(&dir.join("shininess.exr"), &im(g.s.iter().map(|&s| [s, s, s]).collect()))?;
    msenv_io::save::write_exr(&dir.join("roughness.exr"), &im(g.r.iter().map(|&r| [r, r, r]).collect()))?;
    msenv_io::save::write_exr(&dir.join("mask.exr"), &im(g.mask.iter().map(|&m| [m, m, m]).collect()))?;
    Ok(())
}

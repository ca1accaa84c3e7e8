//! What the command line names: a scene, a panorama, a sequence, a model.

use anyhow::{Result, bail};
use msenv_core::render::scene::{Object, Scene};
use std::path::{Path, PathBuf};

/// The inputs, sorted out.
pub(crate) struct Inputs {
    pub(crate) scene: PathBuf,
    /// The embedded demo assets written for this run (removed at exit).
    pub(crate) temp: Option<PathBuf>,
    pub(crate) panorama: Option<PathBuf>,
    pub(crate) sequence: Option<msenv_io::seq::Sequence>,
    /// A 360° video, played live (`super::video`).
    pub(crate) video: Option<PathBuf>,
    pub(crate) model: Option<PathBuf>,
}

pub(crate) fn classify(inputs: &[PathBuf]) -> Result<Inputs> {
    let mut out = Inputs { scene: PathBuf::new(), temp: None, panorama: None, sequence: None, video: None, model: None };
    let mut scene = None;
    for p in inputs {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "toml" => {
                if scene.replace(p.clone()).is_some() {
                    bail!("{}: one scene at a time", p.display());
                }
            }
            "obj" | "gltf" | "glb" => out.model = Some(p.clone()),
            _ if msenv_io::video::is_video(p) => {
                if !p.is_file() {
                    bail!("{}: no such file", p.display());
                }
                out.video = Some(p.clone())
            }
            _ if msenv_io::seq::is_sequence(p) => out.sequence = Some(msenv_io::seq::resolve(p)?),
            _ => {
                if !p.exists() {
                    bail!("{}: no such file", p.display());
                }
                out.panorama = Some(p.clone());
            }
        }
    }
    out.scene = match scene {
        Some(s) => s,
        None => {
            let dir = std::env::temp_dir().join(format!("msenv-view-{}", std::process::id()));
            out.temp = Some(dir.clone());
            crate::demo::write_assets(&dir)?
        }
    };
    Ok(out)
}

/// Replaces the scene's objects with one model, framed by the camera.
pub(crate) fn put_model(scene: &mut Scene, path: &Path) -> Result<()> {
    let m = msenv_io::mesh::load_model(path)?;
    for w in &m.warnings {
        eprintln!("msenv: warning: {w}");
    }
    let (lo, hi) = m.mesh.bounds();
    let centre = 0.5 * (lo + hi);
    let radius = (0.5 * (hi - lo).length()).max(1e-6);
    let fov = match scene.camera.projection {
        msenv_core::render::scene::Projection::Perspective { fov_y_deg } => fov_y_deg,
        _ => 40.0,
    };
    let dir = (scene.camera.position - scene.camera.target).try_normalize().unwrap_or(glam::Vec3::Z);
    scene.camera.target = centre;
    scene.camera.position = centre + dir * (1.3 * radius / (0.5 * fov.to_radians()).sin());
    scene.objects = vec![Object { mesh: m.mesh, material: m.material.map(|p| p.material()).unwrap_or_default() }];
    Ok(())
}


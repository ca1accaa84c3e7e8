//! `msenv web OUT [SCENE | MODEL PANORAMA]`: a self-contained static viewer
//! for the browser — the page and the three.js bundle built from `web/`
//! (embedded here, so a Rust build needs no npm), the scene as
//! `scene.json` (the format `web/INTEGRATION.md` states), both maps as
//! `msenv bake` writes them, each object as a world-space glTF binary, the
//! shininess textures, and the panorama when it is a Radiance .hdr (the
//! background). `--serve` serves the folder on localhost.

use crate::common;
use crate::scene_env::{self, SceneArgs};
use crate::view::inputs::{classify, put_model};
use anyhow::{Context, Result, bail};
use msenv::{Layouts, NoBars, Plan, bake_latlong};
use msenv_core::env::Environment;
use msenv_core::render::material::{Colour, ShininessSource, Texture};
use serde_json::json;
use std::path::{Component, Path, PathBuf};

/// The built viewer (`web/dist/viewer`, kept in step with its sources by
/// `npm run check-dist` in CI).
const VIEWER_HTML: &[u8] = include_bytes!("../../../web/dist/viewer/index.html");
const VIEWER_JS: &[u8] = include_bytes!("../../../web/dist/viewer/viewer.js");

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The folder to write (created; files msenv writes there are replaced).
    pub out: PathBuf,
    /// A scene (.toml), or a model (.obj, .gltf, .glb) and/or a panorama.
    /// Omitted: the demo's bunny under the embedded sunset.
    pub inputs: Vec<PathBuf>,
    /// Display exposure (default: the scene's, else automatic).
    #[arg(long)]
    pub exposure: Option<f64>,
    /// Then serve the folder on http://127.0.0.1:PORT until interrupted.
    #[arg(long)]
    pub serve: bool,
    /// Port for --serve (0: any free one; the URL is printed).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Only serve an existing folder (no writing).
    #[arg(long, requires = "serve")]
    pub no_write: bool,
}

pub fn run(a: Args) -> Result<()> {
    if !a.no_write {
        write(&a)?;
    }
    if a.serve {
        serve(&a.out, a.port)?;
    }
    Ok(())
}

/// A material colour for the viewer: a constant, or (textures are not in
/// scene.json version 1) the texture's mean, said once.
fn colour(c: &Colour, what: &str, warn: &mut Vec<String>) -> [f32; 3] {
    match c {
        Colour::Const(v) => *v,
        Colour::Texture(t) => {
            warn.push(format!("{what} is a texture; the web viewer shows its mean colour"));
            mean(t)
        }
    }
}

fn mean(t: &Texture) -> [f32; 3] {
    let n = t.data.len().max(1) as f64;
    let mut m = [0.0f64; 3];
    for p in &t.data {
        for k in 0..3 {
            m[k] += p[k] as f64 / n;
        }
    }
    m.map(|v| v as f32)
}

fn write(a: &Args) -> Result<()> {
    let inputs = classify(&a.inputs)?;
    if inputs.sequence.is_some() {
        bail!("msenv web shows one environment; for a sequence use msenv view or render --sequence");
    }
    let result = write_from(a, &inputs);
    if let Some(dir) = &inputs.temp {
        let _ = std::fs::remove_dir_all(dir);
    }
    result
}

fn write_from(a: &Args, inputs: &crate::view::inputs::Inputs) -> Result<()> {
    let sa = SceneArgs { scene: inputs.scene.clone(), width: None, height: None, exposure: a.exposure };
    let mut l = scene_env::load_scene(&sa)?;
    if let Some(m) = &inputs.model {
        put_model(&mut l.scene, m)?;
    }
    if let Some(p) = &inputs.panorama {
        let loaded = msenv_io::load::load_environment(std::slice::from_ref(p), &Default::default())?;
        for w in &loaded.warnings {
            eprintln!("msenv: warning: {w}");
        }
        if a.exposure.is_none() {
            l.exposure = msenv_core::metrics::auto_exposure(&loaded.env);
        }
        l.env = Some(loaded.env);
        l.env_path = p.clone();
    }
    let out = &a.out;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let mut sources: Vec<PathBuf> = a.inputs.clone();
    sources.push(l.env_path.clone());
    let put = |name: &str, bytes: &[u8]| -> Result<()> {
        let p = out.join(name);
        common::check_not_input(&p, &sources)?;
        msenv_io::save::atomic_write(&p, bytes)?;
        Ok(())
    };
    put("index.html", VIEWER_HTML)?;
    put("viewer.js", VIEWER_JS)?;

    // The maps: baked with the `bake` defaults (what `render` bakes for a
    // panorama), or the scene's own .ktx2.
    let stem = l.env_path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "env".into());
    let mut env = serde_json::Map::new();
    match &l.env {
        Some(e) => {
            let ll = e.to_latlong();
            let plan = Plan::defaults(Layouts::Both);
            let t = std::time::Instant::now();
            let baked = bake_latlong(&ll, &plan, None, &l.env_path.display().to_string(), (ll.width, ll.height), &NoBars)?;
            eprintln!("msenv: baked both maps of {} in {:.2} s", l.env_path.display(), t.elapsed().as_secs_f64());
            if let Some(c) = &baked.cube {
                put(&format!("{stem}.cube.ktx2"), &c.bytes)?;
                env.insert("cube".into(), json!(format!("{stem}.cube.ktx2")));
            }
            if let Some(v) = &baked.volume {
                put(&format!("{stem}.volume.ktx2"), &v.bytes)?;
                env.insert("volume".into(), json!(format!("{stem}.volume.ktx2")));
            }
            let is_hdr = l.env_path.extension().is_some_and(|x| x.eq_ignore_ascii_case("hdr"));
            if is_hdr && matches!(e, Environment::LatLong(_)) {
                let bytes = std::fs::read(&l.env_path).with_context(|| format!("{}: cannot read", l.env_path.display()))?;
                put(&format!("{stem}.hdr"), &bytes)?;
                env.insert("background".into(), json!(format!("{stem}.hdr")));
            } else {
                eprintln!("msenv: the background is the map itself (the web viewer shows Radiance .hdr lat-long panoramas only)");
            }
        }
        None => {
            let (map, _) = msenv::map::read(&l.env_path)?;
            let name = format!("{stem}.{}.ktx2", map.name());
            let bytes = std::fs::read(&l.env_path).with_context(|| format!("{}: cannot read", l.env_path.display()))?;
            put(&name, &bytes)?;
            env.insert(map.name().into(), json!(name));
        }
    }
    env.insert("layout".into(), json!(if env.contains_key("volume") { "volume" } else { "cube" }));
    env.insert("rotation_deg".into(), json!(l.scene.env_rotation_deg));
    env.insert("exposure".into(), json!(l.exposure));

    // Objects: world-space meshes (the scene's transforms applied, normals
    // and texture coordinates as the renderer uses them) and materials.
    let mut warnings = vec![];
    let mut objects = vec![];
    for (i, o) in l.scene.objects.iter().enumerate() {
        let mesh_name = format!("object{i}.glb");
        put(&mesh_name, &msenv_io::glb::mesh_glb(&o.mesh, &format!("object {i}")))?;
        let mut m = serde_json::Map::new();
        m.insert("kd".into(), json!(colour(&o.material.kd, &format!("object {i}: kd"), &mut warnings)));
        m.insert("ks".into(), json!(colour(&o.material.ks, &format!("object {i}: ks"), &mut warnings)));
        match &o.material.shininess {
            ShininessSource::Const(s) => {
                m.insert("shininess".into(), json!(s));
            }
            ShininessSource::Exponential { texture, min, max } => {
                // The texture holds g (linear); 8-bit PNG, as the scene's own.
                let g: Vec<u8> = texture.data.iter().flat_map(|p| {
                    let v = (p[0].clamp(0.0, 1.0) * 255.0).round() as u8;
                    [v, v, v]
                }).collect();
                let name = format!("shininess{i}.png");
                let p = out.join(&name);
                common::check_not_input(&p, &sources)?;
                msenv_io::save::write_png_rgb8(&p, texture.width, texture.height, &g)?;
                m.insert("shininess_map".into(), json!({ "file": name, "min": min, "max": max }));
            }
            ShininessSource::Direct(t) | ShininessSource::Roughness(t) => {
                let s = o.material.shininess.at(glam::Vec2::new(0.5, 0.5));
                warnings.push(format!(
                    "object {i}: its shininess comes from a {}×{} texture of s or roughness, which scene.json version 1 cannot hold; the web viewer shows s = {s:.1} (the texture's centre)",
                    t.width, t.height
                ));
                m.insert("shininess".into(), json!(s));
            }
        }
        objects.push(json!({ "mesh": mesh_name, "material": m }));
    }
    for w in &warnings {
        eprintln!("msenv: warning: {w}");
    }
    let cam = &l.scene.camera;
    let mut camera = json!({
        "position": cam.position.to_array(),
        "target": cam.target.to_array(),
        "up": cam.up.to_array(),
        "width": cam.width,
        "height": cam.height,
    });
    match cam.projection {
        msenv_core::render::scene::Projection::Perspective { fov_y_deg } => {
            camera["kind"] = json!("perspective");
            camera["fov_y_deg"] = json!(fov_y_deg);
        }
        msenv_core::render::scene::Projection::Orthographic { view_height } => {
            camera["kind"] = json!("orthographic");
            camera["view_height"] = json!(view_height);
        }
    }
    let scene = json!({ "msenv_web": 1, "camera": camera, "environment": env, "objects": objects });
    put("scene.json", serde_json::to_string_pretty(&scene)?.as_bytes())?;
    eprintln!("msenv: wrote the web viewer to {} (serve it: msenv web {} --serve --no-write)", out.display(), out.display());
    Ok(())
}

/// The file under `root` a request path names, if it names one there (no
/// `..`, no absolute paths, no links out of the folder).
fn resolve(root: &Path, url: &str) -> Option<PathBuf> {
    let path = url.split(['?', '#']).next().unwrap_or("");
    let rel = Path::new(path.trim_start_matches('/'));
    if rel.components().any(|c| !matches!(c, Component::Normal(_))) {
        return None;
    }
    let mut p = root.join(rel);
    if p.is_dir() {
        p = p.join("index.html");
    }
    let canon = p.canonicalize().ok()?;
    canon.starts_with(root.canonicalize().ok()?).then_some(canon)
}

fn content_type(p: &Path) -> &'static str {
    match p.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "js" => "text/javascript; charset=utf-8",
        "json" => "application/json",
        "png" => "image/png",
        _ => "application/octet-stream",
    }
}

/// Serves `root` over HTTP on 127.0.0.1 (GET and HEAD of its files) until
/// the process is interrupted. A small, well-kept server (tiny_http) is
/// enough: the page is static and the traffic is one browser's.
fn serve(root: &Path, port: u16) -> Result<()> {
    if !root.join("index.html").is_file() {
        bail!("{}: no index.html to serve (write it first: msenv web {})", root.display(), root.display());
    }
    let server = tiny_http::Server::http(("127.0.0.1", port)).map_err(|e| anyhow::anyhow!("cannot listen on 127.0.0.1:{port}: {e}"))?;
    let addr = server.server_addr().to_ip().map(|a| a.port()).unwrap_or(port);
    eprintln!("msenv: serving {} at http://127.0.0.1:{addr}/ (Ctrl-C stops)", root.display());
    for req in server.incoming_requests() {
        let ok_method = matches!(req.method(), tiny_http::Method::Get | tiny_http::Method::Head);
        let found = if ok_method { resolve(root, req.url()) } else { None };
        let resp = match (ok_method, found.and_then(|p| std::fs::read(&p).ok().map(|b| (p, b)))) {
            (false, _) => tiny_http::Response::from_string("method not allowed").with_status_code(405).boxed(),
            (true, None) => tiny_http::Response::from_string("not found").with_status_code(404).boxed(),
            (true, Some((p, bytes))) => {
                let h = tiny_http::Header::from_bytes(&b"Content-Type"[..], content_type(&p).as_bytes()).expect("a valid header");
                tiny_http::Response::from_data(bytes).with_header(h).boxed()
            }
        };
        let _ = req.respond(resp);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_stay_inside_the_folder() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("index.html"), "x").unwrap();
        std::fs::write(d.path().join("a.json"), "{}").unwrap();
        assert_eq!(resolve(d.path(), "/").unwrap().file_name().unwrap(), "index.html");
        assert!(resolve(d.path(), "/a.json?x=1").is_some());
        for bad in ["/../etc/passwd", "/./a.json/..", "//etc/passwd", "/missing.js", "/%2e%2e/x"] {
            assert!(resolve(d.path(), bad).is_none(), "{bad}");
        }
    }
}

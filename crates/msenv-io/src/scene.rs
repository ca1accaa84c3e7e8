//! Scene files (TOML). Every key is checked: an unknown key, a missing file
//! or a bad value is an error naming the scene file and the key.
//!
//! ```toml
//! brdf = "phong"           # optional, before any table: "phong" (default) or "ggx"
//! [camera]                 # kind = "perspective" (fov_y_deg) or "orthographic" (view_height)
//! kind = "perspective"
//! position = [0, 0.5, 3]
//! target = [0, 0, 0]
//! up = [0, 1, 0]
//! fov_y_deg = 40
//! width = 640
//! height = 480
//! [environment]            # a panorama or a baked map (.ktx2); rotation about +Y
//! file = "env.hdr"
//! rotation_deg = 0
//! exposure = 1.0           # optional; default: auto (log-average to 0.18)
//! [[object]]               # builtin "sphere" | "plane" | "torus", or .obj / .gltf / .glb
//! mesh = "sphere"
//! translate = [0, 0, 0]
//! scale = 1.0              # or [sx, sy, sz]
//! rotate_deg = [0, 0, 0]   # about X, then Y, then Z
//! [object.material]        # each value a constant or { file = "…" }
//! kd = [0.05, 0.05, 0.05]
//! ks = [0.9, 0.9, 0.9]
//! shininess = 200          # or shininess_map = { file = "rough.png", min = 1, max = 2048 }
//!                          # or roughness = 0.3 | { file = "rough.png" } (glTF perceptual roughness)
//! ```
//!
//! With `brdf = "ggx"` the materials are glTF metallic-roughness, shaded by
//! the GGX split sum (`render::split_sum`), each value a constant or
//! `{ file = "…" }`:
//!
//! ```toml
//! [object.material]
//! base_color = [0.9, 0.6, 0.2]   # glTF's default 1; a texture is sRGB (PNG/JPEG) or linear
//! metallic = 1.0                 # default 1; a texture's first channel, linear
//! roughness = 0.3                # default 1; a texture's first channel, linear
//! ```
//!
//! A glTF model brings its own metallic-roughness material; keys given here
//! replace its values. A Phong scene may give `base_color` and `metallic`
//! in place of kd and ks (kd = base·(1 − m), ks = 0.04 + (base − 0.04)·m).
//!
//! Paths are relative to the scene file. A PNG/JPEG shininess map value
//! `g ∈ [0,1]` (linear, not sRGB-decoded) means `s = min·(max/min)^g`; an
//! EXR/HDR shininess map holds `s` itself. Colour textures are sRGB-decoded
//! (PNG/JPEG) or linear (EXR/HDR).

use crate::error::{Error, Result};
use crate::mesh::{load_model, texture_from_image};
use glam::Vec3;
use msenv_core::render::material::{Brdf, Colour, Material, MetallicRoughness, ShininessSource};
use msenv_core::render::mesh::{Mesh, model_matrix};
use msenv_core::render::scene::{Camera, Object, Projection, Scene};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Texture images larger than this are refused before decoding.
pub const MAX_TEXTURE_PIXELS: u64 = 1 << 26;

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub brdf: Option<String>,
    pub camera: CameraFile,
    pub environment: EnvFile,
    #[serde(default, rename = "object")]
    pub objects: Vec<ObjectFile>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    #[serde(default = "perspective")]
    pub kind: String,
    pub position: [f32; 3],
    #[serde(default)]
    pub target: [f32; 3],
    #[serde(default = "y_up")]
    pub up: [f32; 3],
    pub fov_y_deg: Option<f32>,
    pub view_height: Option<f32>,
    #[serde(default = "default_width")]
    pub width: usize,
    #[serde(default = "default_height")]
    pub height: usize,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct EnvFile {
    pub file: PathBuf,
    #[serde(default)]
    pub rotation_deg: f64,
    pub exposure: Option<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    pub mesh: String,
    #[serde(default)]
    pub translate: [f32; 3],
    #[serde(default = "one")]
    pub scale: Scale,
    #[serde(default)]
    pub rotate_deg: [f32; 3],
    /// Tessellation of a builtin (1 = default: the sphere has 16 k triangles).
    #[serde(default = "one_usize")]
    pub detail: usize,
    pub material: Option<MaterialFile>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(untagged)]
pub enum Scale {
    Uniform(f32),
    Axes([f32; 3]),
}

#[derive(Deserialize, Debug, Clone)]
#[serde(untagged)]
pub enum ColourValue {
    Grey(f32),
    Rgb([f32; 3]),
    Texture(TextureRef),
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct TextureRef {
    pub file: PathBuf,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(untagged)]
pub enum ScalarValue {
    Number(f64),
    Texture(TextureRef),
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ShininessMap {
    pub file: PathBuf,
    pub min: Option<f64>,
    pub max: Option<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct MaterialFile {
    pub kd: Option<ColourValue>,
    pub ks: Option<ColourValue>,
    pub shininess: Option<f64>,
    pub shininess_map: Option<ShininessMap>,
    pub roughness: Option<ScalarValue>,
    pub base_color: Option<ColourValue>,
    pub metallic: Option<ScalarValue>,
}

fn perspective() -> String {
    "perspective".into()
}
fn y_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_width() -> usize {
    640
}
fn default_height() -> usize {
    480
}
fn one() -> Scale {
    Scale::Uniform(1.0)
}
fn one_usize() -> usize {
    1
}

/// A scene read from a file, with its environment still to load.
pub struct LoadedScene {
    pub scene: Scene,
    /// The environment file (a panorama or a baked .ktx2), resolved.
    pub environment: PathBuf,
    /// The exposure the file asks for (None: choose automatically).
    pub exposure: Option<f64>,
    pub warnings: Vec<String>,
}

/// Largest `detail` of a builtin mesh: 8 makes a 1 M-triangle sphere; the
/// tessellation grows as detail², so an unbounded value is an allocation
/// bomb in a one-line scene.
pub const MAX_DETAIL: usize = 8;

/// Largest image side accepted for a render (a 16k frame).
pub const MAX_SIDE: usize = 16384;

pub fn parse_scene(text: &str, path: &Path) -> Result<SceneFile> {
    toml::from_str(text).map_err(|e| Error::file(path, format!("bad scene file: {}", e.to_string().trim_end())))
}

pub fn load_scene(path: &Path) -> Result<LoadedScene> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, format!("cannot read scene: {e}")))?;
    let file = parse_scene(&text, path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    build_scene(&file, base, path)
}

/// Builds a scene from its parsed file; `base` resolves relative paths and
/// `path` names the scene in errors.
pub fn build_scene(file: &SceneFile, base: &Path, path: &Path) -> Result<LoadedScene> {
    let bad = |key: &str, msg: String| Error::file(path, format!("{key}: {msg}"));
    let c = &file.camera;
    let projection = match c.kind.as_str() {
        "perspective" => {
            if c.view_height.is_some() {
                return Err(bad("camera.view_height", "only for kind = \"orthographic\"".into()));
            }
            let f = c.fov_y_deg.unwrap_or(40.0);
            if !(f > 0.0 && f < 179.0) {
                return Err(bad("camera.fov_y_deg", format!("{f} is not in (0, 179)")));
            }
            Projection::Perspective { fov_y_deg: f }
        }
        "orthographic" => {
            if c.fov_y_deg.is_some() {
                return Err(bad("camera.fov_y_deg", "only for kind = \"perspective\"".into()));
            }
            let h = c.view_height.unwrap_or(2.0);
            if !(h > 0.0 && h.is_finite()) {
                return Err(bad("camera.view_height", format!("{h} must be positive")));
            }
            Projection::Orthographic { view_height: h }
        }
        k => return Err(bad("camera.kind", format!("\"{k}\" is neither \"perspective\" nor \"orthographic\""))),
    };
    if c.width == 0 || c.height == 0 || c.width > MAX_SIDE || c.height > MAX_SIDE {
        return Err(bad("camera.width/height", format!("{}×{} is not within 1…{MAX_SIDE}", c.width, c.height)));
    }
    let (pos, tgt, up) = (Vec3::from(c.position), Vec3::from(c.target), Vec3::from(c.up));
    if !(pos.is_finite() && tgt.is_finite() && up.is_finite()) || (tgt - pos).length() < 1e-9 {
        return Err(bad("camera", "position and target must be finite and distinct".into()));
    }
    if (tgt - pos).normalize().cross(up).length() < 1e-6 {
        return Err(bad("camera.up", "is parallel to the view direction".into()));
    }
    let camera = Camera { position: pos, target: tgt, up, projection, width: c.width, height: c.height };
    let brdf = match file.brdf.as_deref() {
        None => Brdf::Phong,
        Some(b) => Brdf::from_name(b).ok_or_else(|| bad("brdf", format!("\"{b}\" is neither \"phong\" nor \"ggx\"")))?,
    };
    let env = &file.environment;
    let environment = base.join(&env.file);
    if !environment.is_file() {
        return Err(bad("environment.file", format!("{} does not exist", environment.display())));
    }
    if let Some(e) = env.exposure
        && !(e > 0.0 && e.is_finite())
    {
        return Err(bad("environment.exposure", format!("{e} must be positive")));
    }
    if file.objects.is_empty() {
        return Err(bad("object", "the scene has no [[object]]".into()));
    }
    let mut objects = vec![];
    let mut warnings = vec![];
    for (i, o) in file.objects.iter().enumerate() {
        let key = |k: &str| format!("object[{i}].{k}");
        if o.detail > MAX_DETAIL {
            return Err(bad(&key("detail"), format!("{} is more than {MAX_DETAIL} (a builtin's triangles grow as detail²)", o.detail)));
        }
        let (mut mesh, file_mat) = match Mesh::builtin(&o.mesh, o.detail) {
            Some(m) => (m, None),
            None => {
                let p = base.join(&o.mesh);
                if !p.is_file() {
                    return Err(bad(&key("mesh"), format!("\"{}\" is not a builtin (sphere, plane, torus) and {} does not exist", o.mesh, p.display())));
                }
                let m = load_model(&p)?;
                warnings.extend(m.warnings);
                (m.mesh, m.material)
            }
        };
        let scale = match o.scale {
            Scale::Uniform(s) => [s; 3],
            Scale::Axes(a) => a,
        };
        if scale.iter().any(|s| !(s.is_finite() && *s != 0.0)) {
            return Err(bad(&key("scale"), format!("{scale:?} must be finite and non-zero")));
        }
        let material = match &o.material {
            Some(mf) => material(mf, brdf, file_mat.as_ref(), base, &|k, m| bad(&key(&format!("material.{k}")), m))?,
            None => match (file_mat, brdf) {
                (Some(pbr), _) => pbr.material(),
                (None, Brdf::Ggx) => MetallicRoughness::default().material(),
                (None, Brdf::Phong) => Material::default(),
            },
        };
        if material_uses_texture(&material) {
            mesh.ensure_uvs();
        }
        mesh.transform(model_matrix(o.translate, o.rotate_deg, scale));
        objects.push(Object { mesh, material });
    }
    let scene = Scene { camera, objects, env_rotation_deg: env.rotation_deg, exposure: env.exposure.unwrap_or(1.0), brdf };
    Ok(LoadedScene { scene, environment, exposure: env.exposure, warnings })
}

fn material_uses_texture(m: &Material) -> bool {
    m.kd.is_textured() || m.ks.is_textured() || m.shininess.is_textured()
}

fn is_8bit_image(p: &Path) -> bool {
    matches!(p.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref(), Some("png" | "jpg" | "jpeg"))
}

fn material(mf: &MaterialFile, brdf: Brdf, from_file: Option<&MetallicRoughness>, base: &Path, bad: &dyn Fn(&str, String) -> Error) -> Result<Material> {
    let colour = |v: &ColourValue, k: &str| -> Result<Colour> {
        Ok(match v {
            ColourValue::Grey(g) => Colour::Const([*g; 3]),
            ColourValue::Rgb(c) => Colour::Const(*c),
            ColourValue::Texture(t) => {
                let p = base.join(&t.file);
                Colour::Texture(texture_from_image(crate::load::load_image(&p, MAX_TEXTURE_PIXELS).map_err(|e| bad(k, e.to_string()))?))
            }
        })
        .and_then(|c| match &c {
            Colour::Const(v) if v.iter().any(|x| !(x.is_finite() && *x >= 0.0)) => Err(bad(k, format!("{v:?} must be finite and ≥ 0"))),
            _ => Ok(c),
        })
    };
    // A number in [0, 1] or a data texture (first channel, not sRGB-decoded).
    let unit = |v: &ScalarValue, k: &str| -> Result<std::result::Result<f64, msenv_core::render::material::Texture>> {
        match v {
            ScalarValue::Number(x) if (0.0..=1.0).contains(x) => Ok(Ok(*x)),
            ScalarValue::Number(x) => Err(bad(k, format!("{x} is not in [0, 1]"))),
            ScalarValue::Texture(t) => {
                let p = base.join(&t.file);
                Ok(Err(texture_from_image(crate::load::load_data_image(&p, MAX_TEXTURE_PIXELS).map_err(|e| bad(k, e.to_string()))?)))
            }
        }
    };
    let roughness = |v: &ScalarValue| -> Result<ShininessSource> {
        Ok(match unit(v, "roughness")? {
            Ok(r) => ShininessSource::roughness(r),
            Err(t) => ShininessSource::Roughness(t),
        })
    };
    let pbr_given = mf.base_color.is_some() || mf.metallic.is_some();
    if pbr_given && (mf.kd.is_some() || mf.ks.is_some()) {
        let k = if mf.kd.is_some() { "kd" } else { "ks" };
        return Err(bad(k, "give kd and ks, or base_color and metallic, not both".into()));
    }
    // The roughness, in a GGX scene or a Phong one, read once.
    let pbr = |with_roughness: bool| -> Result<MetallicRoughness> {
        let mut m = from_file.cloned().unwrap_or_default();
        if let Some(v) = &mf.base_color {
            m.base = colour(v, "base_color")?;
            // In a GGX scene F0 and the diffuse albedo cannot exceed 1 (a
            // Phong scene's kd and ks may, as they always could).
            if brdf == Brdf::Ggx
                && let Colour::Const(b) = m.base
                && b.iter().any(|x| *x > 1.0)
            {
                return Err(bad("base_color", format!("{b:?} must be in [0, 1] (it is an albedo and F0)")));
            }
        }
        if let Some(v) = &mf.metallic {
            m.metallic = match unit(v, "metallic")? {
                Ok(x) => Colour::Const([x as f32; 3]),
                Err(t) => Colour::Texture(t),
            };
        }
        if with_roughness && let Some(v) = &mf.roughness {
            m.roughness = roughness(v)?;
        }
        Ok(m)
    };
    if brdf == Brdf::Ggx {
        for (given, k) in [(mf.kd.is_some(), "kd"), (mf.ks.is_some(), "ks"), (mf.shininess.is_some(), "shininess"), (mf.shininess_map.is_some(), "shininess_map")] {
            if given {
                return Err(bad(k, "a brdf = \"ggx\" scene's materials give base_color, metallic and roughness".into()));
            }
        }
        return Ok(pbr(true)?.material());
    }
    let mut m = match (pbr_given, from_file) {
        // The roughness is read below, as a Phong scene reads it.
        (true, _) => pbr(false)?.material(),
        (false, Some(f)) => f.material(),
        (false, None) => Material::default(),
    };
    if let Some(v) = &mf.kd {
        m.kd = colour(v, "kd")?;
    }
    if let Some(v) = &mf.ks {
        m.ks = colour(v, "ks")?;
    }
    let given = [mf.shininess.is_some(), mf.shininess_map.is_some(), mf.roughness.is_some()].iter().filter(|&&b| b).count();
    if given > 1 {
        return Err(bad("shininess", "give one of shininess, shininess_map and roughness".into()));
    }
    if let Some(s) = mf.shininess {
        if !(s >= 0.0 && s.is_finite()) {
            return Err(bad("shininess", format!("{s} must be ≥ 0")));
        }
        m.shininess = ShininessSource::Const(s);
    }
    if let Some(r) = &mf.roughness {
        m.shininess = match unit(r, "roughness")? {
            // A constant stays a constant shininess (one uniform, no texture).
            Ok(x) => ShininessSource::Const(msenv_core::shininess::PerceptualRoughness(x).shininess().0),
            Err(t) => ShininessSource::Roughness(t),
        };
    }
    if let Some(sm) = &mf.shininess_map {
        let p = base.join(&sm.file);
        if is_8bit_image(&p) {
            let (lo, hi) = (sm.min.unwrap_or(1.0), sm.max.unwrap_or(2048.0));
            if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
                return Err(bad("shininess_map", format!("min = {lo}, max = {hi}: need 0 < min ≤ max")));
            }
            let tex = texture_from_image(crate::load::load_data_image(&p, MAX_TEXTURE_PIXELS).map_err(|e| bad("shininess_map", e.to_string()))?);
            m.shininess = ShininessSource::Exponential { texture: tex, min: lo, max: hi };
        } else {
            if sm.min.is_some() || sm.max.is_some() {
                return Err(bad("shininess_map", format!("{} holds s itself: min and max apply to 8-bit maps only", p.display())));
            }
            m.shininess = ShininessSource::Direct(texture_from_image(crate::load::load_image(&p, MAX_TEXTURE_PIXELS).map_err(|e| bad("shininess_map", e.to_string()))?));
        }
    }
    Ok(m)
}

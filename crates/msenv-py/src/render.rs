//! Scenes (a TOML path, or built in Python), the fast-path render, the
//! G-buffer, the brute-force references and `compare`.

use crate::arrays::{self, floats, image_array, rgb_array, scalar_array, texture};
use crate::maps::{PyMap, eval_of, layouts_of};
use crate::run::{err, io_err, run, value_err, warn_all};
use glam::{Vec2, Vec3};
use msenv::scene::{LoadedScene, SceneOverrides};
use msenv_core::image::Image;
use msenv_core::layout::Map;
use msenv_core::render::brute::{Model, Reference, render_reference};
use msenv_core::render::material::{Brdf, Colour, Material, MetallicRoughness, ShininessSource, Texture};
use msenv_core::render::mesh::{Mesh, model_matrix};
use msenv_core::render::raster::GBuffer;
use msenv_core::render::scene::{Camera, Object, Projection, Scene};
use msenv_core::render::shade::{Background, FastModel, Shading, render_cpu, render_cpu_with, sample_latlong_bilinear};
use numpy::{PyArrayDescrMethods, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::PathBuf;

/// A scene ready to shade, and the map it brings (a Map object given as its
/// environment).
pub struct Ready {
    pub l: LoadedScene,
    pub map: Option<Py<PyMap>>,
}

fn get<'py>(o: &Bound<'py, PyAny>, name: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    let v = o.getattr(name).map_err(|_| value_err(format!("scene: {} has no attribute {name:?}", o.get_type().name().map(|n| n.to_string()).unwrap_or_default())))?;
    Ok(if v.is_none() { None } else { Some(v) })
}

fn vec3(o: &Bound<'_, PyAny>, key: &str) -> PyResult<Vec3> {
    let v: Vec<f32> = o.extract().map_err(|_| value_err(format!("{key}: expected three numbers")))?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        return Err(value_err(format!("{key}: expected three finite numbers, got {v:?}")));
    }
    Ok(Vec3::new(v[0], v[1], v[2]))
}

fn num(o: &Bound<'_, PyAny>, key: &str) -> PyResult<f64> {
    let v: f64 = o.extract().map_err(|_| value_err(format!("{key}: expected a number")))?;
    if !v.is_finite() {
        return Err(value_err(format!("{key}: {v} is not finite")));
    }
    Ok(v)
}

fn camera(c: &Bound<'_, PyAny>, o: &SceneOverrides) -> PyResult<Camera> {
    let position = vec3(&get(c, "position")?.ok_or_else(|| value_err("camera.position: required"))?, "camera.position")?;
    let target = match get(c, "target")? {
        Some(t) => vec3(&t, "camera.target")?,
        None => Vec3::ZERO,
    };
    let up = match get(c, "up")? {
        Some(t) => vec3(&t, "camera.up")?,
        None => Vec3::Y,
    };
    let projection = match get(c, "view_height")? {
        Some(h) => {
            let h = num(&h, "camera.view_height")? as f32;
            if h <= 0.0 {
                return Err(value_err(format!("camera.view_height: {h} must be positive")));
            }
            Projection::Orthographic { view_height: h }
        }
        None => {
            let f = match get(c, "fov_y_deg")? {
                Some(f) => num(&f, "camera.fov_y_deg")? as f32,
                None => 40.0,
            };
            if !(f > 0.0 && f < 179.0) {
                return Err(value_err(format!("camera.fov_y_deg: {f} is not in (0, 179)")));
            }
            Projection::Perspective { fov_y_deg: f }
        }
    };
    let dim = |k: &str, d: usize| -> PyResult<usize> {
        match get(c, k)? {
            Some(v) => v.extract().map_err(|_| value_err(format!("camera.{k}: expected an integer"))),
            None => Ok(d),
        }
    };
    let width = o.width.map_or_else(|| dim("width", 640), Ok)?;
    let height = o.height.map_or_else(|| dim("height", 480), Ok)?;
    let max = msenv_io::scene::MAX_SIDE;
    if width == 0 || height == 0 || width > max || height > max {
        return Err(value_err(format!("camera.width/height: {width}×{height} is not within 1…{max}")));
    }
    if (target - position).length() < 1e-9 {
        return Err(value_err("camera: position and target must be distinct"));
    }
    if (target - position).normalize().cross(up).length() < 1e-6 {
        return Err(value_err("camera.up: is parallel to the view direction"));
    }
    Ok(Camera { position, target, up, projection, width, height })
}

fn colour(v: &Bound<'_, PyAny>, key: &str) -> PyResult<Colour> {
    if let Ok(g) = v.extract::<f32>() {
        if !(g.is_finite() && g >= 0.0) {
            return Err(value_err(format!("{key}: {g} must be finite and ≥ 0")));
        }
        return Ok(Colour::Const([g; 3]));
    }
    if let Ok(c) = v.extract::<Vec<f32>>()
        && c.len() == 3
    {
        if c.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(value_err(format!("{key}: {c:?} must be finite and ≥ 0")));
        }
        return Ok(Colour::Const([c[0], c[1], c[2]]));
    }
    Ok(Colour::Texture(texture(v, key)?))
}

/// A number in [0, 1] or a texture (first channel).
fn unit_or_texture(v: &Bound<'_, PyAny>, key: &str) -> PyResult<Result<f64, Texture>> {
    match v.extract::<f64>() {
        Ok(x) if (0.0..=1.0).contains(&x) => Ok(Ok(x)),
        Ok(x) => Err(value_err(format!("{key}: {x} is not in [0, 1]"))),
        Err(_) => Ok(Err(texture(v, key)?)),
    }
}

/// A glTF metallic-roughness material (a `brdf="ggx"` scene), as the scene
/// file's `base_color`, `metallic`, `roughness` read.
fn ggx_material(m: &Bound<'_, PyAny>, key: &str) -> PyResult<Material> {
    for k in ["kd", "ks", "shininess", "shininess_map"] {
        if get(m, k)?.is_some() {
            return Err(value_err(format!("{key}.{k}: a brdf='ggx' scene's materials give base_color, metallic and roughness")));
        }
    }
    let mut pbr = MetallicRoughness::default();
    if let Some(v) = get(m, "base_color")? {
        pbr.base = colour(&v, &format!("{key}.base_color"))?;
        if let Colour::Const(b) = pbr.base
            && b.iter().any(|x| *x > 1.0)
        {
            return Err(value_err(format!("{key}.base_color: {b:?} must be in [0, 1] (it is an albedo and F0)")));
        }
    }
    if let Some(v) = get(m, "metallic")? {
        pbr.metallic = match unit_or_texture(&v, &format!("{key}.metallic"))? {
            Ok(x) => Colour::Const([x as f32; 3]),
            Err(t) => Colour::Texture(t),
        };
    }
    if let Some(v) = get(m, "roughness")? {
        pbr.roughness = match unit_or_texture(&v, &format!("{key}.roughness"))? {
            Ok(x) => ShininessSource::roughness(x),
            Err(t) => ShininessSource::Roughness(t),
        };
    }
    Ok(pbr.material())
}

fn material(m: &Bound<'_, PyAny>, key: &str) -> PyResult<Material> {
    for k in ["base_color", "metallic"] {
        if get(m, k)?.is_some() {
            return Err(value_err(format!("{key}.{k}: for a brdf='ggx' scene (this one's materials are kd, ks and a shininess)")));
        }
    }
    let mut out = Material::default();
    if let Some(v) = get(m, "kd")? {
        out.kd = colour(&v, &format!("{key}.kd"))?;
    }
    if let Some(v) = get(m, "ks")? {
        out.ks = colour(&v, &format!("{key}.ks"))?;
    }
    let (s, smap, r) = (get(m, "shininess")?, get(m, "shininess_map")?, get(m, "roughness")?);
    if [s.is_some(), smap.is_some(), r.is_some()].iter().filter(|&&b| b).count() > 1 {
        return Err(value_err(format!("{key}: give one of shininess, shininess_map and roughness")));
    }
    if let Some(s) = s {
        out.shininess = match s.extract::<f64>() {
            Ok(v) if v.is_finite() && v >= 0.0 => ShininessSource::Const(v),
            Ok(v) => return Err(value_err(format!("{key}.shininess: {v} must be ≥ 0"))),
            Err(_) => ShininessSource::Direct(texture(&s, &format!("{key}.shininess"))?),
        };
    }
    if let Some(t) = smap {
        let lo = get(m, "shininess_min")?.map(|v| num(&v, &format!("{key}.shininess_min"))).transpose()?.unwrap_or(1.0);
        let hi = get(m, "shininess_max")?.map(|v| num(&v, &format!("{key}.shininess_max"))).transpose()?.unwrap_or(2048.0);
        if !(lo > 0.0 && hi >= lo) {
            return Err(value_err(format!("{key}.shininess_map: min = {lo}, max = {hi}: need 0 < min ≤ max")));
        }
        out.shininess = ShininessSource::Exponential { texture: texture(&t, &format!("{key}.shininess_map"))?, min: lo, max: hi };
    }
    if let Some(r) = r {
        out.shininess = match r.extract::<f64>() {
            Ok(v) if (0.0..=1.0).contains(&v) => ShininessSource::Const(msenv_core::shininess::PerceptualRoughness(v).shininess().0),
            Ok(v) => return Err(value_err(format!("{key}.roughness: {v} is not in [0, 1]"))),
            Err(_) => ShininessSource::Roughness(texture(&r, &format!("{key}.roughness"))?),
        };
    }
    Ok(out)
}

/// A Python Mesh (positions (V,3), indices (T,3), optional normals (V,3) and uvs (V,2)).
pub fn mesh_from(o: &Bound<'_, PyAny>, key: &str) -> PyResult<(Mesh, Vec<String>)> {
    let py = o.py();
    let np = py.import("numpy")?;
    let f3 = |name: &str, cols: usize| -> PyResult<Option<Vec<f32>>> {
        let Some(a) = get(o, name)? else { return Ok(None) };
        let k = format!("{key}.{name}");
        let a = floats(&a, &k)?;
        arrays::check_shape(&k, &a.shape(), &[None, Some(cols)], &format!("(V, {cols})"))?;
        Ok(Some(a.to_f32()))
    };
    let positions = f3("positions", 3)?.ok_or_else(|| value_err(format!("{key}.positions: required")))?;
    let idx = get(o, "indices")?.ok_or_else(|| value_err(format!("{key}.indices: required")))?;
    let idx = np.call_method1("asarray", (idx,))?;
    let kind: String = idx.getattr("dtype")?.getattr("kind")?.extract()?;
    if kind != "i" && kind != "u" {
        return Err(value_err(format!("{key}.indices: dtype kind {kind:?}: must be integers")));
    }
    let idx = np.call_method1("ascontiguousarray", (idx.call_method1("astype", (np.getattr("int64")?,))?,))?;
    let ia: PyReadonlyArrayDyn<i64> = idx.extract()?;
    arrays::check_shape(&format!("{key}.indices"), ia.shape(), &[None, Some(3)], "(T, 3) vertex indices")?;
    let nv = positions.len() / 3;
    let iv = ia.as_slice().expect("contiguous");
    if let Some((i, &v)) = iv.iter().enumerate().find(|(_, v)| **v < 0 || **v as usize >= nv) {
        return Err(value_err(format!("{key}.indices: triangle {} names vertex {v} but there are only {nv} vertices", i / 3)));
    }
    let mut mesh = Mesh {
        positions: positions.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect(),
        normals: f3("normals", 3)?.map(|v| v.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect()).unwrap_or_default(),
        uvs: f3("uvs", 2)?.map(|v| v.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect()).unwrap_or_default(),
        indices: iv.chunks_exact(3).map(|c| [c[0] as u32, c[1] as u32, c[2] as u32]).collect(),
    };
    mesh.validate().map_err(|e| value_err(format!("{key}: {e}")))?;
    let had = mesh.normals.len() == mesh.positions.len();
    let fixed = mesh.repair_normals();
    let mut warnings = vec![];
    if had && fixed > 0 {
        warnings.push(format!("{key}: {fixed} normals were zero or not finite; replaced by area-weighted vertex normals"));
    }
    Ok((mesh, warnings))
}

/// The scene as the renderers take it: a TOML path (read as `msenv render`
/// reads it) or a Python `msenv.Scene`.
pub fn ready(py: Python<'_>, scene: &Bound<'_, PyAny>, o: &SceneOverrides) -> PyResult<Ready> {
    if let Some(p) = arrays::path_of(scene).filter(|_| scene.cast::<PyString>().is_ok() || scene.hasattr("__fspath__").unwrap_or(false)) {
        let l = run(py, None, |_| msenv::scene::load_scene(&p, o))?.map_err(err)?;
        warn_all(py, &l.warnings)?;
        return Ok(Ready { l, map: None });
    }
    let cam = camera(&get(scene, "camera")?.ok_or_else(|| value_err("scene.camera: required"))?, o)?;
    let brdf = match get(scene, "brdf")? {
        None => Brdf::Phong,
        Some(b) => {
            let name: String = b.extract().map_err(|_| value_err("scene.brdf: must be 'phong' or 'ggx'"))?;
            Brdf::from_name(&name).ok_or_else(|| value_err(format!("scene.brdf='{name}': must be 'phong' or 'ggx'")))?
        }
    };
    let objs = get(scene, "objects")?.ok_or_else(|| value_err("scene.objects: required"))?;
    let mut objects = vec![];
    let mut warnings = vec![];
    for (i, ob) in objs.try_iter()?.enumerate() {
        let ob = ob?;
        let key = format!("objects[{i}]");
        let m = get(&ob, "mesh")?.ok_or_else(|| value_err(format!("{key}.mesh: required")))?;
        let mut file_mat = None;
        let mut mesh = if let Ok(name) = m.extract::<String>() {
            let detail = get(&ob, "detail")?.map(|d| d.extract::<usize>()).transpose()?.unwrap_or(1);
            match Mesh::builtin(&name, detail) {
                Some(m) => m,
                None => {
                    let model = run(py, None, |_| msenv_io::mesh::load_model(std::path::Path::new(&name)))?.map_err(io_err)?;
                    warnings.extend(model.warnings);
                    file_mat = model.material;
                    model.mesh
                }
            }
        } else {
            let (m, w) = mesh_from(&m, &format!("{key}.mesh"))?;
            warnings.extend(w);
            m
        };
        let material = match (get(&ob, "material")?, brdf) {
            (Some(mt), Brdf::Ggx) => ggx_material(&mt, &format!("{key}.material"))?,
            (Some(mt), Brdf::Phong) => material(&mt, &format!("{key}.material"))?,
            (None, Brdf::Ggx) => file_mat.unwrap_or_default().material(),
            (None, Brdf::Phong) => file_mat.map(|p| p.material()).unwrap_or_default(),
        };
        let uses_tex = material.kd.is_textured() || material.ks.is_textured() || material.shininess.is_textured();
        if uses_tex {
            mesh.ensure_uvs();
        }
        let translate = get(&ob, "translate")?.map(|v| vec3(&v, &format!("{key}.translate"))).transpose()?.unwrap_or(Vec3::ZERO);
        let rotate = get(&ob, "rotate_deg")?.map(|v| vec3(&v, &format!("{key}.rotate_deg"))).transpose()?.unwrap_or(Vec3::ZERO);
        let scale = match get(&ob, "scale")? {
            None => Vec3::ONE,
            Some(s) => match s.extract::<f32>() {
                Ok(u) => Vec3::splat(u),
                Err(_) => vec3(&s, &format!("{key}.scale"))?,
            },
        };
        if scale.to_array().iter().any(|s| !(s.is_finite() && *s != 0.0)) {
            return Err(value_err(format!("{key}.scale: {scale:?} must be finite and non-zero")));
        }
        mesh.transform(model_matrix(translate.to_array(), rotate.to_array(), scale.to_array()));
        objects.push(Object { mesh, material });
    }
    if objects.is_empty() {
        return Err(value_err("scene.objects: the scene has no objects"));
    }
    warn_all(py, &warnings)?;
    let rotation = get(scene, "env_rotation_deg")?.map(|v| num(&v, "scene.env_rotation_deg")).transpose()?.unwrap_or(0.0);
    let env_obj = get(scene, "environment")?;
    let (env, map, env_path) = match &env_obj {
        Some(e) if e.cast::<PyMap>().is_ok() => (None, Some(e.cast::<PyMap>()?.clone().unbind()), PathBuf::from("map")),
        e => {
            let src = arrays::source(py, e.as_ref(), "scene.environment", None, &Default::default(), msenv_io::load::DEFAULT_MAX_PIXELS)?;
            let p = src.paths.first().cloned().unwrap_or_else(|| PathBuf::from(&src.source));
            (Some(src.env), None, p)
        }
    };
    let exposure = match (o.exposure, get(scene, "exposure")?.map(|v| num(&v, "scene.exposure")).transpose()?, &env) {
        (Some(e), _, _) | (None, Some(e), _) => e,
        (None, None, Some(env)) => msenv_core::metrics::auto_exposure(env),
        (None, None, None) => 1.0,
    };
    if !(exposure > 0.0 && exposure.is_finite()) {
        return Err(value_err(format!("exposure={exposure}: must be positive")));
    }
    let scene = Scene { camera: cam, objects, env_rotation_deg: rotation, exposure, brdf };
    Ok(Ready { l: LoadedScene { scene, env_path, env, exposure, warnings: vec![] }, map })
}

fn gbuffer_dict<'py>(py: Python<'py>, g: &GBuffer) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (w, h) = (g.width, g.height);
    d.set_item("n", rgb_array(py, &[h, w], &g.n))?;
    d.set_item("v", rgb_array(py, &[h, w], &g.v))?;
    d.set_item("kd", rgb_array(py, &[h, w], &g.kd))?;
    d.set_item("ks", rgb_array(py, &[h, w], &g.ks))?;
    d.set_item("shininess", scalar_array(py, &[h, w], g.s.clone()))?;
    d.set_item("mask", scalar_array(py, &[h, w], g.mask.clone()))?;
    d.set_item("ray", rgb_array(py, &[h, w], &g.ray))?;
    Ok(d)
}

fn with_gbuffer<'py>(py: Python<'py>, im: &Image, g: Option<GBuffer>) -> PyResult<Py<PyAny>> {
    let a = image_array(py, im);
    Ok(match g {
        None => a.into_any().unbind(),
        Some(g) => (a, gbuffer_dict(py, &g)?).into_pyobject(py)?.into_any().unbind(),
    })
}

/// Renders a scene with the fast path, as `msenv render` does: on the CPU
/// (the default: the same pixels as `msenv render --device cpu`) or the GPU.
///
/// Arguments:
///   scene: a scene file (TOML path, see the README) or an msenv.Scene built
///     in Python (camera, environment, objects with meshes as arrays and
///     materials with textures as arrays). Its environment is baked with
///     the default plan for `layout` unless it is a Map (then used as is).
///   layout: 'volume' (default) or 'cube': the map baked and sampled.
///   eval: filter evaluation of that bake ('auto', 'texel', 'rows', 'domes', 'harmonics').
///   samples: 4 (MSAA, antialiased edges) or 1.
///   model: 'prefiltered' (kd·S(N,1) + ks·S(R,s)), 'phong' or 'modified'
///     (the specular term × the horizon table's H or M at (s, N·V), towards
///     the paper's Phong or the energy-normalised model; `render --model`).
///     A brdf='ggx' scene is shaded by the GGX split sum instead (its GGX
///     map, irradiance cube and DFG table baked from the panorama, as
///     `msenv render` does); model stays 'prefiltered' there.
///   device: 'cpu' (default), 'gpu' (wgpu: Vulkan, Metal, DX12 or GL;
///     RuntimeError when there is none, or when it cannot sample a cube map
///     seamlessly) or 'auto' (the GPU when one can render this map, else the
///     CPU with a RuntimeWarning saying why). The GPU image is not
///     bit-identical to the CPU's: with samples=1 they agree within 0.1 of
///     an 8-bit level on average and 3 at most (tested); with 4, the two
///     rasterisers' MSAA coverage also differs along silhouettes.
///   width, height: override the camera's image size.
///   exposure: display exposure (only for auto_exposure-style callers; the
///     returned image is linear radiance).
///   gbuffer: also return the G-buffer dict (n, v, kd, ks: (H, W, 3);
///     shininess, mask: (H, W); ray: (H, W, 3) background directions).
///   threads: worker threads (default: all cores).
///
/// Returns the (H, W, 3) float32 linear image, or (image, gbuffer).
#[pyfunction]
#[pyo3(signature = (scene, *, layout="volume", eval="auto", samples=4, model="prefiltered", device="cpu", width=None, height=None, exposure=None, gbuffer=false, threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn render(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    layout: &str,
    eval: &str,
    samples: u32,
    model: &str,
    device: &str,
    width: Option<usize>,
    height: Option<usize>,
    exposure: Option<f64>,
    gbuffer: bool,
    threads: Option<usize>,
) -> PyResult<Py<PyAny>> {
    if samples != 1 && samples != 4 {
        return Err(value_err(format!("samples={samples}: must be 1 or 4")));
    }
    let model = FastModel::from_name(model).ok_or_else(|| value_err(format!("model='{model}': must be 'prefiltered', 'phong' or 'modified'")))?;
    if !matches!(device, "cpu" | "gpu" | "auto") {
        return Err(value_err(format!("device='{device}': must be 'cpu', 'gpu' or 'auto'")));
    }
    let layouts = layouts_of(layout)?;
    let eval = eval_of(eval)?;
    let r = ready(py, scene, &SceneOverrides { width, height, exposure })?;
    if r.l.scene.brdf == Brdf::Ggx {
        if r.map.is_some() {
            return Err(value_err("scene.environment: a brdf='ggx' scene bakes its GGX map, irradiance and DFG table from a panorama; a Map cannot stand in for it"));
        }
        if model != FastModel::Prefiltered {
            return Err(value_err(format!("model='{}': for the Phong scenes; a brdf='ggx' scene is shaded by the split sum", model.name())));
        }
        return render_split_sum(py, &r, layouts, samples, device, gbuffer, threads);
    }
    let given = r.map.as_ref().map(|m| m.bind(py).get());
    let mut on_cpu_because: Option<String> = None;
    let (img, g) = run(py, threads, |w| -> msenv::Result<(Image, Option<GBuffer>)> {
        let baked;
        let map: &Map = match given {
            Some(m) => &m.map,
            None => {
                baked = msenv::scene::map_for(&r.l, layouts, eval, &crate::run::WatchBars(w))?;
                &baked
            }
        };
        let ll = r.l.env.as_ref().map(|e| e.to_latlong().into_owned());
        let bg = match (&r.l.env, &ll) {
            (Some(_), Some(im)) => Background::LatLong(im),
            _ => Background::Map(map.lookup(), map.s_max()),
        };
        let gpu = pick_gpu(device, matches!(map, Map::Cube(_)), &mut on_cpu_because)?;
        let img = match &gpu {
            Some(g) => {
                use msenv_gpu::AsMapRef;
                let bgr = match &ll {
                    Some(im) => msenv_gpu::BackgroundRef::LatLong(im),
                    None => msenv_gpu::BackgroundRef::Map(map.s_max()),
                };
                msenv_gpu::Renderer::new(g, &r.l.scene, map.gpu(), bgr, samples, model)?.render()?
            }
            None => render_cpu(&r.l.scene, map.lookup(), &bg, samples, model),
        };
        Ok((img, gbuffer.then(|| GBuffer::new(&r.l.scene))))
    })?
    .map_err(err)?;
    rendered(py, &img, g, on_cpu_because)
}

/// A render's result for Python: the warning of an 'auto' render that
/// fell back to the CPU, then the image (with its G-buffer when asked).
fn rendered(py: Python<'_>, img: &Image, g: Option<GBuffer>, on_cpu_because: Option<String>) -> PyResult<Py<PyAny>> {
    if let Some(why) = on_cpu_because {
        warn_all(py, &[format!("device='auto': {why}; rendered on the CPU")])?;
    }
    with_gbuffer(py, img, g)
}

/// The GPU `device` asks for: 'cpu' none, 'gpu' insists (an error naming
/// why it cannot), 'auto' falls back to the CPU and records why in
/// `on_cpu_because`. `cube`: the render samples a cube map.
fn pick_gpu(device: &str, cube: bool, on_cpu_because: &mut Option<String>) -> msenv::Result<Option<msenv_gpu::Gpu>> {
    if device == "cpu" {
        return Ok(None);
    }
    match msenv_gpu::Gpu::new() {
        Ok(g) => match g.cannot_render_cube().filter(|_| cube) {
            None => Ok(Some(g)),
            Some(why) if device == "gpu" => Err(msenv::Error::Gpu(msenv_gpu::GpuError::Unsupported(why))),
            Some(why) => {
                *on_cpu_because = Some(why);
                Ok(None)
            }
        },
        Err(e) if device == "gpu" => Err(e.into()),
        Err(e) => {
            *on_cpu_because = Some(e.to_string());
            Ok(None)
        }
    }
}

/// `render` of a `brdf="ggx"` scene: the split sum's maps baked from the
/// panorama (`msenv::scene::split_sum_maps_for`, as `msenv render` does),
/// shaded on the GPU (`new_split_sum`) or the CPU.
fn render_split_sum(py: Python<'_>, r: &Ready, layouts: msenv::Layouts, samples: u32, device: &str, gbuffer: bool, threads: Option<usize>) -> PyResult<Py<PyAny>> {
    let mut on_cpu_because: Option<String> = None;
    let (img, g) = run(py, threads, |w| -> msenv::Result<(Image, Option<GBuffer>)> {
        let maps = msenv::scene::split_sum_maps_for(&r.l, layouts, &crate::run::WatchBars(w))?;
        let ll = r.l.env.as_ref().expect("split_sum_maps_for checked the panorama").to_latlong().into_owned();
        // The irradiance is a cube map whatever the GGX map's layout.
        let gpu = pick_gpu(device, true, &mut on_cpu_because)?;
        let img = match &gpu {
            Some(g) => msenv_gpu::Renderer::new_split_sum(g, &r.l.scene, maps.gpu(), msenv_gpu::BackgroundRef::LatLong(&ll), samples)?.render()?,
            None => render_cpu_with(&r.l.scene, &Shading::SplitSum(maps.split_sum()), &Background::LatLong(&ll), samples),
        };
        Ok((img, gbuffer.then(|| GBuffer::new(&r.l.scene))))
    })?
    .map_err(err)?;
    rendered(py, &img, g, on_cpu_because)
}

/// The brute-force reference image of a scene, as `msenv reference` renders
/// it: every G-buffer pixel integrated over every texel of the panorama in
/// f64. `model`: 'exact' (the prefilterable model integrated exactly: it
/// isolates the map's error), 'phong' (the paper's Phong model, both
/// integrals over the upper hemisphere), 'modified' (energy-normalised
/// Phong), 'ggx' (glTF metallic-roughness: the full GGX microfacet
/// integral) or 'split-sum' (the split sum with exact parts); None: 'exact'
/// for a Phong scene, 'ggx' for a brdf='ggx' one. The scene's environment must be a panorama (path or array), not
/// a Map. Returns the (H, W, 3) float32 image, or (image, gbuffer).
/// All cores, GIL released, Ctrl-C interrupts.
#[pyfunction]
#[pyo3(signature = (scene, *, model=None, width=None, height=None, gbuffer=false, threads=None))]
pub fn reference(py: Python<'_>, scene: &Bound<'_, PyAny>, model: Option<&str>, width: Option<usize>, height: Option<usize>, gbuffer: bool, threads: Option<usize>) -> PyResult<Py<PyAny>> {
    let r = ready(py, scene, &SceneOverrides { width, height, exposure: None })?;
    let model = match model {
        None => Model::default_for(r.l.scene.brdf),
        Some(m) => Model::from_name(m).ok_or_else(|| value_err(format!("model='{m}': must be 'exact', 'phong', 'modified', 'ggx' or 'split-sum'")))?,
    };
    let Some(env) = &r.l.env else {
        return Err(value_err(format!(
            "scene: {}: the reference integrates the captured panorama; a baked map cannot stand in for it",
            r.l.env_path.display()
        )));
    };
    let (img, g) = run(py, threads, |w| {
        let g = GBuffer::new(&r.l.scene);
        let reference = Reference::new(env);
        let ll = env.to_latlong();
        let bg = |d: msenv_core::DVec3| sample_latlong_bilinear(&ll, d);
        // The CLI's loop (`render_reference`); the Watch stops it on Ctrl-C, row by row.
        let img = render_reference(&r.l.scene, &g, &reference, model, &bg, w);
        (img, g)
    })?;
    with_gbuffer(py, &img, gbuffer.then_some(g))
}

/// 8-bit display values of an image argument: a path (PNG/JPEG as they are,
/// EXR/HDR at `exposure`), a uint8 (H, W, 3) array (as it is), or a float
/// array (linear, at `exposure`).
fn display(py: Python<'_>, o: &Bound<'_, PyAny>, name: &str, exposure: f64) -> PyResult<(usize, usize, Vec<[u8; 3]>)> {
    if let Some(p) = arrays::path_of(o).filter(|_| o.cast::<PyUntypedArray>().is_err()) {
        let im = run(py, None, |_| msenv_io::load::load_image(&p, 1 << 28))?.map_err(io_err)?;
        let png = matches!(p.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref(), Some("png" | "jpg" | "jpeg"));
        return Ok((im.width, im.height, msenv_core::metrics::to_rgb8_pixels(&im.data, if png { 1.0 } else { exposure })));
    }
    if let Ok(u) = o.cast::<PyUntypedArray>()
        && u.dtype().is_equiv_to(&numpy::dtype::<u8>(py))
    {
        let a = py.import("numpy")?.call_method1("ascontiguousarray", (o,))?;
        let a: PyReadonlyArrayDyn<u8> = a.extract()?;
        arrays::check_shape(name, a.shape(), &[None, None, Some(3)], "(H, W, 3)")?;
        let (h, w) = (a.shape()[0], a.shape()[1]);
        let v = a.as_slice().expect("contiguous");
        return Ok((w, h, v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()));
    }
    let im = arrays::image(o, name, false)?;
    Ok((im.width, im.height, msenv_core::metrics::to_rgb8_pixels(&im.data, exposure)))
}

/// How far apart two images are, as `msenv compare A B --json` reports it:
/// {'pixels', 'mean_8bit', 'p99_8bit', 'p999_8bit', 'max_8bit' (per
/// channel), 'psnr_db' (a number or 'inf'), 'flip_mean'}. `a` (test) and
/// `b` (reference) are paths (PNG/JPEG compared as they are, EXR/HDR at
/// `exposure`), uint8 (H, W, 3) arrays (display values) or float arrays
/// (linear, at `exposure`). `mask`: a path or array; only pixels whose
/// first channel is > 0.5 count (a G-buffer's mask). `heatmap`: a .png
/// path to write the colour-mapped difference to (max over channels of the
/// 8-bit difference, `heat_scale` at the top), or True to return it as
/// result['heatmap'], a uint8 (H, W, 3) array.
#[pyfunction]
#[pyo3(signature = (a, b, *, mask=None, exposure=1.0, heatmap=None, heat_scale=8.0))]
pub fn compare<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
    mask: Option<&Bound<'py, PyAny>>,
    exposure: f64,
    heatmap: Option<&Bound<'py, PyAny>>,
    heat_scale: f64,
) -> PyResult<Bound<'py, PyDict>> {
    if !(exposure > 0.0 && exposure.is_finite()) {
        return Err(value_err(format!("exposure={exposure}: must be positive")));
    }
    let (wa, ha, a8) = display(py, a, "a", exposure)?;
    let (wb, hb, b8) = display(py, b, "b", exposure)?;
    if (wa, ha) != (wb, hb) {
        return Err(value_err(format!("a is {wa}×{ha} but b is {wb}×{hb}")));
    }
    let mask = match mask.filter(|m| !m.is_none()) {
        None => None,
        Some(m) => {
            let (w, h, first): (usize, usize, Vec<f32>) = if let Some(p) = arrays::path_of(m).filter(|_| m.cast::<PyUntypedArray>().is_err()) {
                let im = run(py, None, |_| msenv_io::load::load_image(&p, 1 << 28))?.map_err(io_err)?;
                (im.width, im.height, im.data.iter().map(|c| c[0]).collect())
            } else {
                let np = py.import("numpy")?;
                let a = arrays::floats(&np.call_method1("asarray", (m, np.getattr("float32")?))?, "mask")?;
                let sh = a.shape();
                if !(sh.len() == 2 || sh.len() == 3) {
                    return Err(value_err(format!("mask: shape {sh:?}, expected (H, W) or (H, W, C)")));
                }
                let c = if sh.len() == 3 { sh[2] } else { 1 };
                let v = a.to_f32();
                (sh[1], sh[0], v.iter().step_by(c.max(1)).copied().collect())
            };
            if (w, h) != (wa, ha) {
                return Err(value_err(format!("mask: is {w}×{h}, images are {wa}×{ha}")));
            }
            Some(first.iter().map(|&v| v > 0.5).collect::<Vec<bool>>())
        }
    };
    let c = run(py, None, |_| msenv::compare::compare_8bit(wa, ha, a8, b8, mask))?;
    let d = PyDict::new(py);
    let diff = &c.diff;
    d.set_item("pixels", diff.pixels)?;
    d.set_item("mean_8bit", diff.mean.to_vec())?;
    d.set_item("p99_8bit", diff.p99.to_vec())?;
    d.set_item("p999_8bit", diff.p999.to_vec())?;
    d.set_item("max_8bit", diff.max.iter().map(|&v| v as u32).collect::<Vec<u32>>())?;
    if diff.psnr.is_finite() {
        d.set_item("psnr_db", diff.psnr)?;
    } else {
        d.set_item("psnr_db", "inf")?;
    }
    d.set_item("flip_mean", c.flip_mean)?;
    if let Some(h) = heatmap.filter(|h| !h.is_none()) {
        let rgb = msenv::compare::heatmap(&c, heat_scale);
        if h.extract::<bool>().ok() == Some(true) {
            let a = numpy::PyArray1::from_vec(py, rgb).reshape([ha, wa, 3])?;
            d.set_item("heatmap", a)?;
        } else if let Some(p) = arrays::path_of(h) {
            run(py, None, |_| msenv_io::save::write_png_rgb8(&p, wa, ha, &rgb))?.map_err(io_err)?;
        } else {
            return Err(value_err("heatmap: a .png path or True"));
        }
    }
    Ok(d)
}

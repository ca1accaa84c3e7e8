//! numpy arrays in and out: dtype, shape and finiteness checked with the
//! argument named; non-contiguous input is copied (numpy.ascontiguousarray).

use crate::run::{io_err, value_err, warn_all};
use msenv_core::env::Environment;
use msenv_core::image::{CubeFaces, Image};
use msenv_core::projection::LensParams;
use numpy::ndarray::{Array, IxDyn};
use numpy::{PyArrayDescrMethods, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};
use std::path::PathBuf;

/// A float32 or float64 C-contiguous array, borrowed read-only.
pub enum Floats<'py> {
    F32(PyReadonlyArrayDyn<'py, f32>),
    F64(PyReadonlyArrayDyn<'py, f64>),
}

/// The data of [`Floats`] as a slice, either precision (Send: used off the GIL).
#[derive(Clone, Copy)]
pub enum Slice<'a> {
    F32(&'a [f32]),
    F64(&'a [f64]),
}

impl Slice<'_> {
    #[inline]
    pub fn get(&self, i: usize) -> f64 {
        match self {
            Slice::F32(s) => s[i] as f64,
            Slice::F64(s) => s[i],
        }
    }
    pub fn len(&self) -> usize {
        match self {
            Slice::F32(s) => s.len(),
            Slice::F64(s) => s.len(),
        }
    }
}

impl<'py> Floats<'py> {
    pub fn shape(&self) -> Vec<usize> {
        match self {
            Floats::F32(a) => a.shape().to_vec(),
            Floats::F64(a) => a.shape().to_vec(),
        }
    }
    pub fn slice(&self) -> Slice<'_> {
        match self {
            Floats::F32(a) => Slice::F32(a.as_slice().expect("contiguous")),
            Floats::F64(a) => Slice::F64(a.as_slice().expect("contiguous")),
        }
    }
    pub fn to_f32(&self) -> Vec<f32> {
        match self.slice() {
            Slice::F32(s) => s.to_vec(),
            Slice::F64(s) => s.iter().map(|&v| v as f32).collect(),
        }
    }
}

/// `obj` as a float array: a numpy array of float32/float64 (anything else
/// array-like goes through `numpy.asarray(obj, float64)`), made C-contiguous.
pub fn floats<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Floats<'py>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let mut arr = obj.clone();
    if arr.cast::<PyUntypedArray>().is_err() {
        arr = np
            .call_method1("asarray", (obj, np.getattr("float64")?))
            .map_err(|e| value_err(format!("{name}: not an array of numbers ({e})")))?;
    }
    let u = arr.cast::<PyUntypedArray>().map_err(|_| value_err(format!("{name}: not an array")))?.clone();
    let dt = u.dtype();
    let is32 = dt.is_equiv_to(&numpy::dtype::<f32>(py));
    let is64 = dt.is_equiv_to(&numpy::dtype::<f64>(py));
    if !(is32 || is64) {
        return Err(value_err(format!("{name}: dtype {} is not float32 or float64 (convert it with .astype(numpy.float32))", dt.str()?)));
    }
    if !u.is_c_contiguous() {
        arr = np.call_method1("ascontiguousarray", (arr,))?;
    }
    Ok(if is32 { Floats::F32(arr.extract()?) } else { Floats::F64(arr.extract()?) })
}

/// Checks a shape, naming the argument: `want` entries of `None` match any size.
pub fn check_shape(name: &str, shape: &[usize], want: &[Option<usize>], what: &str) -> PyResult<()> {
    let ok = shape.len() == want.len() && shape.iter().zip(want).all(|(s, w)| w.is_none_or(|w| w == *s));
    if !ok {
        return Err(value_err(format!("{name}: shape {shape:?}, expected {what}")));
    }
    Ok(())
}

/// The first non-finite value (or negative, when `nonneg`) as an error.
pub fn check_values(name: &str, s: Slice, nonneg: bool, per_row: usize) -> PyResult<()> {
    for i in 0..s.len() {
        let v = s.get(i);
        if !v.is_finite() || (nonneg && v < 0.0) {
            let what = if v.is_finite() { "negative" } else { "non-finite" };
            return Err(value_err(format!(
                "{name}: {what} value {v} at flat index {i} (row {}); {}",
                i / per_row.max(1),
                if nonneg { "values must be finite and ≥ 0" } else { "values must be finite" }
            )));
        }
    }
    Ok(())
}

/// An (H, W, 3) float array as an image (values checked finite and ≥ 0 if `nonneg`).
pub fn image(obj: &Bound<'_, PyAny>, name: &str, nonneg: bool) -> PyResult<Image> {
    let a = floats(obj, name)?;
    let sh = a.shape();
    let sh = match sh.len() {
        2 => vec![sh[0], sh[1], 1],
        _ => sh,
    };
    check_shape(name, &sh, &[None, None, Some(3)], "(H, W, 3) RGB")?;
    let (h, w) = (sh[0], sh[1]);
    if w == 0 || h == 0 {
        return Err(value_err(format!("{name}: empty image {h}×{w}")));
    }
    if nonneg {
        check_values(name, a.slice(), true, 3)?;
    }
    let v = a.to_f32();
    Ok(Image { width: w, height: h, data: v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect() })
}

/// An (H, W) or (H, W, 3) float array as a texture (a grey one repeated).
pub fn texture(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<msenv_core::render::material::Texture> {
    let a = floats(obj, name)?;
    let sh = a.shape();
    let v = a.to_f32();
    let data: Vec<[f32; 3]> = match sh.len() {
        2 => v.iter().map(|&g| [g; 3]).collect(),
        3 if sh[2] == 3 => v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        3 if sh[2] == 1 => v.iter().map(|&g| [g; 3]).collect(),
        _ => return Err(value_err(format!("{name}: shape {sh:?}, expected a texture (H, W) or (H, W, 3)"))),
    };
    if sh[0] == 0 || sh[1] == 0 {
        return Err(value_err(format!("{name}: empty texture")));
    }
    check_values(name, Slice::F32(&v), false, 1)?;
    Ok(msenv_core::render::material::Texture { width: sh[1], height: sh[0], data })
}

/// (H, W, 3) float32 numpy array of an image.
pub fn image_array<'py>(py: Python<'py>, im: &Image) -> Bound<'py, PyArrayDyn<f32>> {
    rgb_array(py, &[im.height, im.width], &im.data)
}

/// RGB texels as an array of shape `dims + [3]` (copied).
pub fn rgb_array<'py>(py: Python<'py>, dims: &[usize], data: &[[f32; 3]]) -> Bound<'py, PyArrayDyn<f32>> {
    let flat: Vec<f32> = data.as_flattened().to_vec();
    let mut shape = dims.to_vec();
    shape.push(3);
    PyArrayDyn::from_owned_array(py, Array::from_shape_vec(IxDyn(&shape), flat).expect("shape matches"))
}

pub fn scalar_array<'py>(py: Python<'py>, dims: &[usize], data: Vec<f32>) -> Bound<'py, PyArrayDyn<f32>> {
    PyArrayDyn::from_owned_array(py, Array::from_shape_vec(IxDyn(dims), data).expect("shape matches"))
}

/// A path argument (str or os.PathLike).
pub fn path_of(obj: &Bound<'_, PyAny>) -> Option<PathBuf> {
    let os = obj.py().import("os").ok()?;
    os.call_method1("fspath", (obj,)).ok()?.extract::<PathBuf>().ok()
}

/// An environment, as every function takes it.
pub struct Source {
    pub env: Environment,
    /// File name(s) for map metadata ("array" for an array).
    pub source: String,
    pub file_size: (usize, usize),
    /// The files, for "would overwrite an input" checks.
    pub paths: Vec<PathBuf>,
}

fn projection_of(p: Option<&str>) -> PyResult<Option<msenv_io::load::Projection>> {
    p.map(|s| msenv_io::load::Projection::from_name(s).ok_or_else(|| value_err(format!("projection='{s}': must be one of {}", msenv_io::load::Projection::NAMES))))
        .transpose()
}

/// `f` of a number, or of every element of a float array (the array's
/// shape kept): what `coordinate(...)` of a map returns.
pub fn map_numbers(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, f: impl Fn(f64) -> f64) -> PyResult<Py<PyAny>> {
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(f(x).into_pyobject(py)?.into_any().unbind());
    }
    let a = floats(obj, name)?;
    let s = a.slice();
    let v: Vec<f64> = (0..s.len()).map(|i| f(s.get(i))).collect();
    Ok(PyArrayDyn::from_owned_array(py, Array::from_shape_vec(IxDyn(&a.shape()), v).expect("shape")).into_any().unbind())
}

/// One number or a sequence of numbers (`fov=190`, `lens_radius=(480, 482)`).
fn numbers_arg(obj: &Bound<'_, PyAny>, name: &str, what: &str) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = match obj.extract::<f64>() {
        Ok(x) => vec![x],
        Err(_) => obj.extract::<Vec<f64>>().map_err(|_| value_err(format!("{name}: expected {what}")))?,
    };
    if v.is_empty() || v.iter().any(|x| !x.is_finite()) {
        return Err(value_err(format!("{name}: expected {what}, finite")));
    }
    Ok(v)
}

/// The lens of a disk projection from keyword arguments, as the CLI's
/// `--fov`, `--lens-center`, `--lens-radius` and `--view-dir` give it (the
/// loader checks the ranges once the image size is known; a lens given for
/// a projection without one is an error there).
pub fn lens_of<'py>(fov: Option<&Bound<'py, PyAny>>, lens_center: Option<&Bound<'py, PyAny>>, lens_radius: Option<&Bound<'py, PyAny>>, view_dir: Option<&Bound<'py, PyAny>>) -> PyResult<LensParams> {
    let given = |o: Option<&Bound<'py, PyAny>>| o.filter(|o| !o.is_none()).cloned();
    let mut p = LensParams::default();
    if let Some(o) = given(fov) {
        p.fov_deg = numbers_arg(&o, "fov", "degrees: a number, or (front, back) for dual-fisheye")?;
    }
    if let Some(o) = given(lens_center) {
        let v = numbers_arg(&o, "lens_center", "(x, y) pixels from the top-left corner, (x1, y1, x2, y2) for dual-fisheye")?;
        if v.len() % 2 != 0 {
            return Err(value_err(format!("lens_center: {v:?}: expected (x, y) pairs ((x1, y1, x2, y2) for dual-fisheye)")));
        }
        p.center = v.chunks(2).map(|c| [c[0], c[1]]).collect();
    }
    if let Some(o) = given(lens_radius) {
        p.radius = numbers_arg(&o, "lens_radius", "pixels: a number, or one per lens")?;
    }
    if let Some(o) = given(view_dir) {
        let v = numbers_arg(&o, "view_dir", "(x, y, z)")?;
        if v.len() != 3 {
            return Err(value_err(format!("view_dir: {v:?}: expected (x, y, z)")));
        }
        p.view = Some(msenv_core::DVec3::new(v[0], v[1], v[2]));
    }
    Ok(p)
}

/// Reads an environment from `source`: None (the embedded sunset), a path
/// (panorama or cross), a list of six face paths, or an array: (H, W, 3)
/// lat-long or cross (the shape decides, or `projection`), or (6, n, n, 3)
/// faces. Files are read off the GIL; their warnings become RuntimeWarnings.
pub fn source(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, name: &str, projection: Option<&str>, lens: &LensParams, max_pixels: u64) -> PyResult<Source> {
    let proj = projection_of(projection)?;
    let paths: Option<Vec<PathBuf>> = match obj {
        None => Some(vec![]),
        Some(o) if o.is_none() => Some(vec![]),
        Some(o) if o.cast::<PyList>().is_ok() || o.cast::<PyTuple>().is_ok() => {
            let mut v = vec![];
            for (i, item) in o.try_iter()?.enumerate() {
                v.push(path_of(&item?).ok_or_else(|| value_err(format!("{name}[{i}]: not a path (a list is six face files +X -X +Y -Y +Z -Z)")))?);
            }
            Some(v)
        }
        Some(o) => path_of(o).map(|p| vec![p]),
    };
    if let Some(paths) = paths {
        let opts = msenv_io::load::LoadOptions { projection: proj, max_pixels, lens: lens.clone() };
        let loaded = crate::run::run(py, None, |_| msenv::load_environment(&paths, &opts))?.map_err(crate::run::err)?;
        warn_all(py, &loaded.warnings)?;
        return Ok(Source { env: loaded.env, source: loaded.source, file_size: loaded.file_size, paths });
    }
    let o = obj.unwrap();
    let a = floats(o, name)?;
    let sh = a.shape();
    use msenv_io::load::Projection as P;
    let no_lens = |p: P| -> PyResult<()> {
        if lens.is_empty() || matches!(p, P::Disk(_)) {
            return Ok(());
        }
        Err(value_err(format!(
            "fov, lens_center, lens_radius and view_dir describe a lens: they apply to projection='angular', 'mirrorball', \
             'fisheye' or 'dual-fisheye', not to {name} read as '{}'",
            p.name()
        )))
    };
    if sh.len() == 4 || proj == Some(P::Faces) {
        no_lens(P::Faces)?;
        check_shape(name, &sh, &[Some(6), None, None, Some(3)], "(6, n, n, 3) cube faces +X -X +Y -Y +Z -Z")?;
        let n = sh[1];
        if sh[2] != n || n == 0 {
            return Err(value_err(format!("{name}: faces of {}×{}: cube faces must be square and non-empty", sh[1], sh[2])));
        }
        check_values(name, a.slice(), true, 3)?;
        let v = a.to_f32();
        let cube = CubeFaces { size: n, data: v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect() };
        return Ok(Source { env: Environment::Cube(cube), source: "array".into(), file_size: (n, n), paths: vec![] });
    }
    let im = image(o, name, true)?;
    let (w, h) = (im.width, im.height);
    let proj = match proj {
        Some(p) => p,
        None if w == 2 * h => P::LatLong,
        None if 3 * w == 4 * h => P::HCross,
        None if 4 * w == 3 * h => P::VCross,
        None => {
            return Err(value_err(format!(
                "{name}: is {w}×{h}, which fits no environment layout: accepted shapes are 2:1 (lat-long), \
                 4:3 (horizontal cube cross), 3:4 (vertical cube cross), or (6, n, n, 3) faces; \
                 pass projection='latlong'|'hcross'|'vcross' to say how to read it"
            )))
        }
    };
    no_lens(proj)?;
    let env = match proj {
        P::LatLong => Environment::LatLong(im),
        P::HCross | P::VCross => Environment::Cube(cross_to_faces(name, &im, proj == P::HCross)?),
        P::Faces => unreachable!(),
        P::Disk(_) => {
            let mut warnings = vec![];
            let env = msenv_io::load::image_environment(im, proj, lens, &mut warnings).map_err(|m| value_err(crate::run::pythonize(&format!("{name}: {m}"))))?;
            warn_all(py, &warnings)?;
            env
        }
    };
    Ok(Source { env, source: "array".into(), file_size: (w, h), paths: vec![] })
}

/// A cross image cut into faces, as msenv-io cuts a cross file.
fn cross_to_faces(name: &str, im: &Image, horizontal: bool) -> PyResult<CubeFaces> {
    msenv_io::load::cross_faces(im, horizontal).map_err(|m| value_err(format!("{name}: {m}")))
}

/// The environment as an array: (H, W, 3) lat-long or (6, n, n, 3) faces.
pub fn env_array<'py>(py: Python<'py>, env: &Environment) -> Bound<'py, PyArrayDyn<f32>> {
    match env {
        Environment::LatLong(im) => image_array(py, im),
        Environment::Cube(c) => rgb_array(py, &[6, c.size, c.size], &c.data),
        Environment::Projected(p) => image_array(py, p.image()),
    }
}

/// Writes an image file: .exr (linear float), .hdr (Radiance), .png (8-bit
/// sRGB after `exposure`).
pub fn write(path: &std::path::Path, im: &Image, exposure: f64) -> PyResult<()> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let r = match ext.as_str() {
        "exr" => msenv_io::save::write_exr(path, im),
        "hdr" => msenv_io::save::write_hdr(path, im),
        "png" => msenv_io::save::write_png_rgb8(path, im.width, im.height, &msenv_core::metrics::to_rgb8(&im.data, exposure)),
        _ => return Err(value_err(format!("path: {} must end in .exr, .hdr or .png", path.display()))),
    };
    r.map_err(io_err)
}

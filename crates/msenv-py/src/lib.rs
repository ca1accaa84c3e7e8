//! `msenv._msenv`: the Python extension module over the msenv library. The
//! public package is `python/msenv/__init__.py`, which re-exports these.
//! Every long call releases the GIL, runs on all cores (or `threads=`) and
//! can be interrupted with Ctrl-C (`run::run`); no panic reaches Python.
//! Built with the `python` feature (maturin turns it on); without it the
//! crate is empty, so `cargo test --workspace` needs no Python.
#![cfg(feature = "python")]

mod arrays;
mod ibl;
mod maps;
mod render;
mod run;

use crate::run::{io_err, run, value_err, warn_all};
use numpy::PyArrayMethods;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// Decodes an image file (.hdr, .exr, .png, .jpg) to linear RGB, as msenv
/// reads an environment: PNG/JPEG are sRGB-decoded, and a header claiming
/// more than `max_pixels` is refused before anything is allocated. Raises
/// OSError naming the file (missing, empty, truncated, not an image, DWAA/
/// DWAB EXR, …).
#[pyfunction]
#[pyo3(signature = (path, *, max_pixels=134217728))]
fn read_image<'py>(py: Python<'py>, path: PathBuf, max_pixels: u64) -> PyResult<Bound<'py, numpy::PyArrayDyn<f32>>> {
    let im = run(py, None, |_| msenv_io::load::load_image(&path, max_pixels))?.map_err(io_err)?;
    Ok(arrays::image_array(py, &im))
}

/// Reads an environment as `msenv bake` does: a lat-long panorama (2:1) →
/// (H, W, 3); a cube cross (4:3 or 3:4) or six face files (+X -X +Y -Y +Z
/// -Z, a list of paths) → (6, n, n, 3) faces in Vulkan order and
/// orientation. float32, linear. `projection` ('latlong', 'hcross',
/// 'vcross', 'faces') overrides the shape's guess. NaN, ±Inf and negative
/// pixels become 0 with a RuntimeWarning that counts them. OSError for
/// files (the same messages as the CLI), ValueError for a shape that fits
/// no layout.
#[pyfunction]
#[pyo3(signature = (source, *, projection=None, max_pixels=134217728))]
fn read_environment<'py>(py: Python<'py>, source: &Bound<'py, PyAny>, projection: Option<&str>, max_pixels: u64) -> PyResult<Bound<'py, numpy::PyArrayDyn<f32>>> {
    let s = arrays::source(py, Some(source), "source", projection, max_pixels)?;
    Ok(arrays::env_array(py, &s.env))
}

/// Writes an (H, W, 3) float image: .exr (linear, 32-bit float), .hdr
/// (Radiance), or .png (8-bit: `exposure` × radiance through the sRGB
/// curve, as msenv's display PNGs). Written atomically (temporary file,
/// rename). ValueError for a bad array or extension, OSError for the file.
#[pyfunction]
#[pyo3(signature = (path, image, *, exposure=1.0))]
fn write_image(py: Python<'_>, path: PathBuf, image: &Bound<'_, PyAny>, exposure: f64) -> PyResult<()> {
    if !(exposure > 0.0 && exposure.is_finite()) {
        return Err(value_err(format!("exposure={exposure}: must be positive")));
    }
    let im = arrays::image(image, "image", false)?;
    run(py, None, |_| arrays::write(&path, &im, exposure))?
}

/// The display exposure msenv chooses for an environment (its log-average
/// luminance mapped to 0.18), as `render` uses when the scene gives none.
#[pyfunction]
#[pyo3(signature = (source, *, projection=None))]
fn auto_exposure(py: Python<'_>, source: &Bound<'_, PyAny>, projection: Option<&str>) -> PyResult<f64> {
    let s = arrays::source(py, Some(source), "source", projection, msenv_io::load::DEFAULT_MAX_PIXELS)?;
    Ok(msenv_core::metrics::auto_exposure(&s.env))
}

/// The unit direction of every texel centre of a width×height lat-long
/// image (README convention: +Y up, the centre looks towards −Z): feed it
/// to Map.sample to unwrap a map into a panorama.
#[pyfunction]
fn latlong_dirs(py: Python<'_>, width: usize, height: usize) -> PyResult<Bound<'_, numpy::PyArrayDyn<f64>>> {
    if width == 0 || height == 0 {
        return Err(value_err(format!("width, height: {width}×{height} must be positive")));
    }
    let mut v = Vec::with_capacity(width * height * 3);
    for y in 0..height {
        for x in 0..width {
            v.extend_from_slice(&msenv_core::dir::latlong_texel_dir(x, y, width, height).to_array());
        }
    }
    let a = numpy::ndarray::Array::from_shape_vec(numpy::ndarray::IxDyn(&[height, width, 3]), v).expect("shape");
    Ok(numpy::PyArrayDyn::from_owned_array(py, a))
}

/// Reads a mesh file (.obj, .gltf, .glb) as the scene loader does (normals
/// computed or repaired, with warnings): {'positions': (V, 3) float32,
/// 'normals': (V, 3) float32, 'uvs': (V, 2) float32 or None, 'indices':
/// (T, 3) uint32}. OSError for malformed files, naming the file.
#[pyfunction]
fn load_mesh(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let m = run(py, None, |_| msenv_io::mesh::load_model(&path))?.map_err(io_err)?;
    warn_all(py, &m.warnings)?;
    let mesh = m.mesh;
    let d = PyDict::new(py);
    let nv = mesh.positions.len();
    let f = |v: Vec<f32>, cols: usize| arrays::scalar_array(py, &[v.len() / cols, cols], v);
    d.set_item("positions", f(mesh.positions.iter().flat_map(|p| p.to_array()).collect(), 3))?;
    d.set_item("normals", f(mesh.normals.iter().flat_map(|p| p.to_array()).collect(), 3))?;
    if mesh.uvs.len() == nv {
        d.set_item("uvs", f(mesh.uvs.iter().flat_map(|p| p.to_array()).collect(), 2))?;
    } else {
        d.set_item("uvs", py.None())?;
    }
    let idx: Vec<u32> = mesh.indices.iter().flatten().copied().collect();
    let n = idx.len() / 3;
    d.set_item("indices", numpy::PyArray1::from_vec(py, idx).reshape([n, 3])?)?;
    Ok(d)
}

/// The measured defaults of a bake (msenv::defaults).
fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use msenv::defaults as d;
    let out = PyDict::new(py);
    out.set_item("cube_size", d::CUBE_SIZE)?;
    out.set_item("cube_levels", d::CUBE_LEVELS)?;
    out.set_item("cube_shininess_max", d::CUBE_S_MAX)?;
    out.set_item("volume_size", d::VOLUME_SIZE)?;
    out.set_item("volume_shininess_max", d::VOLUME_S_MAX)?;
    out.set_item("volume_rho_min", d::VOLUME_RHO_MIN)?;
    out.set_item("volume_radius", d::VOLUME_RADIUS.name())?;
    out.set_item("cube_eval", d::CUBE_EVAL.name())?;
    out.set_item("volume_eval", d::VOLUME_EVAL.name())?;
    out.set_item("max_pixels", msenv_io::load::DEFAULT_MAX_PIXELS)?;
    Ok(out)
}

#[pymodule]
fn _msenv(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULTS", defaults(m.py())?)?;
    m.add("DEFAULT_ENV_NAME", msenv::defaults::DEFAULT_ENV_NAME)?;
    m.add_class::<maps::PyMap>()?;
    m.add_class::<ibl::PyIblMap>()?;
    m.add_function(wrap_pyfunction!(read_image, m)?)?;
    m.add_function(wrap_pyfunction!(read_environment, m)?)?;
    m.add_function(wrap_pyfunction!(write_image, m)?)?;
    m.add_function(wrap_pyfunction!(auto_exposure, m)?)?;
    m.add_function(wrap_pyfunction!(latlong_dirs, m)?)?;
    m.add_function(wrap_pyfunction!(load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(maps::bake, m)?)?;
    m.add_function(wrap_pyfunction!(maps::open_map, m)?)?;
    m.add_function(wrap_pyfunction!(maps::exact, m)?)?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(render::reference, m)?)?;
    m.add_function(wrap_pyfunction!(render::compare, m)?)?;
    Ok(())
}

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
mod queries;
mod run;
mod texels;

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
///
/// A disk projection ('angular', 'mirrorball', 'fisheye', 'dual-fisheye')
/// is read with its lens (fov, lens_center, lens_radius, view_dir, as
/// `msenv bake --fov …`; see help(msenv.bake)) and returned as the source
/// image itself, (H, W, 3).
#[pyfunction]
#[pyo3(signature = (source, *, projection=None, fov=None, lens_center=None, lens_radius=None, view_dir=None, max_pixels=134217728))]
#[allow(clippy::too_many_arguments)]
fn read_environment<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    projection: Option<&str>,
    fov: Option<&Bound<'py, PyAny>>,
    lens_center: Option<&Bound<'py, PyAny>>,
    lens_radius: Option<&Bound<'py, PyAny>>,
    view_dir: Option<&Bound<'py, PyAny>>,
    max_pixels: u64,
) -> PyResult<Bound<'py, numpy::PyArrayDyn<f32>>> {
    let lens = arrays::lens_of(fov, lens_center, lens_radius, view_dir)?;
    let s = arrays::source(py, Some(source), "source", projection, &lens, max_pixels)?;
    Ok(arrays::env_array(py, &s.env))
}

/// The SH9 irradiance of an environment (a path, six face paths or an
/// array, read as for bake, lens keywords included): a (9, 3) float64
/// array c with E(n) = Σ_i c_i Y_i(n), real orthonormal SH with the
/// Condon–Shortley phase, in EXT_lights_image_based's order (0,0) (1,−1)
/// (1,0) (1,1) (2,−2) (2,−1) (2,0) (2,1) (2,2), directions in msenv's frame
/// (+Y up): the coefficients `msenv bake --sh` writes (there rounded to
/// f32). Lambertian radiance is kd·E/π.
#[pyfunction]
#[pyo3(signature = (source, *, projection=None, fov=None, lens_center=None, lens_radius=None, view_dir=None, max_pixels=134217728))]
#[allow(clippy::too_many_arguments)]
fn irradiance_sh<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    projection: Option<&str>,
    fov: Option<&Bound<'py, PyAny>>,
    lens_center: Option<&Bound<'py, PyAny>>,
    lens_radius: Option<&Bound<'py, PyAny>>,
    view_dir: Option<&Bound<'py, PyAny>>,
    max_pixels: u64,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let lens = arrays::lens_of(fov, lens_center, lens_radius, view_dir)?;
    let s = arrays::source(py, Some(source), "source", projection, &lens, max_pixels)?;
    let e = run(py, None, |_| msenv::sh::irradiance(&s.env))?;
    Ok(numpy::PyArray2::from_vec2(py, &e.0.iter().map(|c| c.to_vec()).collect::<Vec<_>>())?)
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
    let s = arrays::source(py, Some(source), "source", projection, &Default::default(), msenv_io::load::DEFAULT_MAX_PIXELS)?;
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
    out.set_item("ggx_volume_rho_min", d::GGX_VOLUME_RHO_MIN)?;
    out.set_item("volume_radius", d::VOLUME_RADIUS.name())?;
    out.set_item("cube_eval", d::CUBE_EVAL.name())?;
    out.set_item("volume_eval", d::VOLUME_EVAL.name())?;
    out.set_item("ibl_cube_eval", d::IBL_CUBE_EVAL.name())?;
    out.set_item("ibl_volume_eval", d::IBL_VOLUME_EVAL.name())?;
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
    m.add_function(wrap_pyfunction!(irradiance_sh, m)?)?;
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

//! A map's texels between Rust and Python: the texel format named by its
//! keyword, read-only numpy views of a map object's texels (no copy), and a
//! bake's texels replaced by what its KTX2 bytes hold.

use crate::run::value_err;
use msenv_core::pixel::Format;
use msenv_io::meta::MapMeta;
use numpy::PyArrayDyn;
use numpy::ndarray::{ArrayView, IxDyn};
use pyo3::prelude::*;
use rayon::prelude::*;

/// `format=`: a texel format by name.
pub(crate) fn format_of(name: &str) -> PyResult<Format> {
    Format::from_name(name).ok_or_else(|| value_err(format!("format='{name}': must be 'rgba16f', 'rgba32f', 'rgb9e5' or 'b10g11r11'")))
}

/// A read-only numpy view of texels owned by the map object `owner` (a
/// `Map` or an `IblMap`).
pub(crate) fn view<'py, T: pyo3::PyClass>(owner: &Bound<'py, T>, shape: &[usize], data: &[[f32; 3]]) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let flat: &[f32] = data.as_flattened();
    let v = ArrayView::from_shape(IxDyn(shape), flat).map_err(|e| value_err(e.to_string()))?;
    // SAFETY: the map is frozen (never mutated, never reallocated) and lives
    // as long as `owner`, which becomes the array's base object.
    let a = unsafe { PyArrayDyn::borrow_from_array(&v, owner.clone().into_any()) };
    a.getattr("flags")?.setattr("writeable", false)?;
    Ok(a)
}

/// Replaces a bake's texels (`levels`, in the file's order) with what its
/// KTX2 `bytes` hold, decoded in parallel into the bake's own buffers (so
/// reading the file gives the same values); the file's metadata.
pub(crate) fn decode_into(levels: Vec<&mut Vec<[f32; 3]>>, bytes: &[u8], format: Format) -> Result<MapMeta, String> {
    let k = msenv_io::ktx2::Ktx2::parse(bytes)?;
    let meta = k.meta().ok_or("a bake without metadata")??;
    if levels.len() != k.levels.len() {
        return Err(format!("{} levels baked, {} in the file", levels.len(), k.levels.len()));
    }
    let tb = format.texel_bytes();
    for (dst, src) in levels.into_iter().zip(&k.levels) {
        if src.len() != dst.len() * tb {
            return Err(format!("level of {} bytes for {} texels", src.len(), dst.len()));
        }
        dst.par_iter_mut().zip(src.par_chunks_exact(tb)).for_each(|(t, b)| *t = format.decode(b));
    }
    Ok(meta)
}

/// A map's "msenv" metadata as a Python dict.
pub(crate) fn meta_dict<'py>(py: Python<'py>, meta: &MapMeta) -> PyResult<Bound<'py, PyAny>> {
    let s = serde_json::to_string(meta).map_err(|e| value_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (s,))
}

//! The microfacet map object (issue 12): a GGX / Charlie cube chain or the
//! Lambertian irradiance cube (`msenv_core::ibl::IblChain`), or the GGX
//! volume indexed by roughness (`IblVolume`), sampled by perceptual
//! roughness as `msenv probe MAP --roughness` samples it.

use crate::arrays;
use crate::queries::{QueryArrays, eval_queries};
use crate::texels::{decode_into, format_of, view};
use crate::run::{io_err, run};
use msenv_core::ibl::{IblChain, IblVolume};
use msenv_core::pixel::Format;
use msenv_io::meta::MapMeta;
use numpy::{PyArray2, PyArrayDyn};
use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::path::{Path, PathBuf};

/// The two microfacet layouts.
pub enum Ibl {
    Chain(IblChain),
    Volume(IblVolume),
}

/// A microfacet environment map, indexed by perceptual roughness r in
/// [0, 1]: a GGX or Charlie cube mip chain (level k holds the prefilter at
/// roughness r_k; level 0 is the mirror, the source), the Lambertian
/// irradiance cube (one level, E/π), or the GGX volume (one trilinear
/// fetch at any roughness, clamped to [roughness_min, 1]).
///
/// Its texels are the values its file holds (quantised to `format`), so
/// `sample` predicts what a shader reads from `save`'s output. Made by
/// `msenv.bake(lobe=...)` or read by `msenv.open`; immutable.
#[pyclass(frozen, module = "msenv", name = "IblMap")]
pub struct PyIblMap {
    pub ibl: Ibl,
    pub meta: MapMeta,
    pub format: Format,
    /// The KTX2 file of exactly this map and metadata (a bake's bytes, or
    /// the file as read): `save` writes it as it is.
    pub bytes: Vec<u8>,
}

impl PyIblMap {
    /// The map of a bake, its texels replaced by what its file holds.
    pub fn baked(mut ibl: Ibl, bytes: Vec<u8>, format: Format) -> Result<Self, String> {
        let meta = match &mut ibl {
            Ibl::Chain(c) => decode_into(c.levels.iter_mut().collect(), &bytes, format)?,
            Ibl::Volume(v) => decode_into(vec![&mut v.data], &bytes, format)?,
        };
        Ok(PyIblMap { ibl, meta, format, bytes })
    }

    /// Reads a microfacet file (`bytes` its contents; `volume`: a 3-D texture).
    pub fn read(path: &Path, bytes: Vec<u8>, format: Format, volume: bool) -> msenv_io::error::Result<Self> {
        let (ibl, meta) = if volume {
            let (v, m) = msenv_io::ktx2::read_ibl_volume(path)?;
            (Ibl::Volume(v), m)
        } else {
            let (c, m) = msenv_io::ktx2::read_ibl(path)?;
            (Ibl::Chain(c), m)
        };
        Ok(PyIblMap { ibl, meta, format, bytes })
    }

    fn encode(&self, format: Option<&str>) -> PyResult<Vec<u8>> {
        let f = format.map(format_of).transpose()?.unwrap_or(self.format);
        if f == self.format {
            return Ok(self.bytes.clone());
        }
        let mut meta = self.meta.clone();
        meta.format = f.name().into();
        Ok(match &self.ibl {
            Ibl::Chain(c) => msenv_io::ktx2::ibl_bytes(c, f, &meta),
            Ibl::Volume(v) => msenv_io::ktx2::ibl_volume_bytes(v, f, &meta),
        })
    }

    fn chain(&self, what: &str) -> PyResult<&IblChain> {
        match &self.ibl {
            Ibl::Chain(c) => Ok(c),
            Ibl::Volume(_) => Err(PyAttributeError::new_err(format!("{what} is a cube chain's; a volume has voxels, roughness_min, rho_min and radius"))),
        }
    }

    fn volume(&self, what: &str) -> PyResult<&IblVolume> {
        match &self.ibl {
            Ibl::Volume(v) => Ok(v),
            Ibl::Chain(_) => Err(PyAttributeError::new_err(format!("{what} is a volume's; a cube chain has levels, level_roughness and roughness_mapping"))),
        }
    }
}

#[pymethods]
impl PyIblMap {
    /// "cube" or "volume".
    #[getter]
    fn layout(&self) -> &'static str {
        match &self.ibl {
            Ibl::Chain(_) => "cube",
            Ibl::Volume(_) => "volume",
        }
    }

    /// The lobe it is prefiltered with: "ggx", "charlie" or "lambertian".
    #[getter]
    fn lobe(&self) -> &'static str {
        match &self.ibl {
            Ibl::Chain(c) => c.lobe.name(),
            Ibl::Volume(v) => v.lobe.name(),
        }
    }

    /// Cube face size of level 0, or the volume's side N.
    #[getter]
    fn size(&self) -> usize {
        match &self.ibl {
            Ibl::Chain(c) => c.size,
            Ibl::Volume(v) => v.size,
        }
    }

    /// Texel format of the file ("rgba16f", …); the texels are quantised to it.
    #[getter]
    fn format(&self) -> &'static str {
        self.format.name()
    }

    /// Cube: the roughness r_k each level holds (level 0: r = 0, the mirror).
    #[getter]
    fn level_roughness(&self) -> PyResult<Vec<f64>> {
        let c = self.chain("level_roughness")?;
        Ok((0..c.levels.len()).map(|k| c.roughness(k)).collect())
    }

    /// Cube: roughness ↔ mip level, "gltf" (lod = r·(levels−1)) or
    /// "filament" (lod = (levels−1)·r·(2−r)).
    #[getter]
    fn roughness_mapping(&self) -> PyResult<&'static str> {
        Ok(self.chain("roughness_mapping")?.mapping.name())
    }

    /// Volume: the smallest roughness stored (its outer shell); sharper
    /// queries read it.
    #[getter]
    fn roughness_min(&self) -> PyResult<f64> {
        Ok(self.volume("roughness_min")?.radius.r_min)
    }

    /// Volume: the radius of r = 1 (the shells inside hold r = 1).
    #[getter]
    fn rho_min(&self) -> PyResult<f64> {
        Ok(self.volume("rho_min")?.radius.rho_min)
    }

    /// Volume: the roughness-to-radius function, "log" or "linear".
    #[getter]
    fn radius(&self) -> PyResult<&'static str> {
        Ok(self.volume("radius")?.radius.kind.name())
    }

    /// Cube: the mip levels as read-only (6, n, n, 3) float32 arrays, faces
    /// +X -X +Y -Y +Z -Z, [face, row j, column i]; views of the map's own
    /// memory (no copy; `.copy()` one to modify it).
    #[getter]
    fn levels<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyList>> {
        let py = slf.py();
        let me = slf.get();
        let c = me.chain("levels")?;
        let mut out = vec![];
        for (k, level) in c.levels.iter().enumerate() {
            let n = c.level_size(k);
            out.push(view(&slf, &[6, n, n, 3], level)?);
        }
        PyList::new(py, out)
    }

    /// Volume: the N³ voxels as a read-only (N, N, N, 3) float32 array
    /// indexed [k, j, i] (voxel (i, j, k) has its centre at p =
    /// 2·((i,j,k)+½)/N − 1 and holds P(p/|p|, r(|p|)) sharpened for the
    /// trilinear fetch: the metadata's `quantity` says how); a view of the
    /// map's memory (no copy).
    #[getter]
    fn voxels<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let me = slf.get();
        let v = me.volume("voxels")?;
        let n = v.size;
        view(&slf, &[n, n, n, 3], &v.data)
    }

    /// Cube: the fractional mip level lod(r) a shader reads; volume: the
    /// radius ρ(r) (r clamped to [roughness_min, 1]). Vectorised over a
    /// numpy array.
    fn coordinate<'py>(&self, py: Python<'py>, roughness: &Bound<'py, PyAny>) -> PyResult<Py<PyAny>> {
        let f = |r: f64| match &self.ibl {
            Ibl::Chain(c) => c.mapping.lod(r, c.levels.len()),
            Ibl::Volume(v) => v.radius.rho(r),
        };
        arrays::map_numbers(py, roughness, "roughness", f)
    }

    /// The file's "msenv" metadata as a dict (layout, lobe, the roughness
    /// mapping and its parameters, source, format, quality, …).
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::texels::meta_dict(py, &self.meta)
    }

    /// sample(dirs, roughness, *, threads=None) -> (N, 3) float32
    ///
    /// The prefiltered radiance P(d, r) as a GPU reads it from this map's
    /// file (the chain: seamless trilinear cube fetch at lod(r); the volume:
    /// one trilinear clamped fetch at radius ρ(r)), for every row: `dirs`
    /// (N, 3) float32/float64 (normalised for you; finite and non-zero),
    /// `roughness` (N,) or one number, perceptual roughness in [0, 1]
    /// (ignored by the Lambertian cube). The same numbers `msenv probe MAP
    /// --roughness r` prints. All cores, GIL released.
    #[pyo3(signature = (dirs, roughness, *, threads=None))]
    fn sample<'py>(&self, py: Python<'py>, dirs: &Bound<'py, PyAny>, roughness: &Bound<'py, PyAny>, threads: Option<usize>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let qa = QueryArrays::named(dirs, roughness, "roughness")?;
        qa.check_range("roughness", 0.0, 1.0)?;
        let q = qa.queries();
        match &self.ibl {
            Ibl::Chain(c) => eval_queries(py, &q, threads, |d, r| c.sample(d, r)),
            Ibl::Volume(v) => eval_queries(py, &q, threads, |d, r| v.sample(d, r)),
        }
    }

    /// save(path, format=None)
    ///
    /// Writes the map as KTX2 with its metadata, atomically. `format`
    /// (default: the map's own) re-quantises the texels: 'rgba16f',
    /// 'rgba32f', 'rgb9e5' or 'b10g11r11'. A bake saved in its own format is
    /// byte-identical to `msenv bake --lobe …`'s file.
    #[pyo3(signature = (path, format=None))]
    fn save(&self, py: Python<'_>, path: PathBuf, format: Option<&str>) -> PyResult<()> {
        let bytes = self.encode(format)?;
        run(py, None, |_| msenv_io::save::atomic_write(&path, &bytes))?.map_err(io_err)
    }

    /// The KTX2 bytes `save` would write.
    #[pyo3(signature = (format=None))]
    fn to_bytes<'py>(&self, py: Python<'py>, format: Option<&str>) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        Ok(pyo3::types::PyBytes::new(py, &self.encode(format)?))
    }

    fn __repr__(&self) -> String {
        match &self.ibl {
            Ibl::Chain(c) => {
                let r: Vec<String> = (0..c.levels.len()).map(|k| format!("{:.3}", c.roughness(k))).collect();
                format!("<msenv.IblMap {} cube {}² × {} level(s), {} mapping, r = {}, {}>", c.lobe.name(), c.size, c.levels.len(), c.mapping.name(), r.join(" "), self.format.name())
            }
            Ibl::Volume(v) => format!(
                "<msenv.IblMap {} volume {}³, r = {} … 1, rho {} (rho_min {}), {}>",
                v.lobe.name(),
                v.size,
                v.radius.r_min,
                v.radius.kind.name(),
                v.radius.rho_min,
                self.format.name()
            ),
        }
    }
}

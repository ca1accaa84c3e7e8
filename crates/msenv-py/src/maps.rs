//! The map object, the bake and the exact reference.

use crate::arrays;
use crate::queries::{QueryArrays, sample_queries};
use crate::texels::{decode_into, format_of, view};
use crate::run::{err, io_err, run, value_err};
use crate::ibl::{Ibl, PyIblMap};
use msenv::{BakeOptions, Device, LayoutChoice, Layouts, Plan};
use msenv_core::ibl::{IblLobe, RoughnessMapping};
use msenv_core::DVec3;
use msenv_core::filter::{Evaluation, Quality};
use msenv_core::layout::{CubeChain, LevelMap, Map, RadiusKind};
use msenv_core::pixel::Format;
use msenv_io::meta::MapMeta;
use numpy::ndarray::Array2;
use numpy::{PyArray2, PyArrayDyn};
use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;
use pyo3::types::PyList;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// A multi-scale environment map (cube mip chain or volume): S(d, s) for any
/// direction d and shininess s, sampled exactly as a GPU samples the file.
///
/// Its texels are the values its file holds (quantised to `format`), so
/// `sample` predicts what a shader reads from `save`'s output. Made by
/// `msenv.bake` or read by `msenv.open`; immutable.
#[pyclass(frozen, module = "msenv", name = "Map")]
pub struct PyMap {
    pub map: Map,
    pub meta: MapMeta,
    pub format: Format,
    /// The KTX2 file of exactly this map and metadata, when known (a bake's
    /// bytes, or an msenv file as read): `save` writes it as it is.
    pub bytes: Option<Vec<u8>>,
    /// A cube's padded levels and lod table, built on the first `sample`.
    pub cube_sampler: std::sync::OnceLock<msenv_core::layout::CubeSampler>,
}

#[pymethods]
impl PyMap {
    /// "cube" or "volume".
    #[getter]
    fn layout(&self) -> &'static str {
        self.map.name()
    }

    /// Cube face size of level 0, or the volume's side N.
    #[getter]
    fn size(&self) -> usize {
        match &self.map {
            Map::Cube(c) => c.size,
            Map::Volume(v) => v.size,
        }
    }

    /// Texel format of the file ("rgba16f", …); the texels are quantised to it.
    #[getter]
    fn format(&self) -> &'static str {
        self.format.name()
    }

    /// The sharpest shininess stored.
    #[getter]
    fn s_max(&self) -> f64 {
        self.map.s_max()
    }

    /// Cube: the shininess of each level (level k holds S(·, s_k)).
    #[getter]
    fn level_shininess(&self) -> PyResult<Vec<f64>> {
        match &self.map {
            Map::Cube(c) => Ok((0..c.map.levels).map(|k| c.map.shininess(k)).collect()),
            Map::Volume(_) => Err(PyAttributeError::new_err("a volume map has no levels (see voxels and rho())")),
        }
    }

    /// Cube: the mip levels as read-only (6, n, n, 3) float32 arrays, faces
    /// +X -X +Y -Y +Z -Z, [face, row j, column i]; views of the map's own
    /// memory (no copy; `.copy()` one to modify it).
    #[getter]
    fn levels<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyList>> {
        let py = slf.py();
        let me = slf.get();
        let Map::Cube(c) = &me.map else {
            return Err(PyAttributeError::new_err("a volume map has voxels, not levels"));
        };
        let mut out = vec![];
        for (k, level) in c.levels.iter().enumerate() {
            let n = c.level_size(k);
            out.push(view(&slf, &[6, n, n, 3], level)?);
        }
        PyList::new(py, out)
    }

    /// Volume: the N³ voxels as a read-only (N, N, N, 3) float32 array indexed
    /// [k, j, i] (voxel (i, j, k) has its centre at p = 2·((i,j,k)+½)/N − 1 and
    /// holds S(p/|p|, ρ⁻¹(|p|)) sharpened for the trilinear fetch: the
    /// metadata's `quantity` says how); a view of the map's memory (no copy).
    #[getter]
    fn voxels<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let me = slf.get();
        let Map::Volume(v) = &me.map else {
            return Err(PyAttributeError::new_err("a cube map has levels, not voxels"));
        };
        let n = v.size;
        view(&slf, &[n, n, n, 3], &v.data)
    }

    /// Volume: the radius ρ(s) at which shininess s is stored; cube: the
    /// fractional mip level lod(s). Vectorised over a numpy array.
    fn coordinate<'py>(&self, py: Python<'py>, shininess: &Bound<'py, PyAny>) -> PyResult<Py<PyAny>> {
        let f = |s: f64| match &self.map {
            Map::Volume(v) => v.map.rho(s),
            Map::Cube(c) => c.map.lod(s),
        };
        arrays::map_numbers(py, shininess, "shininess", f)
    }

    /// The file's "msenv" metadata as a dict (layout, the shininess mapping
    /// and its parameters, source, format, quality, …).
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::texels::meta_dict(py, &self.meta)
    }

    /// sample(dirs, shininess, *, threads=None) -> (N, 3) float32
    ///
    /// S(d, s) as a GPU reads it from this map's file (trilinear clamped
    /// volume fetch, or seamless trilinear cube fetch at lod(s)), for every
    /// row: `dirs` (N, 3) float32/float64 (normalised for you; finite and
    /// non-zero), `shininess` (N,) or one number (finite, ≥ 0). The same
    /// numbers `msenv probe MAP --queries` prints. All cores, GIL released.
    #[pyo3(signature = (dirs, shininess, *, threads=None))]
    fn sample<'py>(&self, py: Python<'py>, dirs: &Bound<'py, PyAny>, shininess: &Bound<'py, PyAny>, threads: Option<usize>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let qa = QueryArrays::new(dirs, shininess)?;
        let q = qa.queries();
        match &self.map {
            // Built once (one pass over the texels), then every call reuses it.
            Map::Cube(c) => sample_queries(py, &q, threads, self.cube_sampler.get_or_init(|| c.sampler())),
            Map::Volume(_) => sample_queries(py, &q, threads, &self.map),
        }
    }

    /// save(path, format=None)
    ///
    /// Writes the map as KTX2 with its metadata, atomically. `format`
    /// (default: the map's own) re-quantises the texels: 'rgba16f',
    /// 'rgba32f', 'rgb9e5' or 'b10g11r11'. A bake saved in its own format is
    /// byte-identical to `msenv bake`'s file.
    #[pyo3(signature = (path, format=None))]
    fn save(&self, py: Python<'_>, path: PathBuf, format: Option<&str>) -> PyResult<()> {
        let f = format.map(format_of).transpose()?.unwrap_or(self.format);
        let bytes = match (&self.bytes, f == self.format) {
            (Some(b), true) => b.clone(),
            _ => {
                let mut meta = self.meta.clone();
                meta.format = f.name().into();
                msenv::map::to_ktx2(&self.map, f, &meta)
            }
        };
        run(py, None, |_| msenv_io::save::atomic_write(&path, &bytes))?.map_err(io_err)
    }

    /// The KTX2 bytes `save` would write.
    #[pyo3(signature = (format=None))]
    fn to_bytes<'py>(&self, py: Python<'py>, format: Option<&str>) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let f = format.map(format_of).transpose()?.unwrap_or(self.format);
        let b = match (&self.bytes, f == self.format) {
            (Some(b), true) => b.clone(),
            _ => {
                let mut meta = self.meta.clone();
                meta.format = f.name().into();
                msenv::map::to_ktx2(&self.map, f, &meta)
            }
        };
        Ok(pyo3::types::PyBytes::new(py, &b))
    }

    fn __repr__(&self) -> String {
        match &self.map {
            Map::Cube(c) => format!("<msenv.Map cube {}² × {} levels, s = {} … {:.4}, {}>", c.size, c.map.levels, c.map.s_max, c.map.shininess(c.map.levels - 1), self.format.name()),
            Map::Volume(v) => format!("<msenv.Map volume {}³, s = 1 … {}, rho {} (rho_min {}), {}>", v.size, v.map.s_max, v.map.kind.name(), v.map.rho_min, self.format.name()),
        }
    }
}

fn quality_of(s: &str) -> PyResult<Quality> {
    match s {
        "draft" => Ok(Quality::Draft),
        "default" => Ok(Quality::Default),
        "high" => Ok(Quality::High),
        _ => Err(value_err(format!("quality='{s}': must be 'draft', 'default' or 'high'"))),
    }
}

pub fn eval_of(s: &str) -> PyResult<Option<Evaluation>> {
    match s {
        "auto" => Ok(None),
        "texel" => Ok(Some(Evaluation::TexelCentres)),
        "rows" => Ok(Some(Evaluation::RowKernels)),
        "domes" => Ok(Some(Evaluation::Domes)),
        "harmonics" => Ok(Some(Evaluation::Harmonics)),
        _ => Err(value_err(format!("eval='{s}': must be 'auto', 'texel', 'rows', 'domes' or 'harmonics'"))),
    }
}

pub fn layouts_of(s: &str) -> PyResult<Layouts> {
    match s {
        "both" => Ok(Layouts::Both),
        "cube" => Ok(Layouts::Cube),
        "volume" => Ok(Layouts::Volume),
        _ => Err(value_err(format!("layout='{s}': must be 'both', 'cube' or 'volume'"))),
    }
}

/// The PyMap of a baked layout, its texels replaced by what its file holds
/// (`msenv::map::read` of the file gives the same values).
fn baked_map(mut map: Map, bytes: Vec<u8>, format: Format) -> Result<PyMap, String> {
    let meta = match &mut map {
        Map::Cube(c) => decode_into(c.levels.iter_mut().collect(), &bytes, format)?,
        Map::Volume(v) => decode_into(vec![&mut v.data], &bytes, format)?,
    };
    Ok(PyMap { map, meta, format, bytes: Some(bytes), cube_sampler: Default::default() })
}

/// `layout=`: the layouts, or the irradiance cube (None: the lobe's default).
fn layout_choice_of(s: &str) -> PyResult<LayoutChoice> {
    match s {
        "both" => Ok(LayoutChoice::Both),
        "cube" => Ok(LayoutChoice::Cube),
        "volume" => Ok(LayoutChoice::Volume),
        "irradiance" => Ok(LayoutChoice::Irradiance),
        _ => Err(value_err(format!("layout='{s}': must be 'both', 'cube', 'volume' or 'irradiance'"))),
    }
}

fn lobe_of(s: &str) -> PyResult<Option<IblLobe>> {
    match s {
        "phong" => Ok(None),
        "ggx" => Ok(Some(IblLobe::Ggx)),
        "charlie" => Ok(Some(IblLobe::Charlie)),
        "lambertian" => Ok(Some(IblLobe::Lambertian)),
        _ => Err(value_err(format!("lobe='{s}': must be 'phong', 'ggx', 'charlie' or 'lambertian'"))),
    }
}

/// Prefilters an environment into multi-scale map(s), as `msenv bake` does
/// (the same options, defaults and bytes).
///
/// Arguments:
///   source: the environment. None: the embedded CC0 sunset. A path (str or
///     os.PathLike) to a lat-long panorama or cube cross (.hdr, .exr, .png,
///     .jpg); a list of six face paths +X -X +Y -Y +Z -Z; or a float array:
///     (H, W, 3) lat-long (2:1) or cross (4:3 horizontal, 3:4 vertical),
///     or (6, n, n, 3) faces, linear radiance, finite and ≥ 0.
///   layout: 'both' (returns Maps(cube, volume)), 'cube' or 'volume'
///     (returns that one map), or 'irradiance' (the Lambertian cube, the
///     same as lobe='lambertian'). Default: 'both' for the Phong lobe, the
///     cube chain for a microfacet lobe.
///   lobe: the lobe the maps are prefiltered with: 'phong' (default: the
///     paper's maps, indexed by shininess; returns Map objects), or a map
///     for glTF's split sum indexed by perceptual roughness (returns IblMap
///     objects): 'ggx' (specular: the cube chain, or with layout='volume' /
///     'both' also the GGX volume), 'charlie' (sheen, cube chain only) or
///     'lambertian' (the irradiance cube, 32² × 1 level of E/π).
///   roughness_mapping: roughness ↔ mip level of a ggx / charlie chain:
///     'gltf' (default, lod = r·(levels−1): glTF-IBL-Sampler, the glTF
///     Sample Viewer) or 'filament' (lod = (levels−1)·r·(2−r)); recorded in
///     the file.
///   roughness_min: the GGX volume's smallest roughness, in (0, 1), held by
///     its outer shell (sharper queries blend the mirror into it); default 0.1486. Only for
///     lobe='ggx' with layout='volume' or 'both'.
///   size: cube face size or volume side for a single layout (ambiguous
///     with layout='both': use cube_size / volume_size).
///   cube_size: cube face size of level 0 (default 256; 32 for the
///     irradiance cube).
///   volume_size: side N of the N³ volume (default 128).
///   levels: cube mip levels (default 8, at most log2(size)+1; the
///     irradiance cube has 1).
///   shininess_max: sharpest shininess stored (cube level 0 / the volume's
///     outer shell); default 2048 for the cube, 1024 for the volume. Phong only.
///   quality: filter effort, 'draft' | 'default' | 'high' (source texels per
///     lobe width 1.5 / 2.5 / 4, truncation tolerance 1e-2 / 1e-2 / 1e-3).
///   format: texel format of the file, 'rgba16f' | 'rgba32f' | 'rgb9e5' |
///     'b10g11r11'; the returned maps hold the texels quantised to it.
///   eval: where the filter evaluates: 'auto' (rows for the cube,
///     harmonics for the volume), 'texel', 'rows', 'domes' or 'harmonics'
///     (the last two Phong's; the microfacet maps evaluate at texel centres
///     or by rows).
///   device: 'cpu' (all cores) or 'gpu' (WGSL compute; texel evaluation,
///     every lobe).
///   radius: the Phong volume's shininess-to-radius function, 'log' or 'sqrt'.
///   rho_min: the volume radius of s = 1 (Phong, default 0.15) or r = 1
///     (GGX, default 0.25): the centre is singular.
///   projection: how to read the source: 'latlong', 'hcross', 'vcross' or
///     'faces' (default: from its shape).
///   fov, lens_center, lens_radius, view_dir: the lens of a disk
///     projection, as `--fov`, `--lens-center`, `--lens-radius`, `--view-dir`:
///     field of view in degrees (a number, or (front, back) for
///     dual-fisheye); the circle's centre (x, y) in pixels from the top-left
///     corner ((x1, y1, x2, y2) for dual-fisheye); its radius in pixels (one,
///     or one per lens); where the camera looks (x, y, z), default −Z.
///   max_pixels: refuse files whose header claims more pixels (2**27).
///   out: also write the file(s) as `msenv bake -o OUT` names them
///     (OUT.cube.ktx2 and OUT.volume.ktx2 for layout='both'; OUT.ggx.ktx2
///     and OUT.ggx-volume.ktx2 for a GGX bake of both; one layout: OUT).
///   dump: a directory: also write every level as EXR and a contact sheet
///     PNG there (the source and its pyramid, the cube levels, the volume at
///     the same shininess or roughness values), as `msenv bake --dump DIR`
///     does.
///   sh: also write the environment's SH9 irradiance as JSON (needs out:
///     OUT.sh.json, what `msenv bake --sh` writes: the nine coefficients in
///     EXT_lights_image_based's order; `msenv.irradiance_sh` returns them).
///   threads: worker threads (default: all cores).
///
/// Returns a Map (Phong) or an IblMap (a microfacet lobe), or for
/// layout='both' a Maps(cube, volume) named tuple of them. Raises
/// ValueError for bad options (naming them), OSError for files,
/// RuntimeError for the GPU. The GIL is released; Ctrl-C interrupts the
/// bake (KeyboardInterrupt).
#[pyfunction]
#[pyo3(signature = (source=None, *, layout=None, lobe="phong", roughness_mapping="gltf", roughness_min=None, size=None, cube_size=None, volume_size=None, levels=None, shininess_max=None, quality="default", format="rgba16f", eval="auto", device="cpu", radius="log", rho_min=None, projection=None, fov=None, lens_center=None, lens_radius=None, view_dir=None, max_pixels=134217728, out=None, dump=None, sh=false, threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn bake<'py>(
    py: Python<'py>,
    source: Option<&Bound<'py, PyAny>>,
    layout: Option<&str>,
    lobe: &str,
    roughness_mapping: &str,
    roughness_min: Option<f64>,
    size: Option<usize>,
    cube_size: Option<usize>,
    volume_size: Option<usize>,
    levels: Option<usize>,
    shininess_max: Option<f64>,
    quality: &str,
    format: &str,
    eval: &str,
    device: &str,
    radius: &str,
    rho_min: Option<f64>,
    projection: Option<&str>,
    fov: Option<&Bound<'py, PyAny>>,
    lens_center: Option<&Bound<'py, PyAny>>,
    lens_radius: Option<&Bound<'py, PyAny>>,
    view_dir: Option<&Bound<'py, PyAny>>,
    max_pixels: u64,
    out: Option<PathBuf>,
    dump: Option<&Bound<'py, PyAny>>,
    sh: bool,
    threads: Option<usize>,
) -> PyResult<Py<PyAny>> {
    let dump = match dump.filter(|d| !d.is_none()) {
        Some(d) => Some(arrays::path_of(d).ok_or_else(|| value_err("dump: a directory path"))?),
        None => None,
    };
    let layout = layout.map(layout_choice_of).transpose()?;
    let lobe = lobe_of(lobe)?;
    let roughness_mapping = RoughnessMapping::from_name(roughness_mapping)
        .ok_or_else(|| value_err(format!("roughness_mapping='{roughness_mapping}': must be 'gltf' or 'filament'")))?;
    let (lobe, layouts) = msenv::lobe_and_layouts(lobe, layout).map_err(err)?;
    let device = match device {
        "cpu" => Device::Cpu,
        "gpu" => Device::Gpu,
        _ => return Err(value_err(format!("device='{device}': must be 'cpu' or 'gpu'"))),
    };
    let radius = RadiusKind::from_name(radius).ok_or_else(|| value_err(format!("radius='{radius}': must be 'log' or 'sqrt'")))?;
    let opts = BakeOptions {
        layouts,
        size,
        cube_size,
        volume_size,
        levels,
        shininess_max,
        quality: quality_of(quality)?,
        format: format_of(format)?,
        eval: eval_of(eval)?,
        device,
        radius,
        rho_min,
        lobe,
        roughness_mapping,
        roughness_min,
    };
    let plan = Plan::from_options(&opts).map_err(err)?;
    let lens = arrays::lens_of(fov, lens_center, lens_radius, view_dir)?;
    let sh_path = match (&out, sh) {
        (Some(o), true) => Some(msenv::sh::output_path(o)),
        (None, true) => return Err(value_err("sh=True writes OUT.sh.json: give out=")),
        _ => None,
    };
    let src = arrays::source(py, source, "source", projection, &lens, max_pixels)?;
    let outs = match &out {
        Some(o) => plan.outputs(o, true),
        None => msenv::Outputs { cube: None, volume: None },
    };
    for o in outs.cube.iter().chain(outs.volume.iter()).chain(sh_path.iter()) {
        let canon = |p: &Path| std::fs::canonicalize(p).ok();
        if let Some(c) = canon(o)
            && src.paths.iter().any(|i| canon(i).as_ref() == Some(&c))
        {
            return Err(value_err(format!("out: {} would overwrite an input file", o.display())));
        }
    }
    let (baked, _) = run(py, threads, |w| msenv::bake(&src.env, &plan, &src.source, src.file_size, dump.as_deref(), &crate::run::WatchBars(w)))?.map_err(err)?;
    if let Some(p) = &sh_path {
        let json = run(py, threads, |_| msenv::sh::json(&src.env, &src.source))?;
        run(py, None, |_| msenv_io::save::atomic_write(p, json.as_bytes()))?.map_err(io_err)?;
    }
    let f = plan.format;
    let write = |path: &Option<PathBuf>, bytes: &[u8]| -> PyResult<()> {
        match path {
            Some(p) => run(py, None, |_| msenv_io::save::atomic_write(p, bytes))?.map_err(io_err),
            None => Ok(()),
        }
    };
    let internal = |e: String| value_err(format!("internal: {e}"));
    let mut made: Vec<Py<PyAny>> = vec![];
    if let Some(c) = baked.cube {
        write(&outs.cube, &c.bytes)?;
        let m = run(py, threads, |_| baked_map(Map::Cube(c.chain), c.bytes, f))?.map_err(internal)?;
        made.push(Py::new(py, m)?.into_any());
    }
    if let Some(c) = baked.ibl {
        write(&outs.cube, &c.bytes)?;
        let m = run(py, threads, |_| PyIblMap::baked(Ibl::Chain(c.chain), c.bytes, f))?.map_err(internal)?;
        made.push(Py::new(py, m)?.into_any());
    }
    if let Some(v) = baked.volume {
        write(&outs.volume, &v.bytes)?;
        let m = run(py, threads, |_| baked_map(Map::Volume(v.volume), v.bytes, f))?.map_err(internal)?;
        made.push(Py::new(py, m)?.into_any());
    }
    if let Some(v) = baked.ibl_volume {
        write(&outs.volume, &v.bytes)?;
        let m = run(py, threads, |_| PyIblMap::baked(Ibl::Volume(v.volume), v.bytes, f))?.map_err(internal)?;
        made.push(Py::new(py, m)?.into_any());
    }
    match <[Py<PyAny>; 2]>::try_from(made) {
        Ok([c, v]) => {
            let maps = py.import("msenv")?.getattr("Maps")?;
            Ok(maps.call1((c, v))?.unbind())
        }
        Err(mut one) => one.pop().ok_or_else(|| value_err("layout: the bake made no map")),
    }
}

/// Reads a .ktx2 map. Files msenv wrote carry their shininess (or
/// roughness) mapping in their "msenv" metadata: a Phong map opens as a
/// Map, a microfacet one (NAME.ggx.ktx2, NAME.ggx-volume.ktx2,
/// NAME.charlie.ktx2, NAME.irradiance.ktx2 from `msenv bake --lobe …`) as
/// an IblMap. A cube map another tool wrote (libktx,
/// glTF-IBL-Sampler, …) has none: give the schedule its levels follow,
/// level k holding s_max / ratio**k (ValueError otherwise: without it the
/// map cannot be sampled by shininess). Raises OSError for unreadable or
/// malformed files, naming the file.
#[pyfunction]
#[pyo3(name = "open", signature = (path, *, s_max=None, ratio=None))]
pub fn open_map(py: Python<'_>, path: PathBuf, s_max: Option<f64>, ratio: Option<f64>) -> PyResult<Py<PyAny>> {
    let k = run(py, None, |_| msenv_io::ktx2::Ktx2::read_file(&path))?.map_err(io_err)?;
    let bytes = std::fs::read(&path).map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: cannot read: {e}", path.display())))?;
    let format = k.format().ok_or_else(|| pyo3::exceptions::PyOSError::new_err(format!("{}: vkFormat {} is not one msenv decodes (rgba16f, rgba32f, rgb9e5, b10g11r11)", path.display(), k.vk_format)))?;
    if let Some(meta) = k.meta() {
        if s_max.is_some() || ratio.is_some() {
            return Err(value_err(format!("s_max/ratio: {} carries msenv metadata, which gives its mapping", path.display())));
        }
        // A microfacet map (GGX / Charlie chain, irradiance cube, GGX volume).
        if meta.is_ok_and(|m| m.shininess.is_microfacet().is_some()) {
            let volume = k.depth > 0;
            let m = run(py, None, |_| PyIblMap::read(&path, bytes, format, volume))?.map_err(io_err)?;
            return Ok(Py::new(py, m)?.into_any());
        }
        let (map, meta) = run(py, None, |_| msenv::map::read(&path))?.map_err(err)?;
        return Ok(Py::new(py, PyMap { map, meta, format, bytes: Some(bytes), cube_sampler: Default::default() })?.into_any());
    }
    let (Some(s_max), Some(ratio)) = (s_max, ratio) else {
        return Err(value_err(format!(
            "{}: KTX2 file has no msenv metadata, so its shininess mapping is unknown; for a cube map \
             another tool wrote, pass s_max= and ratio= (level k holds s_max/ratio**k)",
            path.display()
        )));
    };
    if k.faces != 6 {
        return Err(value_err(format!("{}: not a cube map (faceCount {}): only cube maps can be opened without msenv metadata", path.display(), k.faces)));
    }
    if !(s_max.is_finite() && s_max > 0.0 && ratio.is_finite() && ratio > 1.0) {
        return Err(value_err(format!("s_max={s_max}, ratio={ratio}: need s_max > 0 and ratio > 1")));
    }
    let lm = LevelMap { s_max, ratio, levels: k.levels.len() };
    let levels = (0..k.levels.len())
        .map(|i| k.decode_level(i))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|m| pyo3::exceptions::PyOSError::new_err(format!("{}: {m}", path.display())))?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let meta = MapMeta {
        msenv: env!("CARGO_PKG_VERSION").into(),
        layout: "cube".into(),
        quantity: "as the tool that wrote the file defines it (no msenv metadata); shininess schedule given to msenv.open".into(),
        directions: msenv_io::meta::DIRECTIONS.into(),
        shininess: msenv_io::meta::ShininessMeta::cube(&lm),
        source: name,
        source_size: [k.width as usize, k.height as usize],
        format: format.name().into(),
        quality: "unknown".into(),
        energy_dropped: 0.0,
        texels_per_sigma: 0.0,
        evaluation: "unknown".into(),
    };
    Ok(Py::new(py, PyMap { map: Map::Cube(CubeChain { size: k.width as usize, map: lm, levels }), meta, format, bytes: None, cube_sampler: Default::default() })?.into_any())
}

/// The exact reference S(d, s) = (s+1)/(2π) Σ_j L_j ΔΩ_j max(0, d·ω_j)^s
/// over every texel of `source` (a path, six face paths, or an array, as
/// for bake), in f64, nothing truncated: what `msenv probe --exact`
/// prints. `dirs` (N, 3) (normalised for you), `shininess` (N,) or one
/// number ≥ 0. With `lobe` "ggx", "charlie" or "lambertian" the third
/// argument is the perceptual roughness r in (0, 1] and the result the
/// exact prefilter integral Σ_j L_j ΔΩ_j K(d·ω_j) of that lobe (what
/// `msenv probe --exact --lobe` prints; Lambertian: E/π, r ignored).
/// `projection` and the lens keywords (fov, lens_center, lens_radius,
/// view_dir) read the source as for bake. All cores, GIL released, Ctrl-C
/// interrupts.
#[pyfunction]
#[pyo3(signature = (source, dirs, shininess, *, lobe="phong", projection=None, fov=None, lens_center=None, lens_radius=None, view_dir=None, max_pixels=134217728, threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn exact<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    dirs: &Bound<'py, PyAny>,
    shininess: &Bound<'py, PyAny>,
    lobe: &str,
    projection: Option<&str>,
    fov: Option<&Bound<'py, PyAny>>,
    lens_center: Option<&Bound<'py, PyAny>>,
    lens_radius: Option<&Bound<'py, PyAny>>,
    view_dir: Option<&Bound<'py, PyAny>>,
    max_pixels: u64,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let lens = arrays::lens_of(fov, lens_center, lens_radius, view_dir)?;
    let ibl = match lobe {
        "phong" => None,
        other => Some(
            msenv_core::ibl::IblLobe::from_name(other)
                .ok_or_else(|| value_err(format!("lobe='{other}': must be 'phong', 'ggx', 'charlie' or 'lambertian'")))?,
        ),
    };
    let qa = QueryArrays::new(dirs, shininess)?;
    let q = qa.queries();
    q.check()?;
    if let Some(l) = ibl {
        for i in 0..q.n {
            let r = q.get(i).1;
            if l != msenv_core::ibl::IblLobe::Lambertian && !(r > 0.0 && r <= 1.0) {
                return Err(value_err(format!(
                    "roughness[{i}] = {r}: must be in (0, 1] for lobe='{lobe}' (0 is the mirror: the source itself)"
                )));
            }
        }
    }
    let src = arrays::source(py, Some(source), "source", projection, &lens, max_pixels)?;
    let n = q.n;
    let out = run(py, threads, |w| {
        let r = msenv_core::reference::ExactReference::new(&src.env);
        let queries: Vec<(DVec3, f64)> = (0..n).map(|i| {
            let (d, s) = q.get(i);
            (d.normalize(), s)
        }).collect();
        // The reference's own `eval_many` reports after each query; checking
        // before each one stops within one query per thread on Ctrl-C.
        queries
            .par_iter()
            .map(|&(d, s)| {
                w.check();
                match ibl {
                    None => r.eval(d, s),
                    Some(l) => {
                        let k = l.kernel(msenv_core::microfacet::PerceptualRoughness(s.max(1e-6))).expect("roughness checked");
                        r.eval_kernel(d, &k)
                    }
                }
            })
            .collect::<Vec<_>>()
    })?;
    Ok(PyArray2::from_owned_array(py, Array2::from_shape_vec((n, 3), out.into_flattened()).expect("n × 3")))
}

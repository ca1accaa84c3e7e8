//! Queries from numpy: directions (N, 3) and shininess or roughness (N,)
//! or one number, borrowed without a copy, checked as they are read, and
//! answered off the GIL on all cores in chunks (a cancel is seen between
//! chunks) by a [`Sampler`].

use crate::arrays::{self, Slice, check_shape, floats};
use crate::run::{run, value_err};
use msenv_core::DVec3;
use msenv_core::layout::Map;
use numpy::PyArray2;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use rayon::prelude::*;

/// Directions (N, 3) and shininess (N,) or a scalar, checked.
pub struct Queries<'a> {
    pub dirs: Slice<'a>,
    pub s: Result<f64, Slice<'a>>,
    pub n: usize,
}

impl Queries<'_> {
    #[inline]
    pub fn get(&self, i: usize) -> (DVec3, f64) {
        let d = DVec3::new(self.dirs.get(3 * i), self.dirs.get(3 * i + 1), self.dirs.get(3 * i + 2));
        (d, match self.s {
            Ok(s) => s,
            Err(s) => s.get(i),
        })
    }
}

/// Holds the borrowed arrays of a query.
pub struct QueryArrays<'py> {
    dirs: arrays::Floats<'py>,
    s: Result<f64, arrays::Floats<'py>>,
    n: usize,
}

impl<'py> QueryArrays<'py> {
    pub fn new(dirs: &Bound<'py, PyAny>, shininess: &Bound<'py, PyAny>) -> PyResult<Self> {
        Self::named(dirs, shininess, "shininess")
    }

    /// Directions and a second value per query (or one for all), that
    /// argument called `name` in messages.
    pub fn named(dirs: &Bound<'py, PyAny>, values: &Bound<'py, PyAny>, name: &str) -> PyResult<Self> {
        let d = floats(dirs, "dirs")?;
        let mut sh = d.shape();
        if sh.len() == 1 {
            sh.insert(0, 1);
        }
        check_shape("dirs", &sh, &[None, Some(3)], "(N, 3) directions")?;
        let n = sh[0];
        let s = match values.extract::<f64>() {
            Ok(v) => Ok(v),
            Err(_) => {
                let s = floats(values, name)?;
                let ss = s.shape();
                if !(ss.len() == 1 && ss[0] == n) {
                    return Err(value_err(format!("{name}: shape {ss:?}, expected ({n},) (one per direction) or a number")));
                }
                Err(s)
            }
        };
        Ok(QueryArrays { dirs: d, s, n })
    }

    /// Refuses a second value outside [lo, hi], naming the argument `name`
    /// (the first one out of range, for an array).
    pub fn check_range(&self, name: &str, lo: f64, hi: f64) -> PyResult<()> {
        let inside = |v: f64| (lo..=hi).contains(&v);
        match &self.s {
            Ok(v) if !inside(*v) => Err(value_err(format!("{name}={v}: must be in [{lo}, {hi}]"))),
            Ok(_) => Ok(()),
            Err(a) => {
                let s = a.slice();
                match (0..self.n).into_par_iter().find_first(|&i| !inside(s.get(i))) {
                    Some(i) => Err(value_err(format!("{name}: {} at index {i}: must be in [{lo}, {hi}]", s.get(i)))),
                    None => Ok(()),
                }
            }
        }
    }

    /// The queries, unchecked (see [`Queries::is_bad`]).
    pub fn queries(&self) -> Queries<'_> {
        Queries {
            dirs: self.dirs.slice(),
            s: match &self.s {
                Ok(v) => Ok(*v),
                Err(a) => Err(a.slice()),
            },
            n: self.n,
        }
    }
}

impl Queries<'_> {
    /// Whether query i is invalid (a non-finite or zero direction, or a
    /// shininess not finite and ≥ 0: what `msenv probe` refuses).
    #[inline]
    pub fn is_bad(&self, i: usize) -> bool {
        let (d, s) = self.get(i);
        bad_query(d, s)
    }

    /// The error for bad query i, naming the argument.
    pub fn error(&self, i: usize) -> PyErr {
        let (d, s) = self.get(i);
        if !(d.is_finite() && d.length_squared() > 0.0) {
            value_err(format!("dirs: row {i} is {:?}: directions must be finite and non-zero", d.to_array()))
        } else {
            value_err(format!("shininess: {s} at index {i}: must be finite and ≥ 0"))
        }
    }

    /// Checks every query (for callers that do not check as they go).
    pub fn check(&self) -> PyResult<()> {
        match (0..self.n).into_par_iter().find_first(|&i| self.is_bad(i)) {
            Some(i) => Err(self.error(i)),
            None => Ok(()),
        }
    }
}

/// Whether a query is invalid: a non-finite or zero direction, or a
/// shininess not finite and ≥ 0 (what `msenv probe` refuses).
#[inline(always)]
fn bad_query(d: DVec3, s: f64) -> bool {
    !(d.is_finite() && d.length_squared() > 0.0 && s.is_finite() && s >= 0.0)
}

/// Direction i of a flat (N·3) array of either precision.
#[inline(always)]
fn dir_at<T: Copy + Into<f64>>(d: &[T], i: usize) -> DVec3 {
    DVec3::new(d[3 * i].into(), d[3 * i + 1].into(), d[3 * i + 2].into())
}

/// What answers a block of queries: `out[i]` for `query(i)`, each
/// direction normalised.
pub trait Sampler: Sync {
    fn run(&self, query: impl Fn(usize) -> (DVec3, f64), out: &mut [[f32; 3]]);
}

/// One function call per query.
pub struct PerQuery<F>(pub F);

impl<F: Fn(DVec3, f64) -> [f32; 3] + Sync> Sampler for PerQuery<F> {
    #[inline]
    fn run(&self, query: impl Fn(usize) -> (DVec3, f64), out: &mut [[f32; 3]]) {
        for (i, o) in out.iter_mut().enumerate() {
            let (d, s) = query(i);
            *o = (self.0)(d, s);
        }
    }
}

/// A Phong map's batch sampler (`Map::sample_many`: the same numbers as
/// `Map::sample`, its constants found once per block).
impl Sampler for Map {
    #[inline]
    fn run(&self, query: impl Fn(usize) -> (DVec3, f64), out: &mut [[f32; 3]]) {
        self.sample_many(query, out)
    }
}

/// A cube chain's padded sampler (`CubeSampler::sample_many`: the same
/// numbers as `CubeChain::sample`).
impl Sampler for msenv_core::layout::CubeSampler {
    #[inline]
    fn run(&self, query: impl Fn(usize) -> (DVec3, f64), out: &mut [[f32; 3]]) {
        self.sample_many(query, out)
    }
}

/// Evaluates `f` for every query into an (N, 3) float32 array, in chunks
/// (a cancel is seen between chunks).
pub fn eval_queries<'py>(py: Python<'py>, q: &Queries, threads: Option<usize>, f: impl Fn(DVec3, f64) -> [f32; 3] + Sync) -> PyResult<Bound<'py, PyArray2<f32>>> {
    sample_queries(py, q, threads, &PerQuery(f))
}

/// [`eval_queries`] with any [`Sampler`]. The loop is compiled once per
/// input precision and shininess kind, so reading a query costs two loads,
/// not a dispatch per number.
pub fn sample_queries<'py>(py: Python<'py>, q: &Queries, threads: Option<usize>, f: &impl Sampler) -> PyResult<Bound<'py, PyArray2<f32>>> {
    use arrays::Slice::{F32, F64};
    match (q.dirs, q.s) {
        (F64(d), Ok(s)) => eval_typed(py, q, threads, |i| (dir_at(d, i), s), f),
        (F64(d), Err(F64(s))) => eval_typed(py, q, threads, |i| (dir_at(d, i), s[i]), f),
        (F64(d), Err(F32(s))) => eval_typed(py, q, threads, |i| (dir_at(d, i), s[i] as f64), f),
        (F32(d), Ok(s)) => eval_typed(py, q, threads, |i| (dir_at(d, i), s), f),
        (F32(d), Err(F64(s))) => eval_typed(py, q, threads, |i| (dir_at(d, i), s[i]), f),
        (F32(d), Err(F32(s))) => eval_typed(py, q, threads, |i| (dir_at(d, i), s[i] as f64), f),
    }
}

fn eval_typed<'py>(py: Python<'py>, q: &Queries, threads: Option<usize>, query: impl Fn(usize) -> (DVec3, f64) + Sync, f: &impl Sampler) -> PyResult<Bound<'py, PyArray2<f32>>> {
    const CHUNK: usize = 4096;
    let n = q.n;
    // Checked as they are sampled (one pass over the data, not two); the
    // first bad row is reported (its slot answers a stand-in query).
    let first_bad = std::sync::atomic::AtomicUsize::new(usize::MAX);
    let out = run(py, threads, |w| {
        let mut out = vec![[0.0f32; 3]; n];
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
            w.check();
            let base = c * CHUNK;
            f.run(
                |k| {
                    let (d, s) = query(base + k);
                    if bad_query(d, s) {
                        first_bad.fetch_min(base + k, std::sync::atomic::Ordering::Relaxed);
                        return (DVec3::Y, 1.0);
                    }
                    (d.normalize(), s)
                },
                chunk,
            );
        });
        out
    })?;
    let bad = first_bad.into_inner();
    if bad != usize::MAX {
        return Err(q.error(bad));
    }
    let flat: Vec<f32> = out.into_flattened();
    Ok(PyArray2::from_owned_array(py, Array2::from_shape_vec((n, 3), flat).expect("n × 3")))
}

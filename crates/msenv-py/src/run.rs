//! How long work runs from Python: off the GIL, on all cores (or a local
//! pool of `threads=`), interruptible with Ctrl-C, and with no panic ever
//! reaching Python; and how the library's errors become Python exceptions.

use msenv_core::progress::Progress;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The payload a cancelled worker unwinds with (`resume_unwind` skips the
/// panic hook, so nothing is printed).
struct Cancelled;

/// Progress that aborts the work once the caller saw a signal. The library
/// calls `inc` from its worker threads between rows / queries, so a cancel
/// takes effect within one unit of work per thread.
pub struct Watch<'a> {
    cancel: &'a AtomicBool,
}

impl Progress for Watch<'_> {
    fn inc(&self, _: u64) {
        self.check();
    }
}

impl Watch<'_> {
    /// Unwinds out of the work if it was cancelled.
    pub fn check(&self) {
        if self.cancel.load(Ordering::Relaxed) {
            std::panic::resume_unwind(Box::new(Cancelled));
        }
    }
}

/// `msenv::Bars` that hand out a [`Watch`] for every piece of work.
pub struct WatchBars<'a>(pub &'a Watch<'a>);

impl msenv::Bars for WatchBars<'_> {
    fn bar(&self, _: u64, _: &str) -> Box<dyn Progress + '_> {
        Box::new(Watch { cancel: self.0.cancel })
    }
}

/// The rayon pool for `threads=` (None: the global pool, all cores).
pub fn pool(threads: Option<usize>) -> PyResult<Option<rayon::ThreadPool>> {
    match threads {
        None => Ok(None),
        Some(0) => Err(PyValueError::new_err("threads=0: must be at least 1 (or None for all cores)")),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(Some)
            .map_err(|e| PyRuntimeError::new_err(format!("threads={n}: cannot start the worker threads: {e}"))),
    }
}

/// Runs `work` on a worker thread (inside the `threads=` pool) while this
/// thread, with the GIL released, waits for it and checks for signals every
/// 50 ms. On Ctrl-C the work is cancelled at its next unit of progress and
/// `KeyboardInterrupt` is raised once it has unwound; a panic becomes a
/// `RuntimeError`.
pub fn run<T: Send>(py: Python<'_>, threads: Option<usize>, work: impl FnOnce(&Watch) -> T + Send) -> PyResult<T> {
    let pool = pool(threads)?;
    let cancel = AtomicBool::new(false);
    let caller = std::thread::current();
    std::thread::scope(|scope| {
        let (cancel_ref, pool_ref, caller_ref) = (&cancel, &pool, &caller);
        let handle = scope.spawn(move || {
            let watch = Watch { cancel: cancel_ref };
            let out = std::panic::catch_unwind(AssertUnwindSafe(|| match pool_ref {
                Some(p) => p.install(|| work(&watch)),
                None => work(&watch),
            }));
            caller_ref.unpark();
            out
        });
        loop {
            py.detach(|| {
                if !handle.is_finished() {
                    std::thread::park_timeout(Duration::from_millis(50));
                }
            });
            if handle.is_finished() {
                break;
            }
            if let Err(e) = py.check_signals() {
                cancel.store(true, Ordering::Relaxed);
                let _ = py.detach(|| handle.join());
                return Err(e);
            }
        }
        match handle.join() {
            Ok(Ok(v)) => Ok(v),
            Ok(Err(payload)) | Err(payload) => Err(from_panic(payload)),
        }
    })
}

fn from_panic(payload: Box<dyn std::any::Any + Send>) -> PyErr {
    if payload.is::<Cancelled>() {
        return PyKeyboardInterrupt::new_err("interrupted");
    }
    let msg = payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown panic".into());
    PyRuntimeError::new_err(format!("msenv internal error (a bug, please report it): {msg}"))
}

/// The bake flags the library's messages name, and their keyword arguments.
const FLAGS: [(&str, &str); 19] = [
    ("--lens-center", "lens_center="),
    ("--lens-radius", "lens_radius="),
    ("--view-dir", "view_dir="),
    ("--fov", "fov="),
    ("--roughness-mapping", "roughness_mapping="),
    ("--roughness-min", "roughness_min="),
    ("--shininess-max", "shininess_max="),
    ("--cube-size", "cube_size="),
    ("--volume-size", "volume_size="),
    ("--rho-min", "rho_min="),
    ("--max-pixels", "max_pixels="),
    ("--projection", "projection="),
    ("--exposure", "exposure="),
    ("--layout", "layout="),
    ("--levels", "levels="),
    ("--device", "device="),
    ("--size", "size="),
    ("--eval", "eval="),
    ("--lobe", "lobe="),
];

/// The library's message with its CLI flags written as keyword arguments:
/// `--levels 20: …` → `levels=20: …`, `--size is ambiguous` → `size is ambiguous`.
pub fn pythonize(msg: &str) -> String {
    const WORDS: [&str; 21] = [
        "both", "cube", "volume", "irradiance", "cpu", "gpu", "auto", "texel", "rows", "domes", "harmonics", "log", "sqrt", "latlong", "faces", "phong", "ggx",
        "charlie", "lambertian", "gltf", "filament",
    ];
    let is_value = |t: &str| {
        let t = t.trim_end_matches([':', ';', ',', '.', ')']);
        t.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '.' || c == '"') || WORDS.contains(&t) || t == "inf" || t == "NaN"
    };
    let tokens: Vec<&str> = msg.split(' ').collect();
    let mut out: Vec<String> = vec![];
    let mut i = 0;
    while i < tokens.len() {
        // A flag may open a parenthesis: "(--layout volume or both)".
        let (open, t) = match tokens[i].strip_prefix('(') {
            Some(rest) => ("(", rest),
            None => ("", tokens[i]),
        };
        let flag = FLAGS.iter().find(|(f, _)| t.starts_with(f) && t[f.len()..].chars().all(|c| ":;,.)".contains(c)));
        match flag {
            Some((f, kw)) => {
                let name = kw.trim_end_matches('=');
                if t.len() == f.len() && i + 1 < tokens.len() && is_value(tokens[i + 1]) {
                    out.push(format!("{open}{name}={}", tokens[i + 1]));
                    i += 1;
                } else {
                    out.push(format!("{open}{name}{}", &t[f.len()..]));
                }
            }
            None => out.push(tokens[i].to_string()),
        }
        i += 1;
    }
    out.join(" ")
}

/// msenv's errors as Python exceptions: bad arguments → ValueError, files →
/// OSError (the message names the file), the GPU → RuntimeError.
pub fn err(e: msenv::Error) -> PyErr {
    match e {
        msenv::Error::Invalid(m) => PyValueError::new_err(pythonize(&m)),
        msenv::Error::Io(e) => io_err(e),
        msenv::Error::Gpu(e) => PyRuntimeError::new_err(format!("GPU: {e}")),
    }
}

pub fn io_err(e: msenv_io::Error) -> PyErr {
    match e {
        msenv_io::Error::File { .. } => PyOSError::new_err(e.to_string()),
        msenv_io::Error::Other(m) => PyValueError::new_err(pythonize(&m)),
    }
}

pub fn value_err(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// Emits each loader warning as a Python `RuntimeWarning`.
pub fn warn_all(py: Python<'_>, warnings: &[String]) -> PyResult<()> {
    if warnings.is_empty() {
        return Ok(());
    }
    let w = py.import("warnings")?;
    let cat = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
    for m in warnings {
        w.call_method1("warn", (m.as_str(), &cat, 2))?;
    }
    Ok(())
}

//! What the fuzz targets share: a scratch directory per process (for the
//! entries that take paths: meshes, scenes, journals, sequences) and the
//! bounds the targets run under.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The pixel bound the image targets pass (the CLI's `--max-pixels`): with
/// it, msenv may allocate at most ~32 MiB in the decoder plus 12 MiB of
/// decoded pixels, so `-malloc_limit_mb=256` catches any allocation the
/// bound does not govern.
pub const MAX_PIXELS: u64 = 1 << 20;

/// A directory for this process's files, made once: under
/// `$MSENV_FUZZ_SCRATCH` (`scripts/fuzz` makes one in /dev/shm and removes
/// it after), else in the temporary directory. A static is never dropped,
/// so the directory outlives the process; libFuzzer runs one input at a time.
pub fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = std::env::var_os("MSENV_FUZZ_SCRATCH").map(PathBuf::from).unwrap_or_else(std::env::temp_dir);
        let _ = std::fs::create_dir_all(&base);
        tempfile::Builder::new().prefix("msenv-fuzz-").tempdir_in(base).expect("a scratch directory").keep()
    })
}

/// A fresh subdirectory `name` of the scratch directory (emptied first).
pub fn fresh_dir(name: &str) -> PathBuf {
    let d = scratch().join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch subdirectory");
    d
}

/// Writes `bytes` to `dir/name` and returns the path.
pub fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("scratch file");
    p
}

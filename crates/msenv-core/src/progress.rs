//! Progress reporting without a UI dependency: the library counts units of
//! work, the caller (the CLI's progress bar) decides what to draw.

/// Receives units of work as they complete, from any thread.
pub trait Progress: Sync {
    /// `n` more units are done.
    fn inc(&self, n: u64);
}

/// Reports nothing.
pub struct NoProgress;
impl Progress for NoProgress {
    fn inc(&self, _: u64) {}
}

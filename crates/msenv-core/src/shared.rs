//! Tables computed once per process and shared (the horizon table, the
//! DFG table), built safely from anywhere — a rayon worker included.
//!
//! The first caller of such a table is often a rayon worker (a row of a
//! render). Building the table on the global pool from there would let that
//! worker, while it waits, steal another row that waits on the same
//! `OnceLock`: a deadlock (rayon#1251; the tests hit it once). So the table
//! is built on a plain thread, on a pool of its own, while the caller
//! blocks in `join`, which steals nothing.

use std::sync::OnceLock;

/// `cell`'s value, built by `build` on a thread and rayon pool of its own
/// the first time (on the calling thread alone, serially, if no thread can
/// be had: `build_serial`).
pub fn get_or_build<T: Send + Sync>(cell: &'static OnceLock<T>, build: fn() -> T, build_serial: fn() -> T) -> &'static T {
    cell.get_or_init(|| {
        std::thread::scope(|scope| {
            let on_own_pool = || match rayon::ThreadPoolBuilder::new().thread_name(|i| format!("msenv table {i}")).build() {
                Ok(pool) => pool.install(build),
                Err(_) => build_serial(),
            };
            match std::thread::Builder::new().name("msenv table".into()).spawn_scoped(scope, on_own_pool) {
                Ok(t) => t.join().unwrap_or_else(|e| std::panic::resume_unwind(e)),
                Err(_) => build_serial(),
            }
        })
    })
}

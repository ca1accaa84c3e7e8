//! Nothing to build: the script exists so that Cargo resolves this crate's
//! build dependencies (Cargo.toml), which unify the host crates' features.
fn main() {}

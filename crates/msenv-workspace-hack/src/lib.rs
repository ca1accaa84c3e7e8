//! Empty. This crate only lists dependencies, with the features every
//! workspace build shall compile them with (Cargo.toml says which and why):
//! `pip install ./crates/msenv-py` after `cargo build --release -p
//! msenv-cli` then reuses the CLI's compiled dependencies instead of
//! compiling most of them again with other features. The pattern is
//! cargo-hakari's "workspace-hack", written by hand for a handful of crates.

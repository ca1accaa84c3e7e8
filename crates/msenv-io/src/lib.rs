//! msenv-io: files in and out, thin adapters over well-kept crates.
//!
//! - `load`: Radiance HDR, OpenEXR, PNG, JPEG → `Environment` (lat-long,
//!   horizontal/vertical cross, six faces), with sizes bounded before any
//!   allocation and bad pixels repaired with one warning.
//! - `ktx2`: the multi-scale map files (written by hand: no crate writes
//!   KTX2; read back with validation of every offset and size).
//! - `seq`, `manifest`: frame sequences (patterns, globs, directories) and
//!   the resumable journal of a sequence bake.
//! - `video`: video files (via the `ffmpeg`/`ffprobe` programs) probed and
//!   decoded in order to linear RGB frames, the transfer function handled.
//! - `save`: EXR and PNG output, always through a temporary file and a rename.

pub mod error;
pub mod glb;
pub mod ktx2;
pub mod load;
pub mod manifest;
pub mod meta;
pub mod mesh;
pub mod scene;
pub mod save;
pub mod seq;
pub mod video;
pub mod video_out;

pub use error::{Error, Result};

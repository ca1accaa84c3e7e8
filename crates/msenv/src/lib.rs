//! msenv: multi-scale environment maps as a library — the bake pipeline
//! (`plan`, `bake`), the measured defaults (`defaults`), maps and their files
//! (`map`; the one map type is `msenv_core::layout::Map`), and scenes ready
//! to shade (`scene`). The `msenv` CLI, its viewer and the bindings are thin
//! shells over this crate; the maths lives in `msenv_core`, files in
//! `msenv_io`, the GPU in `msenv_gpu`.

pub mod bake;
pub mod compare;
pub mod defaults;
pub mod dump;
pub mod error;
pub mod map;
pub mod plan;
pub mod scene;
pub mod sh;

pub use bake::{BakeReport, Bars, Baked, NoBars, bake, bake_latlong, bake_maps, bake_owned};
pub use error::{Error, Result};
pub use msenv_core::layout::Map;
pub use plan::{BakeOptions, Device, IblPlan, LayoutChoice, Layouts, Outputs, Plan, lobe_and_layouts};

/// Loads environment files, or the embedded default when there are none.
pub fn load_environment(paths: &[std::path::PathBuf], options: &msenv_io::load::LoadOptions) -> Result<msenv_io::load::Loaded> {
    Ok(if paths.is_empty() {
        msenv_io::load::load_embedded(defaults::DEFAULT_ENV_NAME, defaults::DEFAULT_ENV)?
    } else {
        msenv_io::load::load_environment(paths, options)?
    })
}

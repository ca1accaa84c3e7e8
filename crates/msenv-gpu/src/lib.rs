//! msenv-gpu: the real-time renderer on wgpu (Vulkan, or GL where that is
//! all there is; lavapipe on machines without a GPU). Headless and
//! offscreen: the same code will drive the viewer. It shades exactly what
//! `msenv_core::render::shade` shades on the CPU — same triangles, matrix,
//! sample positions (MSAA, shaded once per pixel per triangle at the pixel
//! centre), same mappings (passed from their Rust definitions as uniforms).
//!
//! Every GPU object carries a label naming its stage; `Renderer::time_frames`
//! times whole frames on the GPU queue.
//!
//! Modules: `device` (the adapter and its capabilities), `renderer` (the
//! fast path), `upload` (textures), `display` (linear → 8-bit on the GPU),
//! `bake` (the bake as WGSL compute), `shader` (WGSL composition and the
//! generated constants), `readback`, `error`.

pub mod bake;
pub mod device;
pub mod display;
pub mod error;
mod readback;
pub mod renderer;
pub mod shader;
pub mod upload;

pub use device::{Capabilities, Gpu};
pub use error::GpuError;
pub use renderer::{COLOR_FORMAT, Renderer};
pub use upload::{AsMapRef, BackgroundRef, MapRef, SplitSumRef};
pub use wgpu;

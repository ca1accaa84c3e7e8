//! Rendering glossy objects whose shininess varies over the surface: the
//! CPU half of the renderer (the GPU half, `msenv-gpu`, mirrors it), the
//! G-buffer, and the brute-force references that prove the fast path right.

pub mod brute;
pub mod horizon;
pub mod material;
pub mod mesh;
pub mod raster;
pub mod scene;
pub mod shade;
pub mod split_sum;

//! msenv-core: the maths of multi-scale environment maps.
//!
//! Directions are unit vectors in a right-handed world frame with **+Y up**
//! (see `dir`). The central quantity is the normalised Phong lobe map
//!
//! ```text
//! S(d, s) = (s + 1) / (2π) · ∫_{d·ω > 0} L(ω) (d·ω)^s dω
//! ```
//!
//! which `filter` computes quickly (pyramid, truncated lobe, vectorised
//! weights), `reference` computes exactly (f64, every texel), `layout` stores
//! in a volume or a cube mip chain and `layout`'s samplers read back exactly as
//! a GPU does. No file I/O and no GPU live here.

pub mod dir;
pub mod cube_fit;
pub mod dome;
pub mod env;
pub mod filter;
pub mod ibl;
pub mod image;
pub mod layout;
pub mod lobe;
pub mod metrics;
pub mod microfacet;
pub mod near_field;
pub mod pixel;
pub mod progress;
pub mod projection;
pub mod pyramid;
pub mod reference;
pub mod render;
pub mod rng;
pub mod sample;
pub mod seq;
pub mod shared;
pub mod sharp;
pub mod shininess;

pub use glam::DVec3;

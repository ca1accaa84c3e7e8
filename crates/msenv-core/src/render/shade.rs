//! The fast path: the prefilterable model `kd·S(N,1) + ks·S(R,s)` shaded
//! from a baked map, exactly as msenv-gpu's `render.wgsl` does it on the GPU.

use super::material::SurfaceParams;
use super::raster::{self, GBuffer};
use super::horizon::{HorizonTable, LobeFix, bend};
use super::scene::{Scene, reflect};
use crate::image::Image;
use crate::layout::{CubeChain, Map, Volume};
use crate::sample::sample_cube_level;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// A baked multi-scale map the renderer can read: `S(d, s)`.
pub trait Lookup: Sync {
    fn lookup(&self, d: DVec3, s: f64) -> [f32; 3];
}

impl Lookup for Volume {
    fn lookup(&self, d: DVec3, s: f64) -> [f32; 3] {
        self.sample(d, s)
    }
}

impl Lookup for CubeChain {
    fn lookup(&self, d: DVec3, s: f64) -> [f32; 3] {
        self.sample(d, s)
    }
}

impl Lookup for Map {
    fn lookup(&self, d: DVec3, s: f64) -> [f32; 3] {
        self.sample(d, s)
    }
}

impl Map {
    /// The map as the fast path's `Lookup`.
    pub fn lookup(&self) -> &dyn Lookup {
        self
    }
}

/// How the specular term is formed: `ks·T·S(R, s)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FastModel {
    /// T = 1: the prefilterable model itself (`reference --model exact`).
    Prefiltered,
    /// T = H(s, N·V), the share of the lobe above the surface under a
    /// uniform sky, read where the kept part's centroid is: towards the
    /// paper's Phong model, whose lobe the horizon clips (`reference
    /// --model phong`; `render::horizon`).
    Phong,
    /// T = M(s, N·V), the cosine inside the lobe under a uniform sky, read
    /// where the cosine-weighted lobe's centroid is: towards the
    /// energy-normalised ("modified") Phong model (`reference --model
    /// modified`; `render::horizon`). Where the lobe is wholly
    /// above the surface M = N·V; the free correction `(s+2)/(s+1)·N·V`
    /// this replaces overshot that by 1/(s+1).
    Modified,
}

impl FastModel {
    /// What the specular term reads at `N·V` and shininess s: it is
    /// `ks·T·S(D, s')`, D the reflection R turned towards N by the bend
    /// (`horizon::bend`) and s' the shininess of the clipped or
    /// cosine-weighted lobe's spread — where that lobe is and how wide
    /// (`HorizonTable::fix`). The prefilterable model reads R at s.
    pub fn fix(self, n_dot_v: f64, s: f64) -> LobeFix {
        match self {
            FastModel::Prefiltered => LobeFix { factor: 1.0, bend: 0.0, s },
            FastModel::Phong => HorizonTable::standard().fix(s, n_dot_v, false),
            FastModel::Modified => HorizonTable::standard().fix(s, n_dot_v, true),
        }
    }
    pub const CODE_PREFILTERED: u32 = 0;
    pub const CODE_MODIFIED: u32 = 1;
    /// (2 is the split sum's, `split_sum::CODE_SPLIT_SUM`.)
    pub const CODE_PHONG: u32 = 3;

    /// Code the GPU shader switches on (`MODEL_*` in msenv-gpu's prelude).
    pub fn code(self) -> u32 {
        match self {
            FastModel::Prefiltered => Self::CODE_PREFILTERED,
            FastModel::Phong => Self::CODE_PHONG,
            FastModel::Modified => Self::CODE_MODIFIED,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            FastModel::Prefiltered => "prefiltered",
            FastModel::Phong => "phong",
            FastModel::Modified => "modified",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "prefiltered" => Some(FastModel::Prefiltered),
            "phong" => Some(FastModel::Phong),
            "modified" => Some(FastModel::Modified),
            _ => None,
        }
    }
}

/// One pixel of the fast path. `rot` takes world directions into the
/// environment's frame.
pub fn shade_point(map: &dyn Lookup, rot: &DMat3, n: DVec3, v: DVec3, p: &SurfaceParams, model: FastModel) -> [f32; 3] {
    let r = reflect(n, v);
    let diffuse = map.lookup(*rot * n, 1.0);
    let fix = model.fix(n.dot(v), p.s);
    let spec = map.lookup(*rot * bend(r, n, fix.bend), fix.s);
    let f = fix.factor as f32;
    std::array::from_fn(|c| p.kd[c] * diffuse[c] + p.ks[c] * f * spec[c])
}

/// How a render shades its surfaces: the Phong family from a multi-scale
/// map, or glTF metallic-roughness by the GGX split sum
/// (`render::split_sum`).
pub enum Shading<'a> {
    Phong(&'a dyn Lookup, FastModel),
    SplitSum(super::split_sum::SplitSum<'a>),
}

impl Shading<'_> {
    /// One pixel; `rot` takes world directions into the environment's
    /// frame; `background` gives the split sum its mirror (the panorama).
    pub fn shade(&self, rot: &DMat3, n: DVec3, v: DVec3, p: &SurfaceParams, background: &Background) -> [f32; 3] {
        match self {
            Shading::Phong(map, model) => shade_point(*map, rot, n, v, p, *model),
            Shading::SplitSum(ss) => ss.shade(rot, n, v, p, background.latlong()),
        }
    }
}

/// What is seen where no object is: the panorama (bilinear, wrapping in
/// azimuth, clamped at the poles: the GPU's sampler), a cube, or, for a
/// baked map alone, its sharpest level.
pub enum Background<'a> {
    LatLong(&'a Image),
    Cube { data: &'a [[f32; 3]], size: usize },
    Map(&'a dyn Lookup, f64),
}

impl Background<'_> {
    /// The panorama, where the background is one.
    pub fn latlong(&self) -> Option<&Image> {
        match self {
            Background::LatLong(im) => Some(im),
            _ => None,
        }
    }

    pub fn sample(&self, d: DVec3) -> [f32; 3] {
        match self {
            Background::LatLong(im) => sample_latlong_bilinear(im, d),
            Background::Cube { data, size } => sample_cube_level(data, *size, d),
            Background::Map(m, s) => m.lookup(d, *s),
        }
    }
}

pub use crate::sample::sample_latlong_bilinear;

/// Renders the scene on the CPU: rasterise (1 or 4 samples per pixel), shade
/// every covered sample's triangle at the pixel centre, resolve.
pub fn render_cpu(scene: &Scene, map: &dyn Lookup, background: &Background, samples: u32, model: FastModel) -> Image {
    render_cpu_with(scene, &Shading::Phong(map, model), background, samples)
}

/// [`render_cpu`] with any [`Shading`].
pub fn render_cpu_with(scene: &Scene, shading: &Shading, background: &Background, samples: u32) -> Image {
    let cov = raster::rasterize(scene, samples);
    let rot = scene.env_from_world();
    let shade = |f: &raster::Fragment, p: &SurfaceParams| {
        let d = |v: glam::Vec3| DVec3::new(v.x as f64, v.y as f64, v.z as f64);
        shading.shade(&rot, d(f.n), d(f.v), p, background)
    };
    let bg = |d: DVec3| background.sample(rot * d);
    let data = raster::resolve(scene, &cov, &shade, &bg);
    Image { width: cov.width, height: cov.height, data }
}

/// The fast path evaluated at the G-buffer's pixels (no antialiasing: the
/// same surface points the reference integrates), background elsewhere.
pub fn shade_gbuffer(scene: &Scene, g: &GBuffer, map: &dyn Lookup, background: &Background, model: FastModel) -> Image {
    shade_gbuffer_with(scene, g, &Shading::Phong(map, model), background)
}

/// [`shade_gbuffer`] with any [`Shading`].
pub fn shade_gbuffer_with(scene: &Scene, g: &GBuffer, shading: &Shading, background: &Background) -> Image {
    let rot = scene.env_from_world();
    let mut data = vec![[0.0f32; 3]; g.width * g.height];
    data.par_iter_mut().enumerate().for_each(|(i, px)| {
        *px = if g.mask[i] > 0.5 {
            let (n, v, p) = g.point(i);
            shading.shade(&rot, n, v, &p, background)
        } else {
            let r = g.ray[i];
            background.sample(rot * DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64))
        };
    });
    Image { width: g.width, height: g.height, data }
}

//! An environment: the captured radiance `L(ω)` in one of the layouts a user
//! can hand us, and its exact texel decomposition.

use crate::dir;
use crate::image::{CubeFaces, Image};
use crate::projection::Projected;
use crate::sample::sample_cube_level;
use glam::DVec3;
use rayon::prelude::*;

/// The radiance of the world around a point, as captured.
#[derive(Clone, Debug)]
pub enum Environment {
    /// Equirectangular, DESIGN §2 convention.
    LatLong(Image),
    /// Six faces, Vulkan order and orientation.
    Cube(CubeFaces),
    /// A disk projection (angular map, mirror ball, fisheye, dual fisheye)
    /// with its exact per-pixel solid angles; directions outside its disks
    /// hold zero radiance (see `projection`).
    Projected(Projected),
}

impl Environment {
    pub fn width_height(&self) -> (usize, usize) {
        match self {
            Environment::LatLong(im) => (im.width, im.height),
            Environment::Cube(c) => (c.size, c.size),
            Environment::Projected(p) => (p.image().width, p.image().height),
        }
    }

    pub fn texel_count(&self) -> usize {
        match self {
            Environment::LatLong(im) => im.data.len(),
            Environment::Cube(c) => c.data.len(),
            Environment::Projected(p) => p.image().data.len(),
        }
    }

    pub fn bytes(&self) -> usize {
        self.texel_count() * 12
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Environment::LatLong(_) => "latlong",
            Environment::Cube(_) => "cube",
            Environment::Projected(p) => p.mapping().kind.name(),
        }
    }

    /// (min, max) over all components.
    pub fn value_range(&self) -> (f32, f32) {
        let data = match self {
            Environment::LatLong(im) => &im.data,
            Environment::Cube(c) => &c.data,
            Environment::Projected(p) => &p.image().data,
        };
        data.iter().flatten().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
    }

    /// Calls `f(ω, ΔΩ, L)` for every texel: centre direction, exact solid
    /// angle, radiance. The ΔΩ sum to 4π, or for a projection that covers
    /// part of the sphere to that part (pixels with ΔΩ = 0 are left out).
    pub fn for_each_texel(&self, mut f: impl FnMut(DVec3, f64, [f32; 3])) {
        match self {
            Environment::LatLong(im) => {
                for y in 0..im.height {
                    let da = dir::latlong_texel_solid_angle(y, im.width, im.height);
                    for x in 0..im.width {
                        f(dir::latlong_texel_dir(x, y, im.width, im.height), da, im.get(x, y));
                    }
                }
            }
            Environment::Cube(c) => {
                let n = c.size;
                for face in 0..6 {
                    for j in 0..n {
                        for i in 0..n {
                            f(dir::cube_texel_dir(face, i, j, n), dir::cube_texel_solid_angle(i, j, n), c.get(face, i, j));
                        }
                    }
                }
            }
            Environment::Projected(p) => p.for_each_texel(f),
        }
    }

    /// Nearest-texel radiance in direction `d` (no filtering: what "L(d)" means
    /// for a discrete environment, S(d, ∞)).
    pub fn radiance_nearest(&self, d: DVec3) -> [f32; 3] {
        match self {
            Environment::LatLong(im) => {
                let (u, v) = dir::latlong_uv(d);
                let x = ((u * im.width as f64) as usize).min(im.width - 1);
                let y = ((v * im.height as f64) as usize).min(im.height - 1);
                im.get(x, y)
            }
            Environment::Cube(c) => {
                let (f, a, b) = dir::cube_face_ab(d);
                let n = c.size as f64;
                let i = (((a + 1.0) / 2.0 * n) as usize).min(c.size - 1);
                let j = (((b + 1.0) / 2.0 * n) as usize).min(c.size - 1);
                c.get(f, i, j)
            }
            Environment::Projected(p) => p.radiance_nearest(d),
        }
    }

    /// The environment's bilinear reconstruction `L̃(d)`: what a renderer
    /// shows as the background and the mirror (a lat-long read as
    /// `sample::sample_latlong_bilinear` reads it, a cube with
    /// seamless bilinear filtering, a projection from its disks'
    /// bilinear pixels). The references integrate narrow lobes over it
    /// (`near_field`).
    pub fn radiance_bilinear(&self, d: DVec3) -> [f32; 3] {
        match self {
            Environment::LatLong(im) => crate::sample::sample_latlong_bilinear(im, d),
            Environment::Cube(c) => sample_cube_level(&c.data, c.size, d),
            Environment::Projected(p) => p.sample(d),
        }
    }

    /// Mean radiance weighted by solid angle (the white-furnace value).
    pub fn mean(&self) -> [f64; 3] {
        let mut acc = [0.0f64; 3];
        self.for_each_texel(|_, da, l| {
            for c in 0..3 {
                acc[c] += da * l[c] as f64;
            }
        });
        acc.map(|v| v / (4.0 * std::f64::consts::PI))
    }

    /// A lat-long image of this environment: the image itself, or for a cube,
    /// a 4F×2F resampling with seamless bilinear filtering (finer than the
    /// cube everywhere, so nothing of the source is lost to the filter); for
    /// a projection, a bilinear resampling as fine as its disks' centres
    /// (`Mapping::latlong_size`), zero where no disk sees.
    pub fn to_latlong(&self) -> std::borrow::Cow<'_, Image> {
        match self {
            Environment::LatLong(im) => std::borrow::Cow::Borrowed(im),
            Environment::Cube(c) => {
                let (w, h) = (4 * c.size, 2 * c.size);
                let mut out = Image::new(w, h);
                out.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
                    for (x, px) in row.iter_mut().enumerate() {
                        *px = sample_cube_level(&c.data, c.size, dir::latlong_texel_dir(x, y, w, h));
                    }
                });
                std::borrow::Cow::Owned(out)
            }
            Environment::Projected(p) => std::borrow::Cow::Owned(p.to_latlong()),
        }
    }

    /// Replaces NaN, ±Inf and negatives by 0, clamps above `MAX_RADIANCE`;
    /// returns the count of such pixels (`Image::sanitize`).
    pub fn sanitize(&mut self) -> usize {
        match self {
            Environment::LatLong(im) => im.sanitize(),
            Environment::Cube(c) => {
                let mut im = Image { width: c.size, height: 6 * c.size, data: std::mem::take(&mut c.data) };
                let n = im.sanitize();
                c.data = im.data;
                n
            }
            Environment::Projected(p) => p.sanitize(),
        }
    }
}

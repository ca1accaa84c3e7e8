//! A dynamic environment from a still panorama, for tests, the demo and
//! users without a 360° camera: frame i of n is the panorama rotated about
//! +Y, with a small bright light moving across the sky, and a slow exposure
//! drift — the three things a real captured sequence does to a bake.

use crate::dir;
use crate::image::{Image, luminance};
use crate::render::shade::sample_latlong_bilinear;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// Parameters of `synth_frame`.
#[derive(Clone, Copy, Debug)]
pub struct Synth {
    /// Total rotation over the sequence, degrees.
    pub turn_deg: f64,
    /// Light radiance as a multiple of the panorama's mean luminance.
    pub light_gain: f64,
    /// Angular radius of the light (Gaussian σ), degrees.
    pub light_radius_deg: f64,
    /// Peak exposure drift, in stops (±).
    pub drift_stops: f64,
}

impl Default for Synth {
    fn default() -> Self {
        Self { turn_deg: 90.0, light_gain: 400.0, light_radius_deg: 2.0, drift_stops: 0.5 }
    }
}

/// Where the light is at phase t ∈ [0, 1): a loop across the sky,
/// elevation 15°…45°.
pub fn light_dir(t: f64) -> DVec3 {
    let az = 2.0 * std::f64::consts::PI * t;
    let el = (30.0 + 15.0 * (2.0 * std::f64::consts::PI * t).sin()).to_radians();
    DVec3::new(el.cos() * az.sin(), el.sin(), -el.cos() * az.cos())
}

/// Frame `i` of `n`, at the panorama's size.
pub fn synth_frame(src: &Image, i: usize, n: usize, p: &Synth) -> Image {
    synth_frame_sized(src, i, n, p, src.width, src.height)
}

/// Frame `i` of `n`, `w`×`h` (the panorama resampled bilinearly).
pub fn synth_frame_sized(src: &Image, i: usize, n: usize, p: &Synth, w: usize, h: usize) -> Image {
    let t = i as f64 / n.max(1) as f64;
    let rot = DMat3::from_rotation_y(-(p.turn_deg * t).to_radians());
    let mean = src.data.iter().map(|&c| luminance(c) as f64).sum::<f64>() / src.data.len().max(1) as f64;
    let gain = 2f64.powf(p.drift_stops * (2.0 * std::f64::consts::PI * t).sin());
    let l = light_dir(t);
    let sigma = p.light_radius_deg.to_radians();
    let peak = p.light_gain * mean.max(1e-6);
    let mut out = Image::new(w, h);
    out.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            let d = dir::latlong_texel_dir(x, y, w, h);
            let base = sample_latlong_bilinear(src, rot * d);
            let ang = d.dot(l).clamp(-1.0, 1.0).acos();
            let spot = peak * (-0.5 * (ang / sigma).powi(2)).exp();
            // A warm light.
            let add = [spot, 0.85 * spot, 0.6 * spot];
            *px = std::array::from_fn(|c| ((base[c] as f64 + add[c]) * gain) as f32);
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_zero_without_light_or_drift_is_the_panorama() {
        let src = Image::from_fn(64, 32, |x, y| [x as f32 * 0.1, y as f32 * 0.1, 1.0]);
        let p = Synth { light_gain: 0.0, ..Default::default() };
        let f = synth_frame(&src, 0, 8, &p);
        for (a, b) in f.data.iter().zip(&src.data) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() < 1e-4, "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn the_light_is_where_light_dir_says() {
        let src = Image::filled(256, 128, [1.0; 3]);
        let f = synth_frame(&src, 3, 8, &Synth { drift_stops: 0.0, ..Default::default() });
        let (mut best, mut at) = (0.0f32, DVec3::ZERO);
        for y in 0..128 {
            for x in 0..256 {
                if f.get(x, y)[0] > best {
                    best = f.get(x, y)[0];
                    at = dir::latlong_texel_dir(x, y, 256, 128);
                }
            }
        }
        assert!(at.dot(light_dir(3.0 / 8.0)) > 0.999, "{at}");
        assert!(best > 100.0);
    }
}

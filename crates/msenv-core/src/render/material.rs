//! Materials of the prefilterable model `kd·S(N,1) + ks·S(R,s)`: each of
//! kd, ks and s is a constant or a texture, sampled as the GPU does
//! (bilinear, repeat, texel centres at (i+½)/W).

use crate::shininess::{PerceptualRoughness, Shininess};
use glam::Vec2;

/// A linear RGBA-free texture: `w`×`h` texels of 3 channels, row 0 at v = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[f32; 3]>,
}

impl Texture {
    /// Bilinear, wrap-around in both axes (the GPU's `Repeat` sampler).
    pub fn sample(&self, uv: Vec2) -> [f32; 3] {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = uv.x as f64 * w as f64 - 0.5;
        let y = uv.y as f64 * h as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let at = |xi: i64, yi: i64| self.data[(yi.rem_euclid(h) * w + xi.rem_euclid(w)) as usize];
        let (a, b, c, d) = (at(x0, y0), at(x0 + 1, y0), at(x0, y0 + 1), at(x0 + 1, y0 + 1));
        std::array::from_fn(|k| {
            let top = a[k] + fx * (b[k] - a[k]);
            let bot = c[k] + fx * (d[k] - c[k]);
            top + fy * (bot - top)
        })
    }
}

/// An RGB parameter: a constant or a texture (already linear).
#[derive(Clone, Debug, PartialEq)]
pub enum Colour {
    Const([f32; 3]),
    Texture(Texture),
}

impl Colour {
    pub fn at(&self, uv: Vec2) -> [f32; 3] {
        match self {
            Colour::Const(c) => *c,
            Colour::Texture(t) => t.sample(uv),
        }
    }
}

/// Where the shininess of a surface point comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum ShininessSource {
    Const(f64),
    /// A texture value `g ∈ [0, 1]` (first channel, linear) means
    /// `s = min·(max/min)^g`: equal steps of g are equal ratios of s, so an
    /// 8-bit map spans 1…2048 in steps of 3 %. The texture is filtered in g.
    Exponential { texture: Texture, min: f64, max: f64 },
    /// The texture holds `s` itself (first channel), e.g. an EXR.
    Direct(Texture),
    /// The texture holds glTF perceptual roughness (first channel, already
    /// scaled by `roughnessFactor`), converted per sample by `shininess`.
    Roughness(Texture),
}

/// An exponential shininess map's value: `g ∈ [0, 1]` (clamped) means
/// `s = min·(max/min)^g`.
pub fn exponential_shininess(g: f64, min: f64, max: f64) -> f64 {
    min * (max / min).powf(g.clamp(0.0, 1.0))
}

impl ShininessSource {
    pub fn at(&self, uv: Vec2) -> f64 {
        match self {
            ShininessSource::Const(s) => *s,
            ShininessSource::Exponential { texture, min, max } => exponential_shininess(texture.sample(uv)[0] as f64, *min, *max),
            ShininessSource::Direct(t) => (t.sample(uv)[0] as f64).max(0.0),
            ShininessSource::Roughness(t) => PerceptualRoughness((t.sample(uv)[0] as f64).clamp(0.0, 1.0)).shininess().0,
        }
    }

    pub const MODE_CONST: u32 = 0;
    pub const MODE_EXPONENTIAL: u32 = 1;
    pub const MODE_DIRECT: u32 = 2;
    pub const MODE_ROUGHNESS: u32 = 3;

    /// Code the GPU shader switches on (msenv-gpu's render.wgsl, through the
    /// constants `shader::prelude` generates from these).
    pub fn mode(&self) -> u32 {
        match self {
            ShininessSource::Const(_) => Self::MODE_CONST,
            ShininessSource::Exponential { .. } => Self::MODE_EXPONENTIAL,
            ShininessSource::Direct(_) => Self::MODE_DIRECT,
            ShininessSource::Roughness(_) => Self::MODE_ROUGHNESS,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub kd: Colour,
    pub ks: Colour,
    pub shininess: ShininessSource,
}

impl Default for Material {
    fn default() -> Self {
        Self { kd: Colour::Const([0.05; 3]), ks: Colour::Const([0.9; 3]), shininess: ShininessSource::Const(200.0) }
    }
}

/// Surface values at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceParams {
    pub kd: [f32; 3],
    pub ks: [f32; 3],
    pub s: f64,
}

impl Material {
    pub fn at(&self, uv: Vec2) -> SurfaceParams {
        SurfaceParams { kd: self.kd.at(uv), ks: self.ks.at(uv), s: self.shininess.at(uv) }
    }
}

/// glTF metallic-roughness to the Phong model (DESIGN §2): a dielectric
/// reflects 4 % specularly and diffuses the rest of its base colour; a metal
/// reflects its base colour. Roughness goes through the one conversion
/// `Shininess::from(PerceptualRoughness)`.
pub fn from_metallic_roughness(base: [f32; 3], metallic: f32, roughness: f32) -> ([f32; 3], [f32; 3], Shininess) {
    let m = metallic.clamp(0.0, 1.0);
    let kd = base.map(|b| b * (1.0 - m));
    let ks = base.map(|b| 0.04 + (b - 0.04) * m);
    (kd, ks, PerceptualRoughness(roughness as f64).shininess())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_hits_texel_centres_and_wraps() {
        let t = Texture { width: 2, height: 1, data: vec![[0.0; 3], [1.0; 3]] };
        assert_eq!(t.sample(Vec2::new(0.25, 0.5))[0], 0.0);
        assert_eq!(t.sample(Vec2::new(0.75, 0.5))[0], 1.0);
        assert!((t.sample(Vec2::new(0.5, 0.5))[0] - 0.5).abs() < 1e-6);
        // u = 0 is half-way between the last texel and the first.
        assert!((t.sample(Vec2::new(0.0, 0.5))[0] - 0.5).abs() < 1e-6);
        assert!((t.sample(Vec2::new(1.25, 0.5))[0]).abs() < 1e-6);
    }

    #[test]
    fn exponential_shininess_maps_ends() {
        let tex = |g: f32| Texture { width: 1, height: 1, data: vec![[g; 3]] };
        let at = |g| ShininessSource::Exponential { texture: tex(g), min: 1.0, max: 2048.0 }.at(Vec2::ZERO);
        assert!((at(0.0) - 1.0).abs() < 1e-9);
        assert!((at(1.0) - 2048.0).abs() < 1e-6);
        assert!((at(0.5) - 2048f64.sqrt()).abs() < 1e-3);
    }
}

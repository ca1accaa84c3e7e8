//! Materials: each of kd, ks and the shininess (or roughness) is a constant
//! or a texture, sampled as the GPU does (bilinear, repeat, texel centres at
//! (i+½)/W). A scene's [`Brdf`] says what they mean:
//! - `Phong`: the prefilterable model `kd·S(N,1) + ks·S(R,s)`;
//! - `Ggx`: glTF metallic-roughness shaded by the split sum
//!   (`render::split_sum`): `kd` is the diffuse colour `c_diff`, `ks` is F0,
//!   and the roughness is perceptual roughness ([`ShininessSource::at`]
//!   gives both `s` and `r`, through the one conversion).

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

    /// Its one value where it does not vary over the surface (a constant,
    /// or a 1×1 texture).
    pub fn constant(&self) -> Option<[f32; 3]> {
        match self {
            Colour::Const(c) => Some(*c),
            Colour::Texture(t) if t.width * t.height == 1 => Some(t.data[0]),
            Colour::Texture(_) => None,
        }
    }

    /// Whether it varies over the surface (a 1×1 texture does not).
    pub fn is_textured(&self) -> bool {
        self.constant().is_none()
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
    /// The shininess at uv.
    pub fn at(&self, uv: Vec2) -> f64 {
        self.both_at(uv).0
    }

    /// `(s, r)` at uv: the shininess and the perceptual roughness. A
    /// roughness texture gives r itself (clamped to [0, 1]) and s through
    /// `PerceptualRoughness::shininess`; any other source gives s and r
    /// through the inverse, `Shininess::perceptual` — one conversion both ways.
    pub fn both_at(&self, uv: Vec2) -> (f64, f64) {
        let from_s = |s: f64| (s, Shininess(s).perceptual().0.clamp(0.0, 1.0));
        match self {
            ShininessSource::Const(s) => from_s(*s),
            ShininessSource::Exponential { texture, min, max } => from_s(exponential_shininess(texture.sample(uv)[0] as f64, *min, *max)),
            ShininessSource::Direct(t) => from_s((t.sample(uv)[0] as f64).max(0.0)),
            ShininessSource::Roughness(t) => {
                let r = (t.sample(uv)[0] as f64).clamp(0.0, 1.0);
                (PerceptualRoughness(r).shininess().0, r)
            }
        }
    }

    /// The smallest perceptual roughness [`both_at`](Self::both_at) can give
    /// anywhere: a bilinear sample lies between its texels, so the texels'
    /// extreme (the one conversion, `Shininess::perceptual`, for the
    /// shininess sources, whose largest s is the smallest r). The split
    /// sum's sharp ladder is baked down to it (`sharp::RungSchedule::from_roughness`).
    pub fn min_roughness(&self) -> f64 {
        let of_s = |s: f64| Shininess(s.max(0.0)).perceptual().0.clamp(0.0, 1.0);
        let lowest = |t: &Texture, f: &dyn Fn(f64) -> f64| t.data.iter().map(|p| f(p[0] as f64)).fold(f64::INFINITY, f64::min);
        let r = match self {
            ShininessSource::Const(s) => of_s(*s),
            ShininessSource::Exponential { texture, min, max } => lowest(texture, &|g| of_s(exponential_shininess(g, *min, *max))),
            ShininessSource::Direct(t) => lowest(t, &of_s),
            ShininessSource::Roughness(t) => lowest(t, &|r| r.clamp(0.0, 1.0)),
        };
        if r.is_finite() { r } else { 0.0 }
    }

    /// Whether it varies over the surface (a 1×1 texture does not: a
    /// constant roughness is one, [`ShininessSource::roughness`]).
    pub fn is_textured(&self) -> bool {
        match self {
            ShininessSource::Const(_) => false,
            ShininessSource::Exponential { texture: t, .. } | ShininessSource::Direct(t) | ShininessSource::Roughness(t) => t.width * t.height > 1,
        }
    }

    /// A constant perceptual roughness, exactly (a 1×1 roughness texture:
    /// bilinear filtering of one texel is that texel everywhere).
    pub fn roughness(r: f64) -> Self {
        ShininessSource::Roughness(Texture { width: 1, height: 1, data: vec![[r as f32; 3]] })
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
    /// Shininess (the Phong models).
    pub s: f64,
    /// Perceptual roughness (the GGX split sum), the same parameter as `s`
    /// (`ShininessSource::both_at`).
    pub r: f64,
}

impl Material {
    pub fn at(&self, uv: Vec2) -> SurfaceParams {
        let (s, r) = self.shininess.both_at(uv);
        SurfaceParams { kd: self.kd.at(uv), ks: self.ks.at(uv), s, r }
    }
}

/// What a scene's materials mean (see the module notes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Brdf {
    /// `kd·S(N,1) + ks·S(R,s)`: the multi-scale map's own model (default).
    #[default]
    Phong,
    /// glTF metallic-roughness: Lambertian `kd`, GGX specular with F0 `ks`,
    /// shaded by the split sum.
    Ggx,
}

impl Brdf {
    pub fn name(self) -> &'static str {
        match self {
            Brdf::Phong => "phong",
            Brdf::Ggx => "ggx",
        }
    }
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "phong" => Some(Brdf::Phong),
            "ggx" => Some(Brdf::Ggx),
            _ => None,
        }
    }
}

/// glTF metallic-roughness colours (the glTF 2.0 specification's BRDF
/// implementation notes): a dielectric reflects F0 = 0.04 and diffuses the
/// rest of its base colour, a metal reflects its base colour:
/// `kd = c_diff = base·(1 − m)`, `ks = F0 = 0.04 + (base − 0.04)·m`.
/// The GGX split sum uses them as they are; the Phong model (DESIGN §2)
/// takes them as its kd and ks, and the roughness through the one
/// conversion to shininess.
pub fn metallic_colours(base: [f32; 3], metallic: f32) -> ([f32; 3], [f32; 3]) {
    let m = metallic.clamp(0.0, 1.0);
    (base.map(|b| b * (1.0 - m)), base.map(|b| 0.04 + (b - 0.04) * m))
}

/// A glTF metallic-roughness material: base colour (linear), metallic
/// (first channel), perceptual roughness; constants or textures of any
/// sizes.
#[derive(Clone, Debug, PartialEq)]
pub struct MetallicRoughness {
    pub base: Colour,
    pub metallic: Colour,
    pub roughness: ShininessSource,
}

impl Default for MetallicRoughness {
    /// glTF 2.0's defaults: base colour 1, metallic 1, roughness 1.
    fn default() -> Self {
        Self { base: Colour::Const([1.0; 3]), metallic: Colour::Const([1.0; 3]), roughness: ShininessSource::roughness(1.0) }
    }
}

impl MetallicRoughness {
    /// The material either renderer reads: kd and ks are
    /// [`metallic_colours`] per texel, on the finer of the base and
    /// metallic grids (the other read bilinearly at its texel centres), so
    /// the renderers read two colour textures for GGX as for Phong; the
    /// roughness stays as it is (a Phong scene converts it to shininess
    /// per sample, a GGX scene reads it).
    pub fn material(&self) -> Material {
        let (base, metallic) = (&self.base, &self.metallic);
        let metal_const = metallic.constant().map(|m| m[0].clamp(0.0, 1.0));
        let base_const = base.constant();
        if let (Some(b), Some(m)) = (base_const, metal_const) {
            let (kd, ks) = metallic_colours(b, m);
            return Material { kd: Colour::Const(kd), ks: Colour::Const(ks), shininess: self.roughness.clone() };
        }
        // One grid for both: the larger side of each axis (neither texture
        // is read below its own resolution).
        let grid = |c: &Colour| match c {
            Colour::Texture(t) => (t.width, t.height),
            Colour::Const(_) => (1, 1),
        };
        let (gb, gm) = (grid(base), grid(metallic));
        let (w, h) = (gb.0.max(gm.0), gb.1.max(gm.1));
        let (mut kd, mut ks) = (Vec::with_capacity(w * h), Vec::with_capacity(w * h));
        for j in 0..h {
            for i in 0..w {
                let uv = Vec2::new((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / h as f32);
                let texel = |c: &Colour| match c {
                    Colour::Texture(t) if (t.width, t.height) == (w, h) => t.data[j * w + i],
                    c => c.at(uv),
                };
                let (d, s) = metallic_colours(texel(base), texel(metallic)[0]);
                kd.push(d);
                ks.push(s);
            }
        }
        let tex = |data: Vec<[f32; 3]>| Colour::Texture(Texture { width: w, height: h, data });
        // A constant metalness of 0 or 1 leaves one of the two constant:
        // a dielectric's F0 is 0.04, a metal diffuses nothing.
        let kd = if metal_const == Some(1.0) { Colour::Const([0.0; 3]) } else { tex(kd) };
        let ks = if metal_const == Some(0.0) { Colour::Const([0.04; 3]) } else { tex(ks) };
        Material { kd, ks, shininess: self.roughness.clone() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The smallest roughness a source gives is its texels' extreme, through
    /// the one conversion for the shininess sources; no sample goes below it.
    #[test]
    fn min_roughness_bounds_every_sample() {
        let tex = |v: &[f32]| Texture { width: v.len(), height: 1, data: v.iter().map(|&x| [x; 3]).collect() };
        let of_s = |s: f64| Shininess(s).perceptual().0;
        let sources = [
            (ShininessSource::Roughness(tex(&[0.3, 0.1, 0.5])), 0.1),
            (ShininessSource::roughness(0.25), 0.25),
            (ShininessSource::Const(1024.0), of_s(1024.0)),
            (ShininessSource::Direct(tex(&[10.0, 100.0])), of_s(100.0)),
            (ShininessSource::Exponential { texture: tex(&[0.0, 0.5]), min: 1.0, max: 2048.0 }, of_s(2048f64.sqrt())),
        ];
        for (src, want) in sources {
            let got = src.min_roughness();
            assert!((got - want).abs() < 1e-6, "{src:?}: {got} against {want}");
            for i in 0..50 {
                let r = src.both_at(Vec2::new(i as f32 / 50.0, 0.37)).1;
                assert!(r >= got - 1e-6, "{src:?}: a sample at {r} below {got}");
            }
        }
    }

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

    /// Roughness and shininess are one parameter: a roughness source gives
    /// r exactly, any source's (s, r) round-trip through the one conversion.
    #[test]
    fn both_at_is_one_conversion() {
        for r in [0.0, 0.05, 0.3, 0.77, 1.0] {
            let (s, back) = ShininessSource::roughness(r).both_at(Vec2::new(0.3, 0.9));
            assert_eq!(back, r as f32 as f64);
            assert_eq!(s, PerceptualRoughness(r as f32 as f64).shininess().0);
        }
        for s in [1.0, 40.0, 2048.0] {
            let (s2, r) = ShininessSource::Const(s).both_at(Vec2::ZERO);
            assert_eq!(s2, s);
            assert!((PerceptualRoughness(r).shininess().0 / s - 1.0).abs() < 1e-9);
        }
    }

    /// kd = base·(1 − m), ks = 0.04 + (base − 0.04)·m per texel, on the
    /// finer grid.
    #[test]
    fn metallic_roughness_textures_combine_per_texel() {
        let base = Colour::Texture(Texture { width: 2, height: 1, data: vec![[1.0, 0.5, 0.0], [0.2; 3]] });
        let metallic = Colour::Const([0.25; 3]);
        let m = MetallicRoughness { base, metallic, roughness: ShininessSource::roughness(0.4) }.material();
        let (Colour::Texture(kd), Colour::Texture(ks)) = (&m.kd, &m.ks) else { panic!("textures expected") };
        assert_eq!((kd.width, kd.height), (2, 1));
        assert_eq!(kd.data[0], [0.75, 0.375, 0.0]);
        assert!((ks.data[0][0] - (0.04 + 0.96 * 0.25)).abs() < 1e-7 && (ks.data[1][1] - (0.04 + 0.16 * 0.25)).abs() < 1e-7);
        let c = MetallicRoughness { base: Colour::Const([0.5; 3]), metallic: Colour::Const([1.0; 3]), ..Default::default() }.material();
        assert_eq!((c.kd.at(Vec2::ZERO), c.ks.at(Vec2::ZERO)), ([0.0; 3], [0.5; 3]));
        // A textured dielectric keeps F0 constant, a textured metal kd.
        let tex = Colour::Texture(Texture { width: 4, height: 1, data: vec![[0.5; 3]; 4] });
        let d = MetallicRoughness { base: tex.clone(), metallic: Colour::Const([0.0; 3]), ..Default::default() }.material();
        assert!(d.kd.is_textured() && d.ks == Colour::Const([0.04; 3]));
        let m = MetallicRoughness { base: tex, metallic: Colour::Const([1.0; 3]), ..Default::default() }.material();
        assert!(m.kd == Colour::Const([0.0; 3]) && m.ks.is_textured());
        // Textures of different shapes meet on the larger side of each axis.
        let wide = Colour::Texture(Texture { width: 8, height: 1, data: vec![[0.5; 3]; 8] });
        let tall = Colour::Texture(Texture { width: 1, height: 4, data: vec![[0.5; 3]; 4] });
        let Colour::Texture(kd) = MetallicRoughness { base: wide, metallic: tall, ..Default::default() }.material().kd else { panic!() };
        assert_eq!((kd.width, kd.height), (8, 4));
        assert!(!ShininessSource::roughness(0.3).is_textured() && !Colour::Const([1.0; 3]).is_textured());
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

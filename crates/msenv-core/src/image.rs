//! Plain linear-light images: RGB f32, row-major, row 0 at the top.

/// A W×H image of linear RGB radiance.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[f32; 3]>,
}

/// The largest radiance a repaired image keeps. Finite values near
/// `f32::MAX` (an EXR may hold them) overflow the filter's f32 sums to ±Inf
/// and then NaN (found by the `bake` fuzz target: a 3×2 lat-long with one
/// `f32::MAX` texel gave NaN texels); 1e30 leaves room for 2²⁷ texels' sum.
pub const MAX_RADIANCE: f32 = 1e30;

impl Image {
    pub fn new(width: usize, height: usize) -> Self {
        Self { width, height, data: vec![[0.0; 3]; width * height] }
    }

    pub fn filled(width: usize, height: usize, v: [f32; 3]) -> Self {
        Self { width, height, data: vec![v; width * height] }
    }

    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> [f32; 3]) -> Self {
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Self { width, height, data }
    }

    #[inline]
    pub fn get(&self, x: usize, y: usize) -> [f32; 3] {
        self.data[y * self.width + x]
    }

    #[inline]
    pub fn set(&mut self, x: usize, y: usize, v: [f32; 3]) {
        self.data[y * self.width + x] = v;
    }

    /// Replaces NaN, ±Inf and negative components by 0 and clamps finite
    /// ones above [`MAX_RADIANCE`]; returns how many pixels had at least one
    /// such component.
    pub fn sanitize(&mut self) -> usize {
        let mut bad = 0;
        for p in &mut self.data {
            let mut was_bad = false;
            for c in p.iter_mut() {
                if !c.is_finite() || *c < 0.0 {
                    *c = 0.0;
                    was_bad = true;
                } else if *c > MAX_RADIANCE {
                    *c = MAX_RADIANCE;
                    was_bad = true;
                }
            }
            bad += was_bad as usize;
        }
        bad
    }

    pub fn bytes(&self) -> usize {
        self.data.len() * 12
    }
}

/// Six square faces in Vulkan/KTX2 order (+X, −X, +Y, −Y, +Z, −Z).
#[derive(Clone, Debug, PartialEq)]
pub struct CubeFaces {
    pub size: usize,
    /// `6 · size²` texels: face-major, then row-major.
    pub data: Vec<[f32; 3]>,
}

impl CubeFaces {
    pub fn new(size: usize) -> Self {
        Self { size, data: vec![[0.0; 3]; 6 * size * size] }
    }

    #[inline]
    pub fn get(&self, f: usize, i: usize, j: usize) -> [f32; 3] {
        self.data[(f * self.size + j) * self.size + i]
    }

    pub fn face(&self, f: usize) -> &[[f32; 3]] {
        let n2 = self.size * self.size;
        &self.data[f * n2..(f + 1) * n2]
    }

    pub fn face_mut(&mut self, f: usize) -> &mut [[f32; 3]] {
        let n2 = self.size * self.size;
        &mut self.data[f * n2..(f + 1) * n2]
    }
}

/// Rec. 709 luminance of linear RGB.
#[inline]
pub fn luminance(c: [f32; 3]) -> f32 {
    LUMA[0] * c[0] + LUMA[1] * c[1] + LUMA[2] * c[2]
}

/// Rec. 709 / sRGB luminance weights of linear R, G, B.
pub const LUMA: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// Cells of a horizontal cross (4×3 cells of n²): `+Y` above `+Z`; the middle
/// row is `−X +Z +X −Z`; `−Y` below `+Z`. With Vulkan face orientation the
/// unfolded faces meet without flips. Indexed by face (Vulkan order).
pub const HCROSS_CELLS: [(usize, usize); 6] = [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)];

/// Six faces (`6·n²` texels, Vulkan order) as a horizontal cross image
/// (4n × 3n, unused cells black).
pub fn faces_to_hcross(data: &[[f32; 3]], n: usize) -> Image {
    let mut im = Image::new(4 * n, 3 * n);
    for (f, &(cx, cy)) in HCROSS_CELLS.iter().enumerate() {
        for j in 0..n {
            for i in 0..n {
                im.set(cx * n + i, cy * n + j, data[(f * n + j) * n + i]);
            }
        }
    }
    im
}

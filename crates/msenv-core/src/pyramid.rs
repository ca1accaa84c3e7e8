//! The lat-long image pyramid the filter reads from: a coarser source for a
//! rougher lobe (DESIGN §1.3).
//!
//! Each level halves both sides; a parent texel is the solid-angle-weighted
//! mean of its 2×2 children. Because a parent row splits into two child rows
//! at the mid polar angle and lat-long solid angles are additive, this keeps
//! `Σ L·ΔΩ` (the environment's total power) exactly at every level.
//!
//! A coarse texel also keeps the power-weighted mean direction (centroid) of
//! what it covers, and the filter weighs it there rather than at its centre.
//! For a smooth region the two coincide; for a sun a few source texels wide
//! the centroid is where its power really is, which keeps the far tails of
//! sharp lobes right: with centres alone, moving a sun by half a coarse
//! texel changes a tail weight `exp(−sθ²/2)` by `e^{sθδ}`, tens of percent
//! three σ out (measured: p99 error 14 % → below 1 % on a synthetic sky).

use crate::dir;
use crate::image::Image;

/// One pyramid level, laid out for the filter's inner loop: planar channels,
/// per-column azimuth tables, per-row polar tables and solid angles.
pub struct Level {
    pub width: usize,
    pub height: usize,
    pub r: Vec<f32>,
    pub g: Vec<f32>,
    pub b: Vec<f32>,
    pub cos_phi: Vec<f32>,
    pub sin_phi: Vec<f32>,
    pub cos_theta: Vec<f64>,
    pub sin_theta: Vec<f64>,
    /// Solid angle of one texel of each row.
    pub solid_angle: Vec<f64>,
    /// Power centroid direction of each texel (planar x, y, z); empty at
    /// level 0, where it is the texel centre.
    pub wx: Vec<f32>,
    pub wy: Vec<f32>,
    pub wz: Vec<f32>,
}

impl Level {
    fn from_planes(width: usize, height: usize, r: Vec<f32>, g: Vec<f32>, b: Vec<f32>) -> Self {
        let (sin_phi, cos_phi): (Vec<f32>, Vec<f32>) = (0..width)
            .map(|x| {
                let (s, c) = dir::latlong_col_phi(x, width).sin_cos();
                (s as f32, c as f32)
            })
            .unzip();
        let (sin_theta, cos_theta): (Vec<f64>, Vec<f64>) =
            (0..height).map(|y| dir::latlong_row_theta(y, height).sin_cos()).unzip();
        let solid_angle = (0..height).map(|y| dir::latlong_texel_solid_angle(y, width, height)).collect();
        Self { width, height, r, g, b, cos_phi, sin_phi, cos_theta, sin_theta, solid_angle, wx: vec![], wy: vec![], wz: vec![] }
    }

    pub fn from_image(im: &Image) -> Self {
        let r = im.data.iter().map(|p| p[0]).collect();
        let g = im.data.iter().map(|p| p[1]).collect();
        let b = im.data.iter().map(|p| p[2]).collect();
        Self::from_planes(im.width, im.height, r, g, b)
    }

    /// The next coarser level, or None when a side is odd or too small.
    /// Rows in parallel, each texel's arithmetic as a serial loop's (the
    /// same bits whatever the thread count).
    pub fn downsample(&self) -> Option<Level> {
        use rayon::prelude::*;
        let (w, h) = (self.width, self.height);
        let (w2, h2) = next_size(w, h)?;
        let mut planes = [vec![0.0f32; w2 * h2], vec![0.0f32; w2 * h2], vec![0.0f32; w2 * h2]];
        let src = [&self.r, &self.g, &self.b];
        for (plane, s) in planes.iter_mut().zip(src) {
            plane.par_chunks_mut(w2).enumerate().with_min_len(8).for_each(|(y, out)| {
                let (wa, wb) = (self.solid_angle[2 * y], self.solid_angle[2 * y + 1]);
                let (na, nb) = ((wa / (2.0 * (wa + wb))) as f32, (wb / (2.0 * (wa + wb))) as f32);
                let (ra, rb) = (&s[2 * y * w..(2 * y + 1) * w], &s[(2 * y + 1) * w..(2 * y + 2) * w]);
                for (x, o) in out.iter_mut().enumerate() {
                    *o = na * (ra[2 * x] + ra[2 * x + 1]) + nb * (rb[2 * x] + rb[2 * x + 1]);
                }
            });
        }
        let [r, g, b] = planes;
        let mut next = Level::from_planes(w2, h2, r, g, b);
        // Power centroids: Σ (luminance·ΔΩ)·ω over the children, normalised.
        // At level 0 the children's directions are their texel centres:
        // `dir::latlong_dir`'s arithmetic with the sines and cosines of each
        // row and column computed once (the same bits as `Level::dir`).
        let centres = self.wx.is_empty().then(|| {
            let cols: Vec<(f64, f64)> = (0..w).map(|x| (2.0 * std::f64::consts::PI * ((x as f64 + 0.5) / w as f64 - 0.5)).sin_cos()).collect();
            let rows: Vec<(f64, f64)> = (0..h).map(|y| (std::f64::consts::PI * ((y as f64 + 0.5) / h as f64)).sin_cos()).collect();
            (cols, rows)
        });
        let child_dir = |cx: usize, cy: usize| match &centres {
            Some((cols, rows)) => {
                let ((sp, cp), (st, ct)) = (cols[cx], rows[cy]);
                glam::DVec3::new(st * sp, ct, -st * cp)
            }
            None => self.dir(cx, cy),
        };
        let n2 = w2 * h2;
        let (mut wx, mut wy, mut wz) = (vec![0.0f32; n2], vec![0.0f32; n2], vec![0.0f32; n2]);
        wx.par_chunks_mut(w2).zip(wy.par_chunks_mut(w2)).zip(wz.par_chunks_mut(w2)).enumerate().for_each(|(y, ((ox, oy), oz))| {
            for x in 0..w2 {
                let mut acc = glam::DVec3::ZERO;
                for (cy, cx) in [(2 * y, 2 * x), (2 * y, 2 * x + 1), (2 * y + 1, 2 * x), (2 * y + 1, 2 * x + 1)] {
                    let i = cy * w + cx;
                    let p = crate::image::luminance([self.r[i], self.g[i], self.b[i]]) as f64 * self.solid_angle[cy];
                    acc += p * child_dir(cx, cy);
                }
                let d = if acc.length_squared() > 0.0 { acc.normalize() } else { dir::latlong_texel_dir(x, y, w2, h2) };
                (ox[x], oy[x], oz[x]) = (d.x as f32, d.y as f32, d.z as f32);
            }
        });
        (next.wx, next.wy, next.wz) = (wx, wy, wz);
        Some(next)
    }

    /// The direction the filter weighs texel (x, y) at.
    pub fn dir(&self, x: usize, y: usize) -> glam::DVec3 {
        if self.wx.is_empty() {
            dir::latlong_texel_dir(x, y, self.width, self.height)
        } else {
            let i = y * self.width + x;
            glam::DVec3::new(self.wx[i] as f64, self.wy[i] as f64, self.wz[i] as f64)
        }
    }

    pub fn to_image(&self) -> Image {
        Image::from_fn(self.width, self.height, |x, y| {
            let i = y * self.width + x;
            [self.r[i], self.g[i], self.b[i]]
        })
    }

    pub fn bytes(&self) -> usize {
        (self.r.len() + self.wx.len()) * 12 + self.width * 8 + self.height * 24
    }
}

/// Level 0 is the source; each next level halves both sides.
pub struct Pyramid {
    pub levels: Vec<Level>,
}

/// The size of the level below a `w`×`h` one: halved while both sides are
/// even, at least 2 rows and 4 columns remain (a 2×1 level is the coarsest).
pub fn next_size(w: usize, h: usize) -> Option<(usize, usize)> {
    (w.is_multiple_of(2) && h.is_multiple_of(2) && h >= 2 && w >= 4).then_some((w / 2, h / 2))
}

/// Every level's size of the pyramid of a `w`×`h` lat-long image, finest first.
pub fn level_sizes(w: usize, h: usize) -> Vec<(usize, usize)> {
    let mut sizes = vec![(w, h)];
    while let Some(next) = next_size(sizes[sizes.len() - 1].0, sizes[sizes.len() - 1].1) {
        sizes.push(next);
    }
    sizes
}

impl Pyramid {
    pub fn new(im: &Image) -> Self {
        let mut levels = vec![Level::from_image(im)];
        while let Some(next) = levels.last().unwrap().downsample() {
            levels.push(next);
        }
        Self { levels }
    }

    pub fn bytes(&self) -> usize {
        self.levels.iter().map(Level::bytes).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every level's planes and power centroids are the plain serial
    /// formulas' bits (`Level::dir` for the children's directions), though
    /// `downsample` computes rows in parallel and level 0's directions from
    /// tables of row and column sines.
    #[test]
    fn downsample_is_the_serial_formula_bit_for_bit() {
        let im = Image::from_fn(96, 48, |x, y| [((x * 13 + y * 7) % 17) as f32 * 0.7, (y % 5) as f32 + 0.25, if (x + y) % 9 == 0 { 0.0 } else { 1.5 }]);
        let p = Pyramid::new(&im);
        assert!(p.levels.len() >= 4);
        for k in 1..p.levels.len() {
            let (a, b) = (&p.levels[k - 1], &p.levels[k]);
            let (w, w2) = (a.width, b.width);
            for y in 0..b.height {
                for x in 0..w2 {
                    let mut acc = glam::DVec3::ZERO;
                    for (cy, cx) in [(2 * y, 2 * x), (2 * y, 2 * x + 1), (2 * y + 1, 2 * x), (2 * y + 1, 2 * x + 1)] {
                        let i = cy * w + cx;
                        acc += crate::image::luminance([a.r[i], a.g[i], a.b[i]]) as f64 * a.solid_angle[cy] * a.dir(cx, cy);
                    }
                    let d = if acc.length_squared() > 0.0 { acc.normalize() } else { dir::latlong_texel_dir(x, y, w2, b.height) };
                    let i = y * w2 + x;
                    assert_eq!((b.wx[i], b.wy[i], b.wz[i]), (d.x as f32, d.y as f32, d.z as f32), "level {k} texel ({x}, {y})");
                    let (wa, wb) = (a.solid_angle[2 * y], a.solid_angle[2 * y + 1]);
                    let (na, nb) = ((wa / (2.0 * (wa + wb))) as f32, (wb / (2.0 * (wa + wb))) as f32);
                    let at = |cx: usize, cy: usize| a.g[cy * w + cx];
                    assert_eq!(b.g[i], na * (at(2 * x, 2 * y) + at(2 * x + 1, 2 * y)) + nb * (at(2 * x, 2 * y + 1) + at(2 * x + 1, 2 * y + 1)));
                }
            }
        }
    }

    #[test]
    fn pyramid_keeps_total_power_at_every_level() {
        let im = Image::from_fn(64, 32, |x, y| [(x * 7 % 5) as f32, (y % 3) as f32 + 0.5, ((x + y) % 11) as f32]);
        let p = Pyramid::new(&im);
        assert_eq!(p.levels.len(), 6); // 64x32 .. 2x1
        let power = |l: &Level| -> f64 {
            (0..l.height).map(|y| (0..l.width).map(|x| l.g[y * l.width + x] as f64).sum::<f64>() * l.solid_angle[y]).sum()
        };
        let p0 = power(&p.levels[0]);
        for l in &p.levels {
            assert!((power(l) - p0).abs() < 1e-5 * p0, "{}x{}", l.width, l.height);
        }
    }
}

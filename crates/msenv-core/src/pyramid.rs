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
    /// The variance (rad², per axis: θ, and φ in radians of longitude) of
    /// where a splatted level (`splat_down`) has put the power of level 0's
    /// texels about their own centres: 0 for level 0 and for the box-mean
    /// levels (`downsample`), which place it at the power centroids.
    pub spread: f64,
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
        Self { width, height, r, g, b, cos_phi, sin_phi, cos_theta, sin_theta, solid_angle, spread: 0.0, wx: vec![], wy: vec![], wz: vec![] }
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
    /// Each level's power splatted onto its texel centres (`centred`),
    /// made when first asked for.
    centred: Vec<std::sync::OnceLock<Level>>,
}

/// The tent's taps from four fine texels (centres 1.5, 0.5, 0.5 and 1.5
/// fine texels from the coarse centre, ¾ and ¼ of a coarse texel): the
/// weights `1 − |offset|` of linear interpolation, so each fine texel's
/// power goes to its two nearest coarse centres in shares that keep its
/// position (`Level::splat_down`).
const TENT: [f32; 4] = [0.25, 0.75, 0.75, 0.25];

impl Level {
    /// The next coarser level of a level whose texels sit at their centres
    /// (level 0, or a level made by this): each texel's power `L·ΔΩ` goes
    /// to the two nearest coarse centres along each axis with linear
    /// interpolation's weights (its adjoint), so the coarse texel centres
    /// hold the power with its first moment in (θ, φ) kept, not only its
    /// sum as the box mean does. A row kernel, which must weigh every
    /// texel at its centre (a centroid per texel would break the shift
    /// invariance it rests on), then errs by the power's spread about the
    /// centres (second order in the texel size) rather than by its offset
    /// from them (first order): a sun a quarter of a coarse texel off
    /// centre moved a lobe's tail weight `exp(−sθ²/2)` by `e^{sθδ}`.
    ///
    /// Across a pole a fine row's outer neighbour is the same row half a
    /// turn round, so the first and last coarse rows take their outer tap
    /// from there. The returned level's `solid_angle` is the splat of the
    /// fine solid angles (what a constant environment puts on each coarse
    /// texel; they sum to 4π) and its planes are power over it, so a
    /// constant environment stays that constant (to f32 rounding) and row
    /// kernels weigh the splatted power. `None` as for `downsample`.
    pub fn splat_down(&self) -> Option<Level> {
        use rayon::prelude::*;
        let (w, h) = (self.width, self.height);
        let (w2, h2) = next_size(w, h)?;
        // Columns: Σ_k TENT[k]·P(2C − 1 + k) along a fine row, wrapped,
        // with the row read `shift` columns round (half a turn: the row
        // across the pole).
        let columns = |plane: &[f32], y: usize, shift: usize, out: &mut [f32]| {
            let row = &plane[y * w..(y + 1) * w];
            let a = self.solid_angle[y] as f32;
            for (c, o) in out.iter_mut().enumerate() {
                let mut acc = 0.0f32;
                for (k, t) in TENT.iter().enumerate() {
                    acc += t * row[(2 * c + w - 1 + k + shift) % w];
                }
                *o = acc * a;
            }
        };
        // Fine row index of tap k for coarse row R: 2R − 1 + k, where −1 and
        // h are the first and last fine rows half a turn round.
        let tap = |r: usize, k: usize| -> (usize, usize) {
            let y = 2 * r + k;
            if y == 0 {
                (0, w / 2)
            } else if y == h + 1 {
                (h - 1, w / 2)
            } else {
                (y - 1, 0)
            }
        };
        let area: Vec<f64> = (0..h2).map(|r| (0..4).map(|k| TENT[k] as f64 * self.solid_angle[tap(r, k).0]).sum::<f64>() * 2.0).collect();
        let mut planes = [vec![0.0f32; w2 * h2], vec![0.0f32; w2 * h2], vec![0.0f32; w2 * h2]];
        for (plane, src) in planes.iter_mut().zip([&self.r, &self.g, &self.b]) {
            plane.par_chunks_mut(w2).enumerate().with_min_len(4).for_each_init(
                || vec![0.0f32; w2],
                |q, (r, out)| {
                    out.fill(0.0);
                    for (k, t) in TENT.iter().enumerate() {
                        let (y, shift) = tap(r, k);
                        columns(src, y, shift, q);
                        for (o, v) in out.iter_mut().zip(q.iter()) {
                            *o += t * v;
                        }
                    }
                    let inv = (1.0 / area[r]) as f32;
                    for o in out.iter_mut() {
                        *o *= inv;
                    }
                },
            );
        }
        let [r, g, b] = planes;
        let mut next = Level::from_planes(w2, h2, r, g, b);
        next.solid_angle = area;
        // A fine texel ¼ of a coarse texel h from its nearest centre goes
        // ¾ there and ¼ to the centre ¾h away: variance ¾(h/4)² + ¼(3h/4)²
        // = 3h²/16 about where it was, added to what it had.
        let h = std::f64::consts::PI / h2 as f64;
        next.spread = self.spread + 0.1875 * h * h;
        Some(next)
    }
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
        let centred = levels.iter().map(|_| std::sync::OnceLock::new()).collect();
        Self { levels, centred }
    }

    /// Level `l` for a row kernel: level 0 itself, a coarser one with its
    /// power splatted onto the texel centres (`Level::splat_down`, from the
    /// centred level above it), made on first use and kept.
    pub fn centred(&self, l: usize) -> &Level {
        if l == 0 {
            return &self.levels[0];
        }
        // Not `get_or_init`: the splat is a rayon job, and a worker waiting
        // inside it can steal a task that asks for the same cell, which then
        // blocks on its own initialisation (rayon#1251; `shared.rs`). Two
        // threads asking at once both splat; the first to finish is kept.
        if let Some(level) = self.centred[l].get() {
            return level;
        }
        let level = self.centred(l - 1).splat_down().expect("the pyramid's level sizes");
        let _ = self.centred[l].set(level);
        self.centred[l].get().expect("set above")
    }

    pub fn bytes(&self) -> usize {
        self.levels.iter().map(Level::bytes).sum::<usize>() + self.centred.iter().filter_map(|c| c.get()).map(Level::bytes).sum::<usize>()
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

    /// The splatted levels keep a constant that constant (to f32
    /// rounding), their solid angles sum to 4π, and they keep the total
    /// power.
    #[test]
    fn centred_levels_keep_a_constant_and_the_power() {
        let p = Pyramid::new(&Image::from_fn(64, 32, |_, _| [2.0, 2.0, 2.0]));
        for l in 1..p.levels.len() {
            let c = p.centred(l);
            assert!((c.solid_angle.iter().sum::<f64>() * c.width as f64 - 4.0 * std::f64::consts::PI).abs() < 1e-9, "level {l}");
            for v in c.r.iter().chain(&c.g).chain(&c.b) {
                assert!((v - 2.0).abs() < 1e-6, "level {l}: {v}");
            }
        }
        let im = Image::from_fn(64, 32, |x, y| [(x * 7 % 5) as f32, (y % 3) as f32 + 0.5, if x == 9 && y == 0 { 300.0 } else { 0.1 }]);
        let p = Pyramid::new(&im);
        let power = |l: &Level, plane: &[f32]| -> f64 { (0..l.height).map(|y| (0..l.width).map(|x| plane[y * l.width + x] as f64).sum::<f64>() * l.solid_angle[y]).sum() };
        for ch in 0..3 {
            let plane = |l: &'_ Level| -> Vec<f32> { [&l.r, &l.g, &l.b][ch].clone() };
            let p0 = power(&p.levels[0], &plane(&p.levels[0]));
            for l in 1..p.levels.len() {
                let c = p.centred(l);
                assert!((power(c, &plane(c)) - p0).abs() < 1e-5 * p0, "level {l} channel {ch}");
            }
        }
    }

    /// One bright texel's power, splatted, keeps its position (the first
    /// moment in θ and in φ) at every level, and its spread about it is the
    /// level's `spread`, in both axes: the truths the row kernels'
    /// `lobe::deblurred` rests on.
    #[test]
    fn centred_levels_keep_a_texels_position_and_spread_it_by_their_spread() {
        for (sx, sy) in [(100, 50), (37, 77), (128, 64)] {
            let im = Image::from_fn(256, 128, |x, y| if (x, y) == (sx, sy) { [1.0; 3] } else { [0.0; 3] });
            let p = Pyramid::new(&im);
            let (theta0, phi0) = (dir::latlong_row_theta(sy, 128), dir::latlong_col_phi(sx, 256));
            for l in 1..=4 {
                let c = p.centred(l);
                let (mut m0, mut mt, mut mp, mut vt, mut vp) = (0.0, 0.0, 0.0, 0.0, 0.0);
                for y in 0..c.height {
                    for x in 0..c.width {
                        let pw = c.g[y * c.width + x] as f64 * c.solid_angle[y];
                        let (dt, dp) = (dir::latlong_row_theta(y, c.height) - theta0, dir::latlong_col_phi(x, c.width) - phi0);
                        m0 += pw;
                        mt += pw * dt;
                        mp += pw * dp;
                        vt += pw * dt * dt;
                        vp += pw * dp * dp;
                    }
                }
                let h = std::f64::consts::PI / c.height as f64;
                assert!((mt / m0).abs() < 1e-6 && (mp / m0).abs() < 1e-6, "texel ({sx}, {sy}) level {l}: moved by ({}, {})", mt / m0, mp / m0);
                for v in [vt / m0, vp / m0] {
                    assert!((v - c.spread).abs() < 1e-6 * h * h, "texel ({sx}, {sy}) level {l}: spread {v}, the level's {}", c.spread);
                }
            }
        }
    }

    /// Across a pole a texel's outer share goes to the same row half a turn
    /// round: one bright texel in the first (or last) row keeps its
    /// direction (the power-weighted mean of the coarse centres') to a small
    /// part of a coarse texel, where splatting both shares on its own side
    /// would move it a quarter of one.
    #[test]
    fn centred_levels_split_a_polar_texel_across_the_pole() {
        for (sx, sy) in [(10, 0), (77, 127)] {
            let im = Image::from_fn(256, 128, |x, y| if (x, y) == (sx, sy) { [1.0; 3] } else { [0.0; 3] });
            let p = Pyramid::new(&im);
            let want = dir::latlong_texel_dir(sx, sy, 256, 128);
            let c = p.centred(1);
            let mut acc = glam::DVec3::ZERO;
            for y in 0..c.height {
                for x in 0..c.width {
                    acc += c.g[y * c.width + x] as f64 * c.solid_angle[y] * dir::latlong_texel_dir(x, y, c.width, c.height);
                }
            }
            let h = std::f64::consts::PI / c.height as f64;
            let moved = acc.normalize().angle_between(want);
            assert!(moved < 0.05 * h, "texel ({sx}, {sy}): moved {} coarse texels", moved / h);
        }
    }
}

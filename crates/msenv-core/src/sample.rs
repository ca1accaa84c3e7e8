//! The texture fetches a GPU makes, reproduced on the CPU: seamless bilinear
//! cube filtering (Vulkan's edge and corner rules) and the bicubic lat-long
//! resampling the layouts are filled with. The layouts' own samplers
//! (`CubeChain::sample`, `Volume::sample`) are built on these.

use crate::dir::{self, cube_face_ab, face_frame};
use glam::DVec3;

/// `⌊x⌋` for `|x| < 2⁶³` (NaN gives 0; beyond ±2⁶³, ±inf included, the
/// saturated ±2⁶³: the samplers never pass such values), exact, inlined. Written by hand
/// because x86-64's baseline instruction set has no rounding instruction, so
/// `f64::floor` is a libm call, and the samplers take up to five per query
/// (measured: 13 % of `Volume::sample` with the volume in cache).
#[inline(always)]
pub fn floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x { t - 1.0 } else { t }
}

/// Bilinear lat-long fetch: u wraps, v clamps to the edge rows. Texel
/// centres at ((i+½)/W, (j+½)/H), as a GPU sampler with `Repeat` in u and
/// `ClampToEdge` in v: how the renderer reads the background and the
/// mirror (`render::shade` re-exports it), and the reconstruction the
/// references integrate narrow lobes over (`Environment::radiance_bilinear`).
pub fn sample_latlong_bilinear(im: &crate::image::Image, d: DVec3) -> [f32; 3] {
    let (u, v) = crate::dir::latlong_uv(d);
    let (w, h) = (im.width as i64, im.height as i64);
    let x = u * w as f64 - 0.5;
    let y = v * h as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let at = |xi: i64, yi: i64| im.data[(yi.clamp(0, h - 1) * w + xi.rem_euclid(w)) as usize];
    let (a, b, c, e) = (at(x0, y0), at(x0 + 1, y0), at(x0, y0 + 1), at(x0 + 1, y0 + 1));
    std::array::from_fn(|k| {
        let top = a[k] + fx * (b[k] - a[k]);
        let bot = c[k] + fx * (e[k] - c[k]);
        top + fy * (bot - top)
    })
}

/// Bicubic (Catmull-Rom) sample of a lat-long image in direction d: wraps in
/// azimuth; across a pole the row beyond is the same row half a turn away.
/// Used to resample the fast path's lat-long maps into the layouts; cubic
/// rather than bilinear because the resampled field is sampled once more by
/// the GPU, and errors would add.
pub fn sample_latlong(im: &crate::image::Image, d: DVec3) -> [f32; 3] {
    // Catmull-Rom can undershoot next to a bright source; radiance is ≥ 0.
    sample_latlong_raw(&im.data, im.width, im.height, d).map(|v| v.max(0.0))
}

/// `sample_latlong` at the direction's texture coordinates (`dir::latlong_uv`,
/// or a `dir::CubeUv` table's).
pub fn sample_latlong_at(im: &crate::image::Image, u: f64, v: f64) -> [f32; 3] {
    sample_latlong_uv(&im.data, im.width, im.height, u, v).map(|v| v.max(0.0))
}

/// `sample_latlong` of a `w`×`h` lat-long grid of any number of channels,
/// without the clamp at 0 (the filter's kernel maps interpolate sums of
/// weighted radiance and of weights alike, then divide).
pub fn sample_latlong_raw<const N: usize>(data: &[[f32; N]], w: usize, h: usize, d: DVec3) -> [f32; N] {
    let (u, v) = dir::latlong_uv(d);
    sample_latlong_uv(data, w, h, u, v)
}

/// `sample_latlong_raw` at texture coordinates `(u, v)` (`dir::latlong_uv`),
/// for callers that read several grids in one direction.
#[inline]
pub fn sample_latlong_uv<const N: usize>(data: &[[f32; N]], w: usize, h: usize, u: f64, v: f64) -> [f32; N] {
    sample_latlong_taps(data, &LatLongTaps::new(w, h, u, v))
}

/// Where a bicubic lat-long sample at `(u, v)` on a `w`×`h` grid reads and
/// with what weights: computed once for several grids of one size read at
/// one point (`sample_latlong_taps`).
#[derive(Clone, Copy, Debug)]
pub struct LatLongTaps {
    pub width: usize,
    pub height: usize,
    x0: i64,
    y0: i64,
    wx: [f32; 4],
    wy: [f32; 4],
}

impl LatLongTaps {
    #[inline(always)]
    pub fn new(w: usize, h: usize, u: f64, v: f64) -> Self {
        let (x0, y0, wx, wy) = latlong_taps(w, h, u, v);
        LatLongTaps { width: w, height: h, x0, y0, wx, wy }
    }
}

/// `sample_latlong_uv` of a grid of the taps' size, the same bits.
#[inline]
pub fn sample_latlong_taps<const N: usize>(data: &[[f32; N]], t: &LatLongTaps) -> [f32; N] {
    let (w, h) = (t.width, t.height);
    debug_assert_eq!(data.len(), w * h);
    let (x0, y0, wx, wy) = (t.x0, t.y0, &t.wx, &t.wy);
    let (wi, hi) = (w as i64, h as i64);
    // Away from the seam and the poles the 4×4 taps are one block: no
    // wrapping (its integer divisions were about a quarter of a sample's
    // cost, measured in `IblChain::source_level`), the same products in the
    // same order as `sample_latlong_wrapped`, so the same bits (tested).
    if x0 >= 1 && x0 + 2 < wi && y0 >= 1 && y0 + 2 < hi {
        let base = ((y0 - 1) * wi + x0 - 1) as usize;
        let mut out = [0.0f32; N];
        for (dy, wyv) in wy.iter().enumerate() {
            let row = &data[base + dy * w..][..4];
            let mut acc = [0.0f32; N];
            for (t, wxv) in row.iter().zip(wx) {
                for c in 0..N {
                    acc[c] += wxv * t[c];
                }
            }
            for c in 0..N {
                out[c] += wyv * acc[c];
            }
        }
        return out;
    }
    sample_latlong_wrapped(data, w, h, x0, y0, wx, wy)
}

/// `Σ_k weights[k] · sample_latlong_taps(grids[k], t)` for grids of the
/// taps' size (a volume voxel's shells, `Volume::bake`), with the shells
/// summed first, tap by tap, as twelve lanes (4 texels × 3 channels: the
/// sums vectorise), then the rows' and columns' weights: ~4× fewer
/// operations than four samples. Not the same bits as those (the sums are
/// in another order); within f32 rounding of them (tested).
#[inline(always)]
pub fn sample_latlong_mix(grids: &[&[[f32; 3]]], weights: &[f32], t: &LatLongTaps) -> [f32; 3] {
    let (w, h) = (t.width, t.height);
    let (x0, y0) = (t.x0, t.y0);
    if x0 >= 1 && x0 + 2 < w as i64 && y0 >= 1 && y0 + 2 < h as i64 {
        let base = ((y0 - 1) * w as i64 + x0 - 1) as usize;
        let mut acc = [0.0f32; 12];
        for (dy, &wy) in t.wy.iter().enumerate() {
            let mut row = [0.0f32; 12];
            for (g, &wk) in grids.iter().zip(weights) {
                let taps: &[f32; 12] = g[base + dy * w..][..4].as_flattened().try_into().expect("4 texels of 3");
                for (r, &v) in row.iter_mut().zip(taps) {
                    *r += wk * v;
                }
            }
            for (a, &r) in acc.iter_mut().zip(&row) {
                *a += wy * r;
            }
        }
        let mut out = [0.0f32; 3];
        for (x, &wx) in t.wx.iter().enumerate() {
            for c in 0..3 {
                out[c] += wx * acc[3 * x + c];
            }
        }
        return out;
    }
    let mut out = [0.0f32; 3];
    for (g, &wk) in grids.iter().zip(weights) {
        let p = sample_latlong_wrapped(g, w, h, x0, y0, &t.wx, &t.wy);
        for c in 0..3 {
            out[c] += wk * p[c];
        }
    }
    out
}

/// The first tap's column and row of a bicubic lat-long sample at `(u, v)`
/// and the Catmull-Rom weights of its four columns and four rows.
#[inline(always)]
fn latlong_taps(w: usize, h: usize, u: f64, v: f64) -> (i64, i64, [f32; 4], [f32; 4]) {
    let x = u * w as f64 - 0.5;
    let y = v * h as f64 - 0.5;
    let (x0, y0) = (floor(x), floor(y));
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let cr = |t: f32| {
        // Catmull-Rom weights for taps at −1, 0, 1, 2.
        let t2 = t * t;
        let t3 = t2 * t;
        [
            0.5 * (-t3 + 2.0 * t2 - t),
            0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
            0.5 * (-3.0 * t3 + 4.0 * t2 + t),
            0.5 * (t3 - t2),
        ]
    };
    (x0 as i64, y0 as i64, cr(fx), cr(fy))
}

/// The 4×4 taps around column `x0`, row `y0`, each wrapped: in azimuth,
/// and across a pole to the same row half a turn away.
#[inline]
fn sample_latlong_wrapped<const N: usize>(data: &[[f32; N]], w: usize, h: usize, x0: i64, y0: i64, wx: &[f32; 4], wy: &[f32; 4]) -> [f32; N] {
    let (w, h) = (w as i64, h as i64);
    // The four rows read: across a pole, the row beyond is the same row
    // half a turn away; and the four columns, as they are and half a turn on.
    let rows: [(usize, bool); 4] = std::array::from_fn(|dy| {
        let yi = y0 + dy as i64 - 1;
        let (yi, turned) = if yi < 0 {
            (-1 - yi, true)
        } else if yi >= h {
            (2 * h - 1 - yi, true)
        } else {
            (yi, false)
        };
        ((yi.clamp(0, h - 1) * w) as usize, turned)
    });
    let cols: [[usize; 4]; 2] = std::array::from_fn(|t| std::array::from_fn(|dx| (x0 + dx as i64 - 1 + if t == 1 { w / 2 } else { 0 }).rem_euclid(w) as usize));
    let mut out = [0.0f32; N];
    for (&(row, turned), wyv) in rows.iter().zip(wy) {
        let cols = &cols[turned as usize];
        let mut acc = [0.0f32; N];
        for (&col, wxv) in cols.iter().zip(wx) {
            let t = data[row + col];
            for c in 0..N {
                acc[c] += wxv * t[c];
            }
        }
        for c in 0..N {
            out[c] += wyv * acc[c];
        }
    }
    out
}

/// Texel (i, j) of face f of an n×n cube, where i or j may be one texel past
/// an edge: the texel is then found on the neighbouring face by unfolding the
/// cube about the shared edge, as seamless cube filtering does (Vulkan spec,
/// "Cube Map Edge Handling"). `None` for a corner (both out of range).
#[inline]
fn cube_texel(data: &[[f32; 3]], n: usize, f: usize, i: i64, j: i64) -> Option<[f32; 3]> {
    cube_texel_index(n, f, i, j).map(|k| data[k])
}

/// Where `cube_texel` reads: the index of texel (i, j) of face f in a
/// level's `6·n²` texels, across an edge on the neighbouring face; `None`
/// for a corner.
#[inline]
fn cube_texel_index(n: usize, f: usize, i: i64, j: i64) -> Option<usize> {
    let inside = |k: i64| k >= 0 && k < n as i64;
    match (inside(i), inside(j)) {
        (true, true) => Some((f * n + j as usize) * n + i as usize),
        (false, false) => None,
        _ => {
            let a = 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
            let b = 2.0 * (j as f64 + 0.5) / n as f64 - 1.0;
            let (ac, bc) = (a.clamp(-1.0, 1.0), b.clamp(-1.0, 1.0));
            let beyond = (a - ac).abs() + (b - bc).abs();
            let (nrm, t, bt) = face_frame(f);
            // The point `beyond` past the edge, folded onto the neighbour face.
            let q = nrm * (1.0 - beyond) + t * ac + bt * bc;
            let (f2, a2, b2) = cube_face_ab(q);
            let i2 = (((a2 + 1.0) * 0.5 * n as f64) as usize).min(n - 1);
            let j2 = (((b2 + 1.0) * 0.5 * n as f64) as usize).min(n - 1);
            Some((f2 * n + j2) * n + i2)
        }
    }
}

/// The texels a seamless bilinear fetch (`sample_cube_face`) at face
/// coordinates `(f, a, b)` of an n² level reads, with their weights: the
/// fetch is `Σ w·texel` over these (to f32 rounding). At a corner the
/// missing texel's weight goes a third to each of the other three, as its
/// stand-in, their mean, does. A fit of a level's texels to a field
/// (`cube_fit`) solves with these.
pub fn fetch_taps(n: usize, f: usize, a: f64, b: f64) -> [(usize, f32); 4] {
    let (i0, j0, fu, fv) = footprint(n, a, b);
    let w = [(1.0 - fu) * (1.0 - fv), fu * (1.0 - fv), (1.0 - fu) * fv, fu * fv];
    let idx = [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(di, dj)| cube_texel_index(n, f, i0 + di, j0 + dj));
    let mut taps = [(0usize, 0.0f32); 4];
    let missing = idx.iter().position(Option::is_none);
    let share = missing.map_or(0.0, |m| w[m] / 3.0);
    for (t, (k, wt)) in taps.iter_mut().zip(idx.iter().zip(w)) {
        // The missing texel's own tap keeps weight 0 on texel 0.
        *t = match k {
            Some(k) => (*k, wt + share),
            None => (0, 0.0),
        };
    }
    taps
}

/// Seamless bilinear sample of one cube level (6·n² texels) in direction d.
/// At a face corner the missing fourth texel is the mean of the other three.
pub fn sample_cube_level(data: &[[f32; 3]], n: usize, d: DVec3) -> [f32; 3] {
    let (f, a, b) = cube_face_ab(d);
    sample_cube_face(data, n, f, a, b)
}

/// `sample_cube_level` at d's face coordinates `(f, a, b) = cube_face_ab(d)`,
/// which a fetch between two levels finds once for both.
#[inline]
pub fn sample_cube_face(data: &[[f32; 3]], n: usize, f: usize, a: f64, b: f64) -> [f32; 3] {
    let (i0, j0, fu, fv) = footprint(n, a, b);
    let t = if i0 >= 0 && j0 >= 0 && i0 + 1 < n as i64 && j0 + 1 < n as i64 {
        // All four texels on face f (almost every fetch of a large face).
        let k = (f * n + j0 as usize) * n + i0 as usize;
        [data[k], data[k + 1], data[k + n], data[k + n + 1]]
    } else {
        let mut t = [
            cube_texel(data, n, f, i0, j0),
            cube_texel(data, n, f, i0 + 1, j0),
            cube_texel(data, n, f, i0, j0 + 1),
            cube_texel(data, n, f, i0 + 1, j0 + 1),
        ];
        if let Some(missing) = t.iter().position(Option::is_none) {
            t[missing] = Some(mean_of_three(t.iter().flatten().copied()));
        }
        t.map(Option::unwrap)
    };
    bilerp(t, fu, fv)
}

/// The 2×2 texel footprint of a bilinear fetch at face coordinates (a, b)
/// of an n×n face: the top-left texel (i0, j0) (−1 or n − 1 at the edges)
/// and the weights towards the next column and row.
#[inline(always)]
fn footprint(n: usize, a: f64, b: f64) -> (i64, i64, f32, f32) {
    let u = (a + 1.0) * 0.5 * n as f64 - 0.5;
    let v = (b + 1.0) * 0.5 * n as f64 - 0.5;
    let (i0, j0) = (floor(u), floor(v));
    (i0 as i64, j0 as i64, (u - i0) as f32, (v - j0) as f32)
}

/// Bilinear blend of a footprint's texels [t00, t10, t01, t11].
#[inline(always)]
fn bilerp([t00, t10, t01, t11]: [[f32; 3]; 4], fu: f32, fv: f32) -> [f32; 3] {
    let mut out = [0.0f32; 3];
    for c in 0..3 {
        let top = t00[c] + fu * (t10[c] - t00[c]);
        let bot = t01[c] + fu * (t11[c] - t01[c]);
        out[c] = top + fv * (bot - top);
    }
    out
}

/// What a fetch reads for a cube corner's missing texel: the mean of the
/// footprint's other three, summed in footprint order.
fn mean_of_three(texels: impl Iterator<Item = [f32; 3]>) -> [f32; 3] {
    let mut sum = [0.0f32; 3];
    for x in texels {
        for c in 0..3 {
            sum[c] += x[c] / 3.0;
        }
    }
    sum
}

/// Cube levels laid out for fast CPU fetches: every face with a one-texel
/// border that holds its seamless neighbours (what `cube_texel` finds
/// across the edge; a corner holds the mean of its three neighbours, as the
/// one fetch that reads it computes), so a bilinear fetch never leaves its
/// face and takes no branch. The same numbers as `sample_cube_face`, bit for
/// bit (tested), for 6·(4n + 4) more texels a level.
#[derive(Clone, Debug)]
pub struct PaddedLevels {
    /// Per level: n, and `6·(n+2)²` texels, face-major, row-major, texel
    /// (i, j) ∈ [−1, n]² at `(f·(n+2) + j+1)·(n+2) + i+1`.
    levels: Vec<(usize, Vec<[f32; 3]>)>,
}

impl PaddedLevels {
    /// Pads levels whose level k has `max(1, size >> k)`² faces.
    pub fn new(levels: &[Vec<[f32; 3]>], size: usize) -> Self {
        let levels = levels
            .iter()
            .enumerate()
            .map(|(k, data)| {
                let n = (size >> k).max(1);
                let m = n + 2;
                let mut out = vec![[0.0f32; 3]; 6 * m * m];
                let at = |f: usize, i: i64, j: i64| (f * m + (j + 1) as usize) * m + (i + 1) as usize;
                for f in 0..6 {
                    for j in -1..=n as i64 {
                        for i in -1..=n as i64 {
                            if let Some(t) = cube_texel(data, n, f, i, j) {
                                out[at(f, i, j)] = t;
                            }
                        }
                    }
                    // Corners: the mean of the other three texels of the one
                    // 2×2 footprint that holds the corner, summed in the
                    // footprint's order (t00, t10, t01, t11) as the fetch does.
                    let e = n as i64;
                    for (ci, cj, i0, j0) in [(-1, -1, -1, -1), (e, -1, e - 1, -1), (-1, e, -1, e - 1), (e, e, e - 1, e - 1)] {
                        let others = [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter().map(|(di, dj)| (i0 + di, j0 + dj)).filter(|&ij| ij != (ci, cj));
                        let mean = mean_of_three(others.map(|(i, j)| out[at(f, i, j)]));
                        out[at(f, ci, cj)] = mean;
                    }
                }
                (n, out)
            })
            .collect();
        Self { levels }
    }

    /// `sample_cube_face(levels[k], n_k, f, a, b)`.
    #[inline(always)]
    pub fn sample_face(&self, k: usize, f: usize, a: f64, b: f64) -> [f32; 3] {
        let (n, data) = (&self.levels[k].0, &self.levels[k].1);
        let (n, m) = (*n, *n + 2);
        let (i0, j0, fu, fv) = footprint(n, a, b);
        // i0, j0 ∈ [−1, n−1] for a, b ∈ [−1, 1]: the footprint is on the padded face.
        let (i0, j0) = ((i0 + 1).clamp(0, n as i64) as usize, (j0 + 1).clamp(0, n as i64) as usize);
        let q = (f * m + j0) * m + i0;
        bilerp([data[q], data[q + 1], data[q + m], data[q + m + 1]], fu, fv)
    }

    pub fn len(&self) -> usize {
        self.levels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.levels.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four shells mixed tap by tap are the weighted sum of their samples,
    /// within f32 rounding, inside and across the seam and the poles.
    #[test]
    #[allow(clippy::needless_range_loop)]
    fn latlong_mix_is_the_weighted_sum_of_samples() {
        let mut rng = crate::rng::SplitMix64(29);
        for (w, h) in [(8usize, 4usize), (64, 32), (256, 128)] {
            let grids: Vec<Vec<[f32; 3]>> = (0..4).map(|_| (0..w * h).map(|_| std::array::from_fn(|_| rng.next_f64() as f32)).collect()).collect();
            let refs: Vec<&[[f32; 3]]> = grids.iter().map(|g| g.as_slice()).collect();
            let weights = [-0.0625f32, 0.5625, 0.5625, -0.0625];
            for i in 0..2000 {
                let (u, v) = match i % 4 {
                    0 => (rng.next_f64(), 1e-9 + 0.5 * rng.next_f64() / h as f64),
                    1 => (1.0 - 1e-9, rng.next_f64()),
                    _ => (rng.next_f64(), rng.next_f64()),
                };
                let t = LatLongTaps::new(w, h, u, v);
                for n in 1..=4 {
                    let got = sample_latlong_mix(&refs[..n], &weights[..n], &t);
                    for c in 0..3 {
                        let want: f32 = (0..n).map(|k| weights[k] * sample_latlong_taps(refs[k], &t)[c]).sum();
                        assert!((got[c] - want).abs() < 1e-5, "{w}×{h} at ({u}, {v}), {n} shells: {} vs {want}", got[c]);
                    }
                }
            }
        }
    }

    #[test]
    fn floor_is_f64_floor() {
        let mut rng = crate::rng::SplitMix64(3);
        let edges = [0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 1.0 - f64::EPSILON, -1.0 + f64::EPSILON, 2f64.powi(52) + 0.5, -(2f64.powi(52)) - 0.5, 2f64.powi(60), -(2f64.powi(62))];
        let random = (0..100_000).map(|_| (rng.next_f64() - 0.5) * 10f64.powi((rng.next_f64() * 12.0) as i32 - 3));
        for x in edges.into_iter().chain(random) {
            assert_eq!(floor(x), x.floor(), "{x}");
        }
        assert_eq!(floor(f64::NAN), 0.0);
    }

    /// The interior block of `sample_latlong_uv` reads what the wrapped taps
    /// read, bit for bit, on grids of every shape (a 4×2 grid has no
    /// interior), at random points and next to the seam and the poles.
    #[test]
    fn latlong_interior_block_is_the_wrapped_rule() {
        let mut rng = crate::rng::SplitMix64(13);
        for (w, h) in [(4usize, 2usize), (5, 3), (8, 4), (64, 32), (1024, 512)] {
            let data: Vec<[f32; 4]> = (0..w * h).map(|_| std::array::from_fn(|_| rng.next_f64() as f32)).collect();
            let edge = [0.0, 1e-9, 1.5 / w as f64, 0.5, 1.0 - 1.5 / w as f64, 1.0 - 1e-9];
            let mut interior = 0;
            for k in 0..20_000 {
                let (u, v) = if k < 36 { (edge[k % 6], edge[k / 6]) } else { (rng.next_f64(), rng.next_f64()) };
                let (x0, y0, wx, wy) = latlong_taps(w, h, u, v);
                let want = sample_latlong_wrapped(&data, w, h, x0, y0, &wx, &wy);
                assert_eq!(sample_latlong_uv(&data, w, h, u, v).map(f32::to_bits), want.map(f32::to_bits), "{w}×{h} at ({u}, {v})");
                interior += (x0 >= 1 && x0 + 2 < w as i64 && y0 >= 1 && y0 + 2 < h as i64) as usize;
            }
            // The block is taken where it exists (else this test tests nothing).
            assert!(w < 64 || interior > 15_000, "{w}×{h}: {interior} interior samples");
        }
    }

    /// `fetch_taps` is the fetch: `Σ w·texel` over its taps is what
    /// `sample_cube_face` reads (to f32 rounding), at edges and corners
    /// too, on faces of every size; its weights sum to 1.
    #[test]
    fn fetch_taps_are_the_fetch() {
        let mut rng = crate::rng::SplitMix64(14);
        for n in [1usize, 2, 3, 8, 33] {
            let data: Vec<[f32; 3]> = (0..6 * n * n).map(|_| [rng.next_f64() as f32, rng.next_f64() as f32, rng.next_f64() as f32]).collect();
            let mut corners = 0;
            for k in 0..5000 {
                let mut d = rng.unit_vector();
                if k % 3 == 0 {
                    // Near a corner: all three coordinates close in size.
                    let s = d.x.abs();
                    d = DVec3::new(d.x, s.copysign(d.y) * (1.0 - 1e-2 * rng.next_f64()), s.copysign(d.z) * (1.0 - 1e-2 * rng.next_f64()));
                }
                let (f, a, b) = cube_face_ab(d);
                let taps = fetch_taps(n, f, a, b);
                let sum: f32 = taps.iter().map(|t| t.1).sum();
                assert!((sum - 1.0).abs() < 1e-6, "n {n} d {d}: weights sum to {sum}");
                let want = sample_cube_face(&data, n, f, a, b);
                for c in 0..3 {
                    let got: f32 = taps.iter().map(|&(k, w)| w * data[k][c]).sum();
                    assert!((got - want[c]).abs() < 1e-5, "n {n} d {d}: {got} vs {}", want[c]);
                }
                corners += taps.iter().any(|t| t.1 == 0.0) as usize;
            }
            assert!(corners > 0 || n > 8, "n {n}: no corner fetch tested");
        }
    }

    /// Padded levels fetch what `sample_cube_face` fetches, bit for bit, on
    /// faces of every size, at edges, corners and exactly on texel centres.
    #[test]
    fn padded_levels_are_the_seamless_rule() {
        let mut rng = crate::rng::SplitMix64(12);
        let size: usize = 16;
        let levels: Vec<Vec<[f32; 3]>> =
            (0..6).map(|k| (0..6 * (size >> k).max(1).pow(2)).map(|_| [rng.next_f64() as f32, rng.next_f64() as f32, rng.next_f64() as f32]).collect()).collect();
        let padded = PaddedLevels::new(&levels, size);
        let mut dirs: Vec<DVec3> = (0..20_000).map(|_| rng.unit_vector()).collect();
        dirs.extend([DVec3::X, DVec3::NEG_Y, DVec3::new(1.0, 1.0, 1.0), DVec3::new(-1.0, 1.0, -1.0), DVec3::new(1.0, 1.0, 0.2), DVec3::new(0.3, -1.0, -1.0)]);
        for (k, level) in levels.iter().enumerate() {
            let n = (size >> k).max(1);
            for &d in &dirs {
                let (f, a, b) = cube_face_ab(d);
                let want = sample_cube_face(level, n, f, a, b);
                assert_eq!(padded.sample_face(k, f, a, b).map(f32::to_bits), want.map(f32::to_bits), "level {k} d {d}");
            }
        }
    }

    /// The interior shortcut of `sample_cube_face` reads the texels the
    /// seamless edge rule (`cube_texel`) gives, bit for bit, on faces of
    /// every size and at directions near edges and corners.
    #[test]
    fn interior_shortcut_is_the_seamless_rule() {
        let mut rng = crate::rng::SplitMix64(11);
        for n in [1usize, 2, 3, 8, 64] {
            let data: Vec<[f32; 3]> = (0..6 * n * n).map(|_| [rng.next_f64() as f32, rng.next_f64() as f32, rng.next_f64() as f32]).collect();
            for k in 0..4000 {
                let mut d = rng.unit_vector();
                if k % 4 == 0 {
                    // Near an edge: one coordinate close to another.
                    d.y = d.x.abs().copysign(d.y) * (1.0 - 1e-3 * rng.next_f64());
                }
                let (f, a, b) = cube_face_ab(d);
                let u = (a + 1.0) * 0.5 * n as f64 - 0.5;
                let v = (b + 1.0) * 0.5 * n as f64 - 0.5;
                let (i0, j0) = (u.floor() as i64, v.floor() as i64);
                let (fu, fv) = ((u - u.floor()) as f32, (v - v.floor()) as f32);
                let mut t = [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(di, dj)| cube_texel(&data, n, f, i0 + di, j0 + dj));
                if let Some(m) = t.iter().position(Option::is_none) {
                    let mut sum = [0.0f32; 3];
                    for x in t.iter().flatten() {
                        for c in 0..3 {
                            sum[c] += x[c] / 3.0;
                        }
                    }
                    t[m] = Some(sum);
                }
                let [t00, t10, t01, t11] = t.map(Option::unwrap);
                let want: [f32; 3] = std::array::from_fn(|c| {
                    let top = t00[c] + fu * (t10[c] - t00[c]);
                    let bot = t01[c] + fu * (t11[c] - t01[c]);
                    top + fv * (bot - top)
                });
                assert_eq!(sample_cube_level(&data, n, d), want, "n {n} d {d}");
            }
        }
    }
}

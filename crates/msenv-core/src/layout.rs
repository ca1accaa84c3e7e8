//! The two storage layouts of the multi-scale map, how they are filled by the
//! filter, and how a GPU samples them — reproduced on the CPU so the CPU can
//! predict the GPU image (DESIGN §3).
//!
//! - **Volume**: N³ voxels, texture coordinate `t = 0.5 + 0.5·ρ(s)·d`,
//!   trilinear, clamp to edge. Voxel (i, j, k) (i fastest) has its centre at
//!   `p = 2·((i,j,k) + ½)/N − 1` and holds `S(p/|p|, ρ⁻¹(|p|))`.
//! - **Cube chain**: level k has faces of `max(1, F >> k)` texels and holds
//!   `S(·, s_k)`; sampled with `textureSampleLevel(d, lod(s))`, seamless
//!   bilinear within a level, linear between levels.

use crate::dir::{self, cube_face_ab, face_frame};
use crate::filter::{Evaluation, Filter};
use crate::progress::Progress;
use glam::DVec3;
use rayon::prelude::*;

/// Shininess ↔ mip level of the cube chain: a geometric schedule
/// `s_k = s_max · q^{−k}` (see `lod` for the blend between levels). With
/// `q = (s_max/s_min)^{1/(levels−1)}` the last level holds `s_min`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelMap {
    pub s_max: f64,
    /// Ratio of the shininess of consecutive levels (> 1).
    pub ratio: f64,
    pub levels: usize,
}

impl LevelMap {
    pub fn new(s_max: f64, s_min: f64, levels: usize) -> Self {
        assert!(levels >= 1 && s_max > 0.0 && s_min > 0.0 && s_min <= s_max);
        let ratio = if levels > 1 { (s_max / s_min).powf(1.0 / (levels - 1) as f64) } else { 2.0 };
        Self { s_max, ratio: ratio.max(1.0 + 1e-9), levels }
    }

    /// The default schedule for a chain of `levels` levels whose level 0 has
    /// `size`² faces: `s = 1` sits at the deepest level whose faces are still
    /// at least 4 texels wide (`σ(1) = 1 rad` is then ≥ 2.5 texels; on 2×2 or
    /// 1×1 faces bilinear filtering cannot represent even the broadest lobe),
    /// and the levels below it continue the same geometric schedule to
    /// `s < 1`. For 256² and 8 levels: s = 1 at level 6 (4² faces).
    pub fn resolution_matched(size: usize, levels: usize, s_max: f64) -> Self {
        let deepest_4 = (size.max(1).ilog2() as usize).saturating_sub(2);
        let unit_level = deepest_4.min(levels.saturating_sub(1)).max(1);
        let ratio = s_max.max(1.0 + 1e-6).powf(1.0 / unit_level as f64);
        Self { s_max, ratio, levels }
    }

    /// The level that holds s = 1 (fractional in general).
    pub fn unit_level(&self) -> f64 {
        self.s_max.ln() / self.ratio.ln()
    }

    pub fn shininess(&self, level: usize) -> f64 {
        self.s_max / self.ratio.powi(level as i32)
    }

    /// Fractional mip level for shininess s: the whole part from the
    /// geometric schedule, `k = ⌊ln(s_max/s) / ln q⌋`; within `[s_{k+1}, s_k]`
    /// the blend weight is `lobe::width_blend`, linear in `1/√s`, which
    /// equals `(√(s_k/s) − 1)/(√q − 1)` (a plain `ln s` blend overshoots the
    /// best-fit weight by up to 0.1; this one cuts p99 error by ~30 %).
    pub fn lod(&self, s: f64) -> f64 {
        let last = (self.levels - 1) as f64;
        let x = (self.s_max / s.max(1e-12)).ln() / self.ratio.ln();
        if x <= 0.0 {
            return 0.0;
        }
        if x >= last {
            return last;
        }
        let k = x.floor();
        let t = crate::lobe::width_blend(self.shininess(k as usize), self.shininess(k as usize + 1), s);
        (k + t).min(last)
    }
}

/// Shininess ↔ radius of the volume. `ρ(s) = ρ_min + (1 − ρ_min)·g(s)` with
/// `g(1) = 0`, `g(s_max) = 1`; shells inside `ρ_min` hold `s = 1`, so the
/// singular centre is never read for `s ≥ 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadiusMap {
    pub kind: RadiusKind,
    pub s_max: f64,
    pub rho_min: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RadiusKind {
    /// `g = (√s − 1)/(√s_max − 1)`: shell angular resolution ∝ lobe width,
    /// the same number of voxels per lobe σ on every shell.
    Sqrt,
    /// `g = ln s / ln s_max`: equal relative steps in s between shells.
    Log,
}

impl RadiusKind {
    pub fn name(self) -> &'static str {
        match self {
            RadiusKind::Sqrt => "sqrt",
            RadiusKind::Log => "log",
        }
    }
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "sqrt" => Some(RadiusKind::Sqrt),
            "log" => Some(RadiusKind::Log),
            _ => None,
        }
    }
}

impl RadiusMap {
    fn g(&self, s: f64) -> f64 {
        let s = s.clamp(1.0, self.s_max);
        if self.s_max <= 1.0 {
            return 1.0;
        }
        match self.kind {
            RadiusKind::Sqrt => (s.sqrt() - 1.0) / (self.s_max.sqrt() - 1.0),
            RadiusKind::Log => s.ln() / self.s_max.ln(),
        }
    }

    fn g_inv(&self, g: f64) -> f64 {
        let g = g.clamp(0.0, 1.0);
        match self.kind {
            RadiusKind::Sqrt => (1.0 + g * (self.s_max.sqrt() - 1.0)).powi(2),
            RadiusKind::Log => self.s_max.powf(g),
        }
    }

    /// Radius in [ρ_min, 1] for shininess s (clamped to [1, s_max]).
    pub fn rho(&self, s: f64) -> f64 {
        self.rho_min + (1.0 - self.rho_min) * self.g(s)
    }

    /// Shininess stored at radius ρ (clamped).
    pub fn shininess(&self, rho: f64) -> f64 {
        self.g_inv((rho - self.rho_min) / (1.0 - self.rho_min))
    }
}

/// A cube mip chain: level k holds `S(·, map.shininess(k))`.
#[derive(Clone, Debug)]
pub struct CubeChain {
    pub size: usize,
    pub map: LevelMap,
    /// Per level, `6·n²` texels (face-major, row-major), `n = max(1, size >> k)`.
    pub levels: Vec<Vec<[f32; 3]>>,
}

/// Cube levels with faces this small or smaller are evaluated at texel
/// centres whatever the requested evaluation.
pub const DIRECT_FACE: usize = 16;

impl CubeChain {
    pub fn level_size(&self, k: usize) -> usize {
        (self.size >> k).max(1)
    }

    /// Bakes every level with the filter, all cores.
    pub fn bake(filter: &Filter, size: usize, map: LevelMap, eval: Evaluation, progress: &dyn Progress) -> Self {
        let levels = (0..map.levels)
            .map(|k| {
                let n = (size >> k).max(1);
                let s = map.shininess(k);
                // Faces of 16² or fewer texels are evaluated at their centres: it
                // costs nothing there, and resampling a lat-long grid onto such
                // coarse faces is where the row kernels lose accuracy (measured
                // against texel centres on a 128² chain: median 1.3e-3 at 8²,
                // 9.2e-3 at 4², 2.8e-2 at 2²).
                let eval = if n <= DIRECT_FACE { Evaluation::TexelCentres } else { eval };
                let grid = Grid::new(filter, s, eval, 6 * n * n);
                let mut data = vec![[0.0f32; 3]; 6 * n * n];
                data.par_chunks_mut(n).enumerate().for_each(|(row, out)| {
                    let (f, j) = (row / n, row % n);
                    for (i, px) in out.iter_mut().enumerate() {
                        *px = grid.sample(filter, dir::cube_texel_dir(f, i, j, n), s);
                    }
                    progress.inc(n as u64);
                });
                data
            })
            .collect();
        Self { size, map, levels }
    }

    /// Units of work `bake` reports (texels).
    pub fn work_units(size: usize, levels: usize) -> u64 {
        (0..levels).map(|k| 6 * ((size >> k).max(1) as u64).pow(2)).sum()
    }

    /// The GPU's `textureSampleLevel(cube, d, lod(s))`.
    pub fn sample(&self, d: DVec3, s: f64) -> [f32; 3] {
        self.sample_lod(d, self.map.lod(s))
    }

    pub fn sample_lod(&self, d: DVec3, lod: f64) -> [f32; 3] {
        let lod = lod.clamp(0.0, (self.levels.len() - 1) as f64);
        let l0 = lod.floor() as usize;
        let t = (lod - l0 as f64) as f32;
        let a = sample_cube_level(&self.levels[l0], self.level_size(l0), d);
        if t == 0.0 || l0 + 1 >= self.levels.len() {
            return a;
        }
        let b = sample_cube_level(&self.levels[l0 + 1], self.level_size(l0 + 1), d);
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])]
    }

    pub fn bytes(&self) -> usize {
        self.levels.iter().map(|l| l.len() * 12).sum()
    }
}

/// Where one shininess is evaluated: directly (texel centres), or on a grid
/// that the layout's texels then sample.
enum Grid {
    Direct,
    LatLong(crate::filter::LatLongMap),
    Dome(crate::dome::Dome),
}

impl Grid {
    /// The grid for shininess s; `texels` is how many output texels will
    /// read it (a dome finer than that would cost more than it saves, so the
    /// texels are evaluated directly then).
    fn new(filter: &Filter, s: f64, eval: Evaluation, texels: usize) -> Self {
        match eval {
            Evaluation::TexelCentres => Grid::Direct,
            Evaluation::RowKernels => Grid::LatLong(filter.latlong_map(s)),
            Evaluation::Domes => {
                let spacing = crate::lobe::sigma(s) / filter.params.texels_per_sigma;
                let f = crate::dome::Dome::frequency_for(spacing);
                if 10 * f * f >= texels {
                    Grid::Direct
                } else {
                    Grid::Dome(crate::dome::Dome::new(f, |d| filter.eval(d, s)))
                }
            }
        }
    }

    /// Whether the grid holds direction d (else `sample` evaluates directly).
    fn covers(&self, d: DVec3) -> bool {
        match self {
            Grid::Direct => false,
            Grid::LatLong(m) => m.covers(d),
            Grid::Dome(_) => true,
        }
    }

    fn sample(&self, filter: &Filter, d: DVec3, s: f64) -> [f32; 3] {
        match self {
            Grid::Direct => filter.eval(d, s),
            Grid::LatLong(m) if m.covers(d) => sample_latlong(&m.image, d),
            Grid::LatLong(_) => filter.eval(d, s),
            Grid::Dome(dome) => dome.sample(d),
        }
    }
}

/// Bicubic (Catmull-Rom) sample of a lat-long image in direction d: wraps in
/// azimuth; across a pole the row beyond is the same row half a turn away.
/// Used to resample the fast path's lat-long maps into the layouts; cubic
/// rather than bilinear because the resampled field is sampled once more by
/// the GPU, and errors would add.
pub fn sample_latlong(im: &crate::image::Image, d: DVec3) -> [f32; 3] {
    let (w, h) = (im.width as i64, im.height as i64);
    let (u, v) = dir::latlong_uv(d);
    let x = u * w as f64 - 0.5;
    let y = v * h as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let (x0, y0) = (x0 as i64, y0 as i64);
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
    let (wx, wy) = (cr(fx), cr(fy));
    let texel = |xi: i64, yi: i64| {
        let (mut xi, mut yi) = (xi, yi);
        if yi < 0 {
            yi = -1 - yi;
            xi += w / 2;
        } else if yi >= h {
            yi = 2 * h - 1 - yi;
            xi += w / 2;
        }
        im.data[(yi.clamp(0, h - 1) * w + xi.rem_euclid(w)) as usize]
    };
    let mut out = [0.0f32; 3];
    for (dy, wyv) in wy.iter().enumerate() {
        let mut row = [0.0f32; 3];
        for (dx, wxv) in wx.iter().enumerate() {
            let t = texel(x0 + dx as i64 - 1, y0 + dy as i64 - 1);
            for c in 0..3 {
                row[c] += wxv * t[c];
            }
        }
        for c in 0..3 {
            out[c] += wyv * row[c];
        }
    }
    // Catmull-Rom can undershoot next to a bright source; radiance is ≥ 0.
    out.map(|v| v.max(0.0))
}

/// Texel (i, j) of face f of an n×n cube, where i or j may be one texel past
/// an edge: the texel is then found on the neighbouring face by unfolding the
/// cube about the shared edge, as seamless cube filtering does (Vulkan spec,
/// "Cube Map Edge Handling"). `None` for a corner (both out of range).
#[inline]
fn cube_texel(data: &[[f32; 3]], n: usize, f: usize, i: i64, j: i64) -> Option<[f32; 3]> {
    let inside = |k: i64| k >= 0 && k < n as i64;
    match (inside(i), inside(j)) {
        (true, true) => Some(data[(f * n + j as usize) * n + i as usize]),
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
            Some(data[(f2 * n + j2) * n + i2])
        }
    }
}

/// Seamless bilinear sample of one cube level (6·n² texels) in direction d.
/// At a face corner the missing fourth texel is the mean of the other three.
pub fn sample_cube_level(data: &[[f32; 3]], n: usize, d: DVec3) -> [f32; 3] {
    let (f, a, b) = cube_face_ab(d);
    let u = (a + 1.0) * 0.5 * n as f64 - 0.5;
    let v = (b + 1.0) * 0.5 * n as f64 - 0.5;
    let (i0, j0) = (u.floor(), v.floor());
    let (fu, fv) = ((u - i0) as f32, (v - j0) as f32);
    let (i0, j0) = (i0 as i64, j0 as i64);
    let mut t = [
        cube_texel(data, n, f, i0, j0),
        cube_texel(data, n, f, i0 + 1, j0),
        cube_texel(data, n, f, i0, j0 + 1),
        cube_texel(data, n, f, i0 + 1, j0 + 1),
    ];
    if let Some(missing) = t.iter().position(Option::is_none) {
        let mut sum = [0.0f32; 3];
        for x in t.iter().flatten() {
            for c in 0..3 {
                sum[c] += x[c] / 3.0;
            }
        }
        t[missing] = Some(sum);
    }
    let [t00, t10, t01, t11] = t.map(Option::unwrap);
    let mut out = [0.0f32; 3];
    for c in 0..3 {
        let top = t00[c] + fu * (t10[c] - t00[c]);
        let bot = t01[c] + fu * (t11[c] - t01[c]);
        out[c] = top + fv * (bot - top);
    }
    out
}

/// The paper's 3-D multi-scale map.
#[derive(Clone, Debug)]
pub struct Volume {
    pub size: usize,
    pub map: RadiusMap,
    /// `size³` voxels, x fastest, then y, then z.
    pub data: Vec<[f32; 3]>,
}

impl Volume {
    /// Voxels farther than this from the centre (in [-1,1] units) are never
    /// read by a trilinear fetch at radius ≤ 1; they are left at 0.
    pub fn reach_of(size: usize) -> f64 {
        1.0 + 2.0 * 3f64.sqrt() / size as f64
    }

    pub fn bake(filter: &Filter, size: usize, map: RadiusMap, eval: Evaluation, progress: &dyn Progress) -> Self {
        let n = size;
        let reach = Self::reach_of(n);
        let mut data = vec![[0.0f32; 3]; n * n * n];
        let c = |i: usize| 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
        // Rows and domes: grids at shells log-spaced in s, one per two voxels
        // of radius, blended like cube levels (linear in 1/√s).
        let shells: Vec<(f64, Grid)> = if eval == Evaluation::TexelCentres {
            vec![]
        } else {
            let count = (n / 4).max(2) + 1;
            let texels = (n * n * n / count).max(1);
            (0..count)
                .map(|k| {
                    let s = map.s_max.powf(k as f64 / (count - 1) as f64);
                    (s, Grid::new(filter, s, eval, texels))
                })
                .collect()
        };
        let from_shells = |d: DVec3, s: f64| -> [f32; 3] {
            let count = shells.len();
            let x = s.max(1.0).ln() / map.s_max.ln() * (count - 1) as f64;
            let k = (x.floor() as usize).min(count - 2);
            let (s0, s1) = (shells[k].0, shells[k + 1].0);
            if !(shells[k].1.covers(d) && shells[k + 1].1.covers(d)) {
                // Off the grid (a polar cap): one direct evaluation at the
                // voxel's own s beats two at the shells'.
                return filter.eval(d, s);
            }
            let t = crate::lobe::width_blend(s0, s1, s) as f32;
            let (a, b) = (shells[k].1.sample(filter, d, s0), shells[k + 1].1.sample(filter, d, s1));
            [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])]
        };
        data.par_chunks_mut(n).enumerate().for_each(|(row, out)| {
            let (j, k) = (row % n, row / n);
            for (i, px) in out.iter_mut().enumerate() {
                let p = DVec3::new(c(i), c(j), c(k));
                let r = p.length();
                if r <= reach {
                    let d = if r > 1e-12 { p / r } else { DVec3::Y };
                    let s = map.shininess(r);
                    *px = if shells.is_empty() { filter.eval(d, s) } else { from_shells(d, s) };
                }
            }
            progress.inc(n as u64);
        });
        Self { size, map, data }
    }

    pub fn work_units(size: usize) -> u64 {
        (size as u64).pow(3)
    }

    /// The GPU's `textureSampleLevel(volume, 0.5 + 0.5·ρ(s)·d, 0)`.
    pub fn sample(&self, d: DVec3, s: f64) -> [f32; 3] {
        let rho = self.map.rho(s);
        let t = DVec3::splat(0.5) + 0.5 * rho * d.normalize();
        self.sample_texcoord(t)
    }

    /// Trilinear fetch at texture coordinate t ∈ [0,1]³, clamp to edge.
    pub fn sample_texcoord(&self, t: DVec3) -> [f32; 3] {
        let n = self.size;
        let axis = |x: f64| {
            let u = x * n as f64 - 0.5;
            let i0 = u.floor();
            let f = (u - i0) as f32;
            let i0 = i0 as i64;
            let cl = |i: i64| i.clamp(0, n as i64 - 1) as usize;
            (cl(i0), cl(i0 + 1), f)
        };
        let (x0, x1, fx) = axis(t.x);
        let (y0, y1, fy) = axis(t.y);
        let (z0, z1, fz) = axis(t.z);
        let at = |x: usize, y: usize, z: usize| self.data[(z * n + y) * n + x];
        let lerp = |a: [f32; 3], b: [f32; 3], t: f32| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])];
        let c00 = lerp(at(x0, y0, z0), at(x1, y0, z0), fx);
        let c10 = lerp(at(x0, y1, z0), at(x1, y1, z0), fx);
        let c01 = lerp(at(x0, y0, z1), at(x1, y0, z1), fx);
        let c11 = lerp(at(x0, y1, z1), at(x1, y1, z1), fx);
        lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
    }

    pub fn bytes(&self) -> usize {
        self.data.len() * 12
    }
}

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

use crate::dir;
use crate::sample::{sample_cube_face, sample_latlong_at, sample_latlong_mix, LatLongTaps, PaddedLevels};
use crate::filter::{Evaluation, Filter};
use crate::progress::Progress;
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;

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
        self.lod_with(self.ratio.ln(), s, |k| 1.0 / self.shininess(k).sqrt())
    }

    /// `lod(s)` given `ln q` and level k's `1/√s_k` (`LodTable` holds them).
    #[inline(always)]
    fn lod_with(&self, ln_ratio: f64, s: f64, width: impl Fn(usize) -> f64) -> f64 {
        let last = (self.levels - 1) as f64;
        let x = (self.s_max / s.max(1e-12)).ln() / ln_ratio;
        if x <= 0.0 {
            return 0.0;
        }
        if x >= last {
            return last;
        }
        let k = crate::sample::floor(x);
        let t = crate::lobe::width_blend_widths(width(k as usize), width(k as usize + 1), s);
        (k + t).min(last)
    }

    /// `lod` for many queries: the schedule's constants computed once.
    pub fn table(&self) -> LodTable {
        LodTable { map: *self, ln_ratio: self.ratio.ln(), widths: (0..=self.levels).map(|k| 1.0 / self.shininess(k).sqrt()).collect() }
    }
}

/// A `LevelMap`'s `lod` with `ln q` and every level's `1/√s_k` computed once:
/// the same numbers, bit for bit, for a fraction of the cost per query
/// (two logarithms, two powers and two square roots fewer).
pub struct LodTable {
    map: LevelMap,
    ln_ratio: f64,
    widths: Vec<f64>,
}

impl LodTable {
    #[inline]
    pub fn lod(&self, s: f64) -> f64 {
        self.map.lod_with(self.ln_ratio, s, |k| self.widths[k])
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
    /// Code the GPU shaders switch on (`RADIUS_*` in msenv-gpu's prelude).
    pub const fn code(self) -> u32 {
        match self {
            RadiusKind::Sqrt => 0,
            RadiusKind::Log => 1,
        }
    }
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
    /// The denominator of `g`: `√s_max − 1` or `ln s_max`.
    fn g_denominator(&self) -> f64 {
        match self.kind {
            RadiusKind::Sqrt => self.s_max.sqrt() - 1.0,
            RadiusKind::Log => self.s_max.ln(),
        }
    }

    #[inline(always)]
    fn g_with(&self, denominator: f64, s: f64) -> f64 {
        let s = s.clamp(1.0, self.s_max);
        if self.s_max <= 1.0 {
            return 1.0;
        }
        match self.kind {
            RadiusKind::Sqrt => (s.sqrt() - 1.0) / denominator,
            RadiusKind::Log => s.ln() / denominator,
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
        self.rho_with(self.g_denominator(), s)
    }

    #[inline(always)]
    fn rho_with(&self, denominator: f64, s: f64) -> f64 {
        self.rho_min + (1.0 - self.rho_min) * self.g_with(denominator, s)
    }

    /// Shininess stored at radius ρ (clamped).
    pub fn shininess(&self, rho: f64) -> f64 {
        self.g_inv((rho - self.rho_min) / (1.0 - self.rho_min))
    }
}

/// A multi-scale map of either layout: what a bake makes, a KTX2 file holds
/// and a renderer samples.
#[derive(Clone, Debug)]
pub enum Map {
    Volume(Volume),
    Cube(CubeChain),
}

impl Map {
    /// "volume" or "cube" (the name files and options use).
    pub fn name(&self) -> &'static str {
        match self {
            Map::Volume(_) => "volume",
            Map::Cube(_) => "cube",
        }
    }

    /// The sharpest shininess stored.
    pub fn s_max(&self) -> f64 {
        match self {
            Map::Volume(v) => v.map.s_max,
            Map::Cube(c) => c.map.s_max,
        }
    }

    /// What a GPU reads for direction d at shininess s (`Volume::sample`,
    /// `CubeChain::sample`).
    pub fn sample(&self, d: DVec3, s: f64) -> [f32; 3] {
        match self {
            Map::Volume(v) => v.sample(d, s),
            Map::Cube(c) => c.sample(d, s),
        }
    }

    /// `out[i] = self.sample(query(i))` for every `i < out.len()`: the same
    /// numbers, bit for bit, with the map's constants (`LodTable`, the
    /// radius function's denominator) found once rather than per query.
    pub fn sample_many(&self, query: impl Fn(usize) -> (DVec3, f64), out: &mut [[f32; 3]]) {
        // The cube in blocks: every query's lod and face first (independent
        // queries, so their divisions, roots and logarithms overlap in the
        // pipeline), then the fetches: 25–30 % faster than one query at a
        // time (the volume, with less arithmetic per query, gained nothing).
        const BLOCK: usize = 32;
        match self {
            Map::Volume(v) => {
                let den = v.map.g_denominator();
                for (i, o) in out.iter_mut().enumerate() {
                    let (d, s) = query(i);
                    *o = v.sample_texcoord(Volume::texcoord(v.map.rho_with(den, s), d));
                }
            }
            Map::Cube(c) => {
                let table = c.map.table();
                for (b, block) in out.chunks_mut(BLOCK).enumerate() {
                    let mut at = [(0.0, (0, 0.0, 0.0)); BLOCK];
                    for (k, a) in at.iter_mut().enumerate().take(block.len()) {
                        let (d, s) = query(b * BLOCK + k);
                        *a = (table.lod(s), dir::cube_face_ab(d));
                    }
                    for (o, &(lod, face)) in block.iter_mut().zip(&at) {
                        *o = sample_chain_face(&c.levels, c.size, face, lod);
                    }
                }
            }
        }
    }

    /// Bytes of the f32 texels.
    pub fn bytes(&self) -> usize {
        match self {
            Map::Volume(v) => v.bytes(),
            Map::Cube(c) => c.bytes(),
        }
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

/// Faces this small or smaller are evaluated at texel centres whatever the
/// requested evaluation (`CubeChain::centre_values`). A level the chain
/// stores fitted (`cube_fit`) is evaluated at its field's size, so this
/// applies to the fields of levels up to 8²; the fields of the 16² and 32²
/// levels (32², 64²) come from the lat-long grid. Rows for the 8² level's
/// field were measured worse on all seven shared panoramas
/// (docs/PERFORMANCE.md, "Coarse cube levels fitted to the fetch").
pub const DIRECT_FACE: usize = 16;

impl CubeChain {
    pub fn level_size(&self, k: usize) -> usize {
        (self.size >> k).max(1)
    }

    /// Bakes every level with the filter, all cores, one level after
    /// another (each is parallel within). Levels side by side filtered the
    /// 256² × 8 chain of courtyard 13–20 % faster (each coarse level's fit
    /// is serial), but raised a 1024×512 bake's peak memory from 3.9 to
    /// 5.2 × (input + output), over its bound of 4; only the fitted levels
    /// side by side, to 4.3 ×, for no gain measurable on a busy host
    /// (docs/PERFORMANCE.md, "Coarse cube levels fitted to the fetch").
    pub fn bake(filter: &Filter, size: usize, map: LevelMap, eval: Evaluation, progress: &dyn Progress) -> Self {
        if eval == Evaluation::Harmonics {
            // Analysed once, to the highest degree a level reads.
            // (A fitted level is baked at its field's size.)
            let baked = |k: usize| crate::cube_fit::field_size((size >> k).max(1)).unwrap_or((size >> k).max(1));
            if let Some(degree) = filter.harmonics_degree((0..map.levels).filter(|&k| baked(k) > DIRECT_FACE).map(|k| map.shininess(k))) {
                filter.harmonics(degree);
            }
        }
        let levels = (0..map.levels).map(|k| Self::bake_level(filter, (size >> k).max(1), map.shininess(k), eval, progress)).collect();
        Self { size, map, levels }
    }

    /// One `n`² level at shininess s as the chain stores it: faces up to
    /// `cube_fit::FIT_FACE` fitted to the fetch (`cube_fit`) from the level
    /// baked at `cube_fit::field_size(n)`, larger ones the point values.
    pub fn bake_level(filter: &Filter, n: usize, s: f64, eval: Evaluation, progress: &dyn Progress) -> Vec<[f32; 3]> {
        crate::cube_fit::stored_level(n, progress, |m, p| Self::centre_values(filter, m, s, eval, p))
    }

    /// One `n`² level at shininess s, its texels the filter at their centres
    /// (through a lat-long grid as `eval` asks, for faces over `DIRECT_FACE`).
    pub fn centre_values(filter: &Filter, n: usize, s: f64, eval: Evaluation, progress: &dyn Progress) -> Vec<[f32; 3]> {
        // Faces of 16² or fewer texels are evaluated at their centres: it
        // costs nothing there, and resampling a lat-long grid onto such
        // coarse faces is where the row kernels lose accuracy (measured
        // against texel centres on a 128² chain: median 1.3e-3 at 8²,
        // 9.2e-3 at 4², 2.8e-2 at 2²).
        let eval = if n <= DIRECT_FACE { Evaluation::TexelCentres } else { eval };
        let grid = Grid::new(filter, s, eval, 6 * n * n);
        let uv = matches!(grid, Grid::LatLong(_)).then(|| dir::CubeUv::new(n));
        let mut data = vec![[0.0f32; 3]; 6 * n * n];
        data.par_chunks_mut(n).enumerate().for_each(|(row, out)| {
            let (f, j) = (row / n, row % n);
            for (i, px) in out.iter_mut().enumerate() {
                *px = match (&grid, &uv) {
                    (Grid::LatLong(m), Some(uv)) => {
                        let (u, v) = uv.uv(f, i, j);
                        sample_latlong_at(&m.image, u, v)
                    }
                    _ => {
                        let d = dir::cube_texel_dir(f, i, j, n);
                        grid.sample_at(filter, d, dir::latlong_uv(d), s)
                    }
                };
            }
            progress.inc(n as u64);
        });
        data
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
        sample_chain_lod(&self.levels, self.size, d, lod)
    }

    /// A sampler for many queries (`CubeSampler`).
    pub fn sampler(&self) -> CubeSampler {
        CubeSampler { padded: PaddedLevels::new(&self.levels, self.size), table: self.map.table() }
    }

    pub fn bytes(&self) -> usize {
        self.levels.iter().map(|l| l.len() * 12).sum()
    }
}

/// A GPU's `textureSampleLevel(cube, d, lod)` on a mip chain whose level k
/// has `max(1, size >> k)`² faces: seamless bilinear within a level, linear
/// between levels, lod clamped to the chain (Phong's `CubeChain` and the
/// microfacet `ibl::IblChain` both read through it).
pub fn sample_chain_lod(levels: &[Vec<[f32; 3]>], size: usize, d: DVec3, lod: f64) -> [f32; 3] {
    sample_chain_face(levels, size, dir::cube_face_ab(d), lod)
}

/// `sample_chain_lod` at d's face coordinates `cube_face_ab(d)`.
#[inline]
fn sample_chain_face(levels: &[Vec<[f32; 3]>], size: usize, (f, fa, fb): (usize, f64, f64), lod: f64) -> [f32; 3] {
    let n = |k: usize| (size >> k).max(1);
    blend_levels(levels.len(), lod, |k| sample_cube_face(&levels[k], n(k), f, fa, fb))
}

/// A fetch at `lod` from the two levels around it, `fetch(k)` reading level
/// k: lod clamped to the chain, linear between levels.
#[inline(always)]
fn blend_levels(levels: usize, lod: f64, fetch: impl Fn(usize) -> [f32; 3]) -> [f32; 3] {
    let lod = lod.clamp(0.0, (levels - 1) as f64);
    let l0 = crate::sample::floor(lod) as usize;
    let t = (lod - l0 as f64) as f32;
    let a = fetch(l0);
    if t == 0.0 || l0 + 1 >= levels {
        return a;
    }
    let b = fetch(l0 + 1);
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])]
}

/// A cube chain ready for many fetches (`CubeChain::sampler`): its levels
/// padded (`sample::PaddedLevels`, so no fetch crosses a face edge) and its
/// lod table. `sample_many` gives `CubeChain::sample`'s numbers bit for bit;
/// building it costs one pass over the texels, and it is a copy: about
/// 1.02× the chain's texels at 256² (the borders), beside the chain itself.
pub struct CubeSampler {
    padded: PaddedLevels,
    table: LodTable,
}

impl CubeSampler {
    /// `out[i] = chain.sample(query(i))`, in blocks as `Map::sample_many`.
    /// The block loop is written out here as there: folded into one generic
    /// function taking the fetch as a closure, this path measured 115–123 ms
    /// for 10⁶ queries against 87 (`benches/sample.rs`).
    pub fn sample_many(&self, query: impl Fn(usize) -> (DVec3, f64), out: &mut [[f32; 3]]) {
        const BLOCK: usize = 32;
        for (b, block) in out.chunks_mut(BLOCK).enumerate() {
            let mut at = [(0.0, (0, 0.0, 0.0)); BLOCK];
            for (k, a) in at.iter_mut().enumerate().take(block.len()) {
                let (d, s) = query(b * BLOCK + k);
                *a = (self.table.lod(s), dir::cube_face_ab(d));
            }
            for (o, &(lod, (f, fa, fb))) in block.iter_mut().zip(&at) {
                *o = blend_levels(self.padded.len(), lod, |k| self.padded.sample_face(k, f, fa, fb));
            }
        }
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
            // A lobe too sharp for the series: its row kernel.
            Evaluation::Harmonics => Grid::LatLong(filter.harmonics_map(s).unwrap_or_else(|| filter.latlong_map(s))),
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

    /// Whether this is a grid (else `sample` evaluates directly).
    fn is_grid(&self) -> bool {
        match self {
            Grid::Direct => false,
            Grid::LatLong(_) | Grid::Dome(_) => true,
        }
    }

    /// `S(d, s)` from this grid; `uv` is d's lat-long texture coordinates
    /// (`dir::latlong_uv`), which a caller reading several grids computes once.
    fn sample_at(&self, filter: &Filter, d: DVec3, uv: (f64, f64), s: f64) -> [f32; 3] {
        match self {
            Grid::Direct => filter.eval(d, s),
            Grid::LatLong(m) => sample_latlong_at(&m.image, uv.0, uv.1),
            Grid::Dome(dome) => dome.sample(d),
        }
    }
}

/// Which shells a voxel of shininess `s` reads, with what weights
/// (`shell_weights`): the four around s (three or two where there are no
/// more), the one s lies between and its neighbours. 20 bytes, kept per
/// voxel radius (one per m ≤ 3(n−1)²: 48 k at n = 128, under 1 MB): the
/// fill looks one up per voxel, and a 56-byte entry with the shells' runs
/// and s missed the cache (a tenth of the fill's samples on that load).
#[derive(Clone, Copy)]
struct ShellMix {
    /// The first shell read; `u32::MAX` for a voxel past the reach.
    first: u32,
    weights: [f32; 4],
}

impl ShellMix {
    const OUTSIDE: ShellMix = ShellMix { first: u32::MAX, weights: [0.0; 4] };

    fn new(shells: &[(f64, Grid)], widths: &[f64], map: RadiusMap, s: f64) -> Self {
        let count = shells.len();
        if count == 0 {
            return ShellMix { first: 0, weights: [0.0; 4] };
        }
        let x = s.max(1.0).ln() / map.s_max.ln() * (count - 1) as f64;
        let k = (x.floor() as usize).min(count - 2);
        let first = k.saturating_sub(1).min(count.saturating_sub(4));
        let last = (first + 4).min(count);
        let weights = shell_weights(&widths[first..last], 1.0 / s.max(1e-12).sqrt()).map(|w| w as f32);
        ShellMix { first: first as u32, weights }
    }
}

/// How the shells from `first` on are read (the same for every radius
/// that starts there): `len` of them; `direct` where one is no grid (a dome
/// finer than the voxels), where one direct evaluation at the voxel's own
/// s beats several at the shells'; else as runs `runs[r].0 .. runs[r].1`
/// (from `first`): neighbouring lat-long grids of one size together (most;
/// they share the taps and are summed tap by tap), any other grid alone.
struct ShellReads {
    len: usize,
    direct: bool,
    runs: [(u8, u8); 4],
    run_count: u8,
}

impl ShellReads {
    fn new(shells: &[(f64, Grid)], first: usize) -> Self {
        let last = (first + 4).min(shells.len());
        let mine = &shells[first.min(last)..last];
        let direct = mine.is_empty() || !mine.iter().all(|(_, g)| g.is_grid());
        let size = |g: &Grid| match g {
            Grid::LatLong(m) => Some((m.image.width, m.image.height)),
            _ => None,
        };
        let (mut runs, mut run_count, mut i) = ([(0u8, 0u8); 4], 0, 0);
        while i < mine.len() {
            let mut j = i + 1;
            if let Some(here) = size(&mine[i].1) {
                while j < mine.len() && size(&mine[j].1) == Some(here) {
                    j += 1;
                }
            }
            runs[run_count] = (i as u8, j as u8);
            run_count += 1;
            i = j;
        }
        ShellReads { len: mine.len(), direct, runs, run_count: run_count as u8 }
    }
}

/// `dir::latlong_uv` of the direction of every voxel centre of an n³
/// volume, `(2i+1−n, 2j+1−n, 2k+1−n)`, from one octant's numbers: with
/// t = atan2(|x|, |z|)/2π and v₀ = acos(|y|/|d|)/π, φ = atan2(x, −z) gives
/// u = ½ + t or ½ − t (x ≥ 0 or not) where z < 0, and 1 − t or t where
/// z ≥ 0 (−z = −0 is negative to atan2, so z = 0 is in this case); θ gives
/// v = v₀ or 1 − v₀ (y ≥ 0 or not). The centre of an odd-sized volume has
/// the direction +y (`Volume::bake`). An eighth of the voxels' acos and
/// atan2 (a tenth of the fill when each voxel took its own); within 1e-12
/// of `latlong_uv`'s (tested).
struct OctantUv {
    n: usize,
    half: usize,
    /// t at `qz · half + qx`, q = |o|/2 for a voxel's odd-or-even o.
    t: Vec<f64>,
    /// v₀ at `(qz · half + qy) · half + qx`.
    v: Vec<f64>,
}

impl OctantUv {
    fn new(n: usize) -> Self {
        let half = n.div_ceil(2);
        // |o| of the q-th voxel from the centre: 2q + 1 (n even) or 2q (odd).
        let abs = |q: usize| (2 * q + (n + 1) % 2) as f64;
        let t = (0..half * half).map(|x| abs(x % half).atan2(abs(x / half)) / (2.0 * PI)).collect();
        let v = (0..half * half * half)
            .into_par_iter()
            .map(|x| {
                let (a, b, c) = (abs(x % half), abs(x / half % half), abs(x / (half * half)));
                let r = (a * a + b * b + c * c).sqrt();
                if r > 0.0 { (b / r).min(1.0).acos() / PI } else { 0.0 }
            })
            .collect();
        Self { n, half, t, v }
    }

    #[inline]
    fn uv(&self, i: usize, j: usize, k: usize) -> (f64, f64) {
        let o = |i: usize| 2 * i as i64 + 1 - self.n as i64;
        let (a, b, c) = (o(i), o(j), o(k));
        let q = |o: i64| o.unsigned_abs() as usize / 2;
        let (qa, qb, qc) = (q(a), q(b), q(c));
        let t = self.t[qc * self.half + qa];
        let v0 = self.v[(qc * self.half + qb) * self.half + qa];
        let u = match (c < 0, a >= 0) {
            (true, true) => 0.5 + t,
            (true, false) => 0.5 - t,
            (false, true) => 1.0 - t,
            (false, false) => t,
        };
        (u, if b >= 0 { v0 } else { 1.0 - v0 })
    }
}

/// The weights of the shells at lobe widths `widths` (`1/√s`, two to four
/// of them) that interpolate a function of the width at `width` by the
/// polynomial through them (Lagrange: cubic for four). `S(d, s)` is a smooth
/// function of the width between shells a factor 1.24 apart in s, except
/// where a lobe's tail sweeps over a small bright source; there a linear
/// blend of the two nearest shells errs by the curvature, which the cubic
/// takes out (measured, docs/PERFORMANCE.md: 128³ volume by rows on studio
/// p99 10.4 → 5.8 %). The weights sum to 1, so a constant stays constant.
///
/// `width` is clamped to the shells' range (no extrapolation); shells of one
/// width (a volume with `s_max` = 1) give the first all the weight.
fn shell_weights(widths: &[f64], width: f64) -> [f64; 4] {
    debug_assert!((1..=4).contains(&widths.len()));
    let (lo, hi) = widths.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &w| (lo.min(w), hi.max(w)));
    let mut weights = [0.0; 4];
    if hi <= lo || hi.is_nan() || lo.is_nan() {
        weights[0] = 1.0;
        return weights;
    }
    let width = width.clamp(lo, hi);
    for (a, out) in weights.iter_mut().enumerate().take(widths.len()) {
        let mut l = 1.0;
        for (b, &wb) in widths.iter().enumerate() {
            if b != a {
                l *= (width - wb) / (widths[a] - wb);
            }
        }
        *out = l;
    }
    weights
}

/// The volume's sharpening for its trilinear fetch
/// (`Volume::sharpen_for_trilinear`) of voxels evaluated at their centres
/// from power centroids (`Evaluation::TexelCentres`, on the CPU and the
/// GPU): measured on the seven shared panoramas, between 1/12 (a
/// well-resolved field's) and 0.04.
pub const SHARPEN: f32 = 0.05;

/// The same for voxels from exact shells (`Evaluation::Harmonics`): the
/// centroids' own error no longer offsets part of the fetch's, and 1/16
/// measured best (p99 on studio and colorful_studio_2k at 0, 0.04, 1/16,
/// 0.0725 and 1/12, then all seven shared panoramas at 1/16;
/// docs/PERFORMANCE.md, "The volume by spherical harmonics").
pub const SHARPEN_EXACT: f32 = 0.0625;

/// The sharpening a volume evaluated by `eval` gets.
pub fn sharpening(eval: Evaluation) -> f32 {
    match eval {
        Evaluation::Harmonics => SHARPEN_EXACT,
        _ => SHARPEN,
    }
}

/// The volume's fill goes by blocks of `FILL_SLAB` slices in z and
/// `FILL_TILE`² voxels in x and y (`Volume::bake`).
const FILL_SLAB: usize = 8;
const FILL_TILE: usize = 16;
/// `Volume::sharpen_for_trilinear` goes by slabs of this many slices in z
/// (each keeps copies of the slices beside it: 3 MB at 128³).
const SHARPEN_SLAB: usize = 16;

/// What `Volume::bake` fills the voxels from: the shells and, per voxel
/// radius, which of them it reads with what weights.
struct Fill<'a> {
    filter: &'a Filter,
    n: usize,
    map: RadiusMap,
    shells: &'a [(f64, Grid)],
    /// Per m = Σ (2i+1−n)² (the voxel's radius √m/n).
    mixes: &'a [ShellMix],
    /// Per first shell.
    reads: Vec<ShellReads>,
    uvs: OctantUv,
}

impl Fill<'_> {
    /// A voxel's direction, for what is evaluated directly or read from a
    /// dome; the lat-long grids need only its (u, v).
    #[inline(always)]
    fn voxel_dir(&self, i: usize, j: usize, k: usize, m: usize) -> DVec3 {
        let o = |i: usize| (2 * i as i64 + 1 - self.n as i64) as f64;
        if m > 0 { DVec3::new(o(i), o(j), o(k)) / (m as f64).sqrt() } else { DVec3::Y }
    }

    /// `S(d, s)` at the voxel's own shininess, directly (texel centres, or
    /// a shell that is no grid).
    fn direct(&self, (i, j, k): (usize, usize, usize), m: usize) -> [f32; 3] {
        let s = self.map.shininess((m as f64).sqrt() / self.n as f64);
        self.filter.eval(self.voxel_dir(i, j, k, m), s)
    }

    #[inline(always)]
    fn sample_shells(&self, (i, j, k): (usize, usize, usize), m: usize, mix: &ShellMix) -> [f32; 3] {
        let first = mix.first as usize;
        let reads = &self.reads[first];
        if reads.direct {
            return self.direct((i, j, k), m);
        }
        let (u, v) = self.uvs.uv(i, j, k);
        let mine = &self.shells[first..first + reads.len];
        let mut acc = [0.0f32; 3];
        for &(start, end) in &reads.runs[..reads.run_count as usize] {
            let (start, end) = (start as usize, end as usize);
            let p = match &mine[start].1 {
                Grid::LatLong(lead) => {
                    let mut grids: [&[[f32; 3]]; 4] = [&[]; 4];
                    for (g, (_, shell)) in grids.iter_mut().zip(&mine[start..end]) {
                        if let Grid::LatLong(m) = shell {
                            *g = &m.image.data;
                        }
                    }
                    let taps = LatLongTaps::new(lead.image.width, lead.image.height, u, v);
                    sample_latlong_mix(&grids[..end - start], &mix.weights[start..end], &taps)
                }
                grid => grid.sample_at(self.filter, self.voxel_dir(i, j, k, m), (u, v), mine[start].0).map(|p| mix.weights[start] * p),
            };
            for (a, p) in acc.iter_mut().zip(p) {
                *a += p;
            }
        }
        acc.map(|a| a.max(0.0))
    }

    /// Slab `slab` (slices `slab · FILL_SLAB …`, `out`), tile by tile of
    /// FILL_TILE² voxels: a block sees a small patch of the few shells
    /// around its radius, which stays in cache from voxel to voxel, where a
    /// row through the volume crosses every shell and a slice touches
    /// megabytes of them (the grids' loads were most of the fill, row by
    /// row). Voxels past the reach are left as they are (zero).
    fn slab(&self, slab: usize, out: &mut [[f32; 3]]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { self.slab_avx2(slab, out) };
            }
        }
        self.slab_impl(slab, out)
    }

    /// `slab_impl` compiled for AVX2: the shells' taps as 8 + 4 lanes
    /// where SSE took three 4-lane vectors and shuffles (the same
    /// arithmetic, no FMA contraction, so the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn slab_avx2(&self, slab: usize, out: &mut [[f32; 3]]) {
        self.slab_impl(slab, out)
    }

    #[inline(always)]
    fn slab_impl(&self, slab: usize, out: &mut [[f32; 3]]) {
        let n = self.n;
        let o = |i: usize| 2 * i as i64 + 1 - n as i64;
        let depth = out.len() / (n * n);
        for ty in (0..n).step_by(FILL_TILE) {
            for tx in (0..n).step_by(FILL_TILE) {
                for dk in 0..depth {
                    let k = slab * FILL_SLAB + dk;
                    let c = o(k);
                    for j in ty..(ty + FILL_TILE).min(n) {
                        let b = o(j);
                        let row = &mut out[(dk * n + j) * n..][..n];
                        for (i, px) in row.iter_mut().enumerate().skip(tx).take(FILL_TILE) {
                            let a = o(i);
                            let m = (a * a + b * b + c * c) as usize;
                            let mix = &self.mixes[m];
                            if mix.first != u32::MAX {
                                *px = if self.shells.is_empty() { self.direct((i, j, k), m) } else { self.sample_shells((i, j, k), m, mix) };
                            }
                        }
                    }
                }
            }
        }
    }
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

    /// How far out a bake evaluates `S`: [`Volume::reach_of`] and one voxel
    /// more, the neighbours [`Volume::sharpen_for_trilinear`] reads (the
    /// GPU bake evaluates as far).
    pub fn field_reach(size: usize) -> f64 {
        Self::reach_of(size) + 2.0 / size as f64
    }

    /// Turns voxel values of `S` at the voxel centres into values for the
    /// trilinear fetch that reads them: `v = max(0, S − a·ΔS)`, Δ the 7-point
    /// discrete Laplacian in voxels, a = `amount` ([`sharpening`]); voxels past
    /// `reach_of` are set to 0 (no fetch at radius ≤ 1 reads them).
    ///
    /// Linear interpolation between two samples of a smooth S overshoots it
    /// by `t(1 − t)·h²S''/2` inside the cell: where S is convex (the dark
    /// side of a lobe's tail sweeping past a light, the common worst case)
    /// the fetch is high by up to `h²S''/8`, and it never is low. Taking
    /// `a·h²S''` off the samples centres that error on zero: `a = 1/12`
    /// zeroes its mean over a cell for a well-resolved S (the error then
    /// runs from `−h²S''/12` at the samples to `+h²S''/24` mid-cell, 2.4×
    /// lower in RMS). The sharp outer shells are not well resolved (2
    /// voxels per σ at s = 1024), where 1/12 overshoots; [`sharpening`] was
    /// measured (docs/PERFORMANCE.md, "Splatted levels, cubic shells, and
    /// the volume sharpened for its fetch", and "The volume by spherical
    /// harmonics"). Neighbours outside the grid are the voxel itself (the
    /// fetch's clamp to edge). A constant stays that constant.
    pub fn sharpen_for_trilinear(data: &mut [[f32; 3]], n: usize, amount: f32) {
        assert_eq!(data.len(), n * n * n, "an n³ volume");
        if n == 0 {
            return;
        }
        let reach = Self::reach_of(n);
        let c = |i: usize| 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
        let plane = n * n;
        // Slabs of SHARPEN_SLAB slices in z, in parallel, each slice by
        // slice with the unsharpened slices below and at k kept (two slices
        // of copy per slab, not the volume's); the slice above is read from
        // the slab before it is sharpened, and at the slab's top from a copy
        // of the next slab's first slice, taken before any slab starts.
        // (The last slab has none: its top slice's clamped neighbour is itself.)
        let tops: Vec<Vec<[f32; 3]>> = (0..n.div_ceil(SHARPEN_SLAB))
            .map(|b| {
                let k = (b + 1) * SHARPEN_SLAB;
                if k < n { data[k * plane..][..plane].to_vec() } else { vec![] }
            })
            .collect();
        let bottoms: Vec<Vec<[f32; 3]>> = (0..n.div_ceil(SHARPEN_SLAB))
            .map(|b| {
                let k = (b * SHARPEN_SLAB).saturating_sub(1);
                data[k * plane..][..plane].to_vec()
            })
            .collect();
        let slabs = data.par_chunks_mut(plane * SHARPEN_SLAB).zip(tops).zip(bottoms).enumerate();
        slabs.for_each(|(b, ((slab, top), mut below))| {
            let depth = slab.len() / plane;
            let mut here: Vec<[f32; 3]> = slab[..plane].to_vec();
            for dk in 0..depth {
                let k = b * SHARPEN_SLAB + dk;
                let (slice, rest) = slab[dk * plane..].split_at_mut(plane);
                let above: &[[f32; 3]] = if dk + 1 < depth { &rest[..plane] } else if k + 1 < n { &top } else { &here };
                let (lower, mid) = (&below, &here);
                let cz = c(k);
                for (j, out) in slice.chunks_mut(n).enumerate() {
                    let cy = c(j);
                    let outside = |i: usize| DVec3::new(c(i), cy, cz).length() > reach;
                    // The voxels within reach are one run of the row
                    // (|c(i)| grows away from the centre, so does the
                    // length): found from both ends.
                    let lo = (0..n).find(|&i| !outside(i)).unwrap_or(n);
                    let hi = if lo == n { n } else { (lo..n).rev().find(|&i| !outside(i)).map_or(n, |i| i + 1) };
                    out[..lo].fill([0.0; 3]);
                    out[hi..].fill([0.0; 3]);
                    fn row(p: &[[f32; 3]], j: usize, n: usize) -> &[[f32; 3]] {
                        &p[j * n..][..n]
                    }
                    let (m, l, a) = (row(mid, j, n), row(lower, j, n), row(above, j, n));
                    let (up, down) = (row(mid, j.saturating_sub(1), n), row(mid, (j + 1).min(n - 1), n));
                    for i in lo..hi {
                        let f = m[i];
                        let nb = [m[i.saturating_sub(1)], m[(i + 1).min(n - 1)], up[i], down[i], l[i], a[i]];
                        let px = &mut out[i];
                        for ch in 0..3 {
                            let lap = nb.iter().map(|v| v[ch]).sum::<f32>() - 6.0 * f[ch];
                            px[ch] = (f[ch] - amount * lap).max(0.0);
                        }
                    }
                }
                if dk + 1 < depth {
                    std::mem::swap(&mut below, &mut here);
                    here.copy_from_slice(&slab[(dk + 1) * plane..][..plane]);
                }
            }
        });
    }

    pub fn bake(filter: &Filter, size: usize, map: RadiusMap, eval: Evaluation, progress: &dyn Progress) -> Self {
        let n = size;
        let reach = Self::field_reach(n);
        let mut data = vec![[0.0f32; 3]; n * n * n];
        // Rows, harmonics and domes: grids at shells log-spaced in s, one per two voxels
        // of radius, interpolated in s by a cubic through four of them.
        let shells: Vec<(f64, Grid)> = if eval == Evaluation::TexelCentres {
            vec![]
        } else {
            let count = (n / 4).max(2) + 1;
            let texels = (n * n * n / count).max(1);
            let shell_s = |k: usize| map.s_max.powf(k as f64 / (count - 1) as f64);
            let ss: Vec<f64> = (0..count).map(shell_s).collect();
            if eval == Evaluation::Harmonics {
                // Analysed once, to the highest degree a shell reads; the
                // shells on one grid synthesised together; a lobe too sharp
                // for the series by its row kernel.
                let maps = filter.harmonics_maps(&ss);
                ss.iter().zip(maps).map(|(&s, map)| (s, Grid::LatLong(map.unwrap_or_else(|| filter.latlong_map(s))))).collect()
            } else {
                ss.iter().map(|&s| (s, Grid::new(filter, s, eval, texels))).collect()
            }
        };
        let widths: Vec<f64> = shells.iter().map(|(s, _)| 1.0 / s.sqrt()).collect();
        // A voxel's radius is √m/n for the integer m = Σ (2i+1−n)² over its
        // three coordinates: its shininess, and which shells it reads with
        // what weights, are computed once per m (not per voxel: ln, powf
        // and the Lagrange weights were a third of the fill).
        let m_max = 3 * (n - 1) * (n - 1);
        let mixes: Vec<ShellMix> = (0..=m_max)
            .into_par_iter()
            .map(|m| {
                let r = (m as f64).sqrt() / n as f64;
                if r <= reach { ShellMix::new(&shells, &widths, map, map.shininess(r)) } else { ShellMix::OUTSIDE }
            })
            .collect();
        let reads = (0..shells.len().max(1)).map(|first| ShellReads::new(&shells, first)).collect();
        let uvs = OctantUv::new(if shells.is_empty() { 0 } else { n });
        let fill = Fill { filter, n, map, shells: &shells, mixes: &mixes, reads, uvs };
        data.par_chunks_mut(n * n * FILL_SLAB).enumerate().for_each(|(slab, out)| {
            fill.slab(slab, out);
            progress.inc(out.len() as u64);
        });
        Self::sharpen_for_trilinear(&mut data, n, sharpening(eval));
        Self { size, map, data }
    }

    pub fn work_units(size: usize) -> u64 {
        (size as u64).pow(3)
    }

    /// The GPU's `textureSampleLevel(volume, 0.5 + 0.5·ρ(s)·d, 0)`.
    pub fn sample(&self, d: DVec3, s: f64) -> [f32; 3] {
        self.sample_texcoord(Self::texcoord(self.map.rho(s), d))
    }

    /// The texture coordinate `0.5 + 0.5·ρ·d/|d|` of direction d at radius ρ.
    #[inline(always)]
    fn texcoord(rho: f64, d: DVec3) -> DVec3 {
        DVec3::splat(0.5) + 0.5 * rho * d.normalize()
    }

    /// Trilinear fetch at texture coordinate t ∈ [0,1]³, clamp to edge.
    pub fn sample_texcoord(&self, t: DVec3) -> [f32; 3] {
        trilinear(&self.data, self.size, t)
    }

    pub fn bytes(&self) -> usize {
        self.data.len() * 12
    }
}

/// A GPU's trilinear fetch of an `n³` texture (x fastest) at texture
/// coordinate t ∈ [0,1]³, clamp to edge.
pub fn trilinear(data: &[[f32; 3]], n: usize, t: DVec3) -> [f32; 3] {
    let axis = |x: f64| {
        let u = x * n as f64 - 0.5;
        let i0 = crate::sample::floor(u);
        let f = (u - i0) as f32;
        let i0 = i0 as i64;
        let cl = |i: i64| i.clamp(0, n as i64 - 1) as usize;
        (cl(i0), cl(i0 + 1), f)
    };
    let (x0, x1, fx) = axis(t.x);
    let (y0, y1, fy) = axis(t.y);
    let (z0, z1, fz) = axis(t.z);
    let at = |x: usize, y: usize, z: usize| data[(z * n + y) * n + x];
    let lerp = |a: [f32; 3], b: [f32; 3], t: f32| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])];
    let c00 = lerp(at(x0, y0, z0), at(x1, y0, z0), fx);
    let c10 = lerp(at(x0, y1, z0), at(x1, y1, z0), fx);
    let c01 = lerp(at(x0, y0, z1), at(x1, y0, z1), fx);
    let c11 = lerp(at(x0, y1, z1), at(x1, y1, z1), fx);
    lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn texels(n: usize, rng: &mut SplitMix64) -> Vec<[f32; 3]> {
        (0..n).map(|_| [rng.next_f64() as f32, rng.next_f64() as f32, rng.next_f64() as f32]).collect()
    }

    /// Sharpening for the fetch keeps a constant, zeroes what no fetch
    /// reads, and takes `SHARPEN` times the discrete Laplacian off a
    /// quadratic field (Δ(i² + 2j² + 3k²) = 12 in voxels), the grid's edge
    /// read as clamped.
    #[test]
    fn sharpening_takes_the_laplacian_off_and_keeps_a_constant() {
        let n = 16;
        let reach = Volume::reach_of(n);
        let c = |i: usize| 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
        let inside = |i: usize, j: usize, k: usize| DVec3::new(c(i), c(j), c(k)).length() <= reach;
        let mut data = vec![[1.5f32, 0.25, 3.0]; n * n * n];
        Volume::sharpen_for_trilinear(&mut data, n, SHARPEN);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let v = data[(k * n + j) * n + i];
                    assert_eq!(v, if inside(i, j, k) { [1.5, 0.25, 3.0] } else { [0.0; 3] }, "({i}, {j}, {k})");
                }
            }
        }
        let q = |i: usize, j: usize, k: usize| (i * i + 2 * j * j + 3 * k * k) as f32 + 10.0;
        let mut data: Vec<[f32; 3]> = (0..n * n * n).map(|x| [q(x % n, x / n % n, x / (n * n)); 3]).collect();
        Volume::sharpen_for_trilinear(&mut data, n, SHARPEN);
        for (k, j, i) in [(8, 8, 8), (5, 9, 11), (1, 7, 8)] {
            assert!(inside(i, j, k));
            let want = q(i, j, k) - SHARPEN * 12.0;
            assert!((data[(k * n + j) * n + i][0] - want).abs() < 1e-4, "({i}, {j}, {k})");
        }
        // At i = 0 the clamped neighbour is the voxel itself: Δ along x is
        // (1 − 0) + 0 = 1 instead of 2.
        let (i, j, k) = (0, 8, 8);
        assert!(inside(i, j, k));
        assert!((data[(k * n + j) * n + i][0] - (q(i, j, k) - SHARPEN * 11.0)).abs() < 1e-4);
    }

    /// The octant table gives every voxel direction's lat-long coordinates
    /// as `dir::latlong_uv` does, seams, poles, the planes x = 0 and z = 0
    /// of odd sizes and the centre included.
    #[test]
    fn octant_uv_is_latlong_uv() {
        for n in [1, 2, 3, 4, 7, 10, 15] {
            let table = OctantUv::new(n);
            let o = |i: usize| 2 * i as i64 + 1 - n as i64;
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let (a, b, c) = (o(i), o(j), o(k));
                        let m = a * a + b * b + c * c;
                        let d = if m > 0 { DVec3::new(a as f64, b as f64, c as f64) / (m as f64).sqrt() } else { DVec3::Y };
                        let (u, v) = dir::latlong_uv(d);
                        let (tu, tv) = table.uv(i, j, k);
                        assert!((0.0..=1.0).contains(&tu) && (0.0..=1.0).contains(&tv), "n {n} ({i}, {j}, {k}): {tu} {tv}");
                        let du = (tu - u).abs();
                        assert!(du.min(1.0 - du) < 1e-12 && (tv - v).abs() < 1e-12, "n {n} ({i}, {j}, {k}): ({tu}, {tv}) against ({u}, {v})");
                        // Not only modulo 1: the same side of the seam.
                        assert!(du < 1e-12, "n {n} ({i}, {j}, {k}): u {tu} against {u}");
                    }
                }
            }
        }
    }

    /// The sharpening by slabs gives the plain definition's numbers bit
    /// for bit: every voxel within reach its value less `amount` times the
    /// 6-neighbour Laplacian of the unsharpened volume (clamped at the
    /// edges), every other voxel zero — at sizes that are not multiples of
    /// the slab, one slab or less, and even and odd n.
    #[test]
    fn sharpening_by_slabs_is_the_plain_definition() {
        let plain = |v: &[[f32; 3]], n: usize, amount: f32| -> Vec<[f32; 3]> {
            let reach = Volume::reach_of(n);
            let c = |i: usize| 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
            let at = |i: usize, j: usize, k: usize| v[(k * n + j) * n + i];
            let mut out = vec![[0.0f32; 3]; n * n * n];
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        if DVec3::new(c(i), c(j), c(k)).length() > reach {
                            continue;
                        }
                        let (lo, hi) = (|x: usize| x.saturating_sub(1), |x: usize| (x + 1).min(n - 1));
                        let f = at(i, j, k);
                        let nb = [at(lo(i), j, k), at(hi(i), j, k), at(i, lo(j), k), at(i, hi(j), k), at(i, j, lo(k)), at(i, j, hi(k))];
                        for ch in 0..3 {
                            let lap = nb.iter().map(|v| v[ch]).sum::<f32>() - 6.0 * f[ch];
                            out[(k * n + j) * n + i][ch] = (f[ch] - amount * lap).max(0.0);
                        }
                    }
                }
            }
            out
        };
        let mut rng = SplitMix64(5);
        for n in [1, 2, 5, 8, 9, 13, 16, 20, 33] {
            let v = texels(n * n * n, &mut rng);
            let want = plain(&v, n, SHARPEN);
            let mut got = v.clone();
            Volume::sharpen_for_trilinear(&mut got, n, SHARPEN);
            for (x, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(g.map(f32::to_bits), w.map(f32::to_bits), "n {n}, voxel {x}");
            }
        }
    }

    /// The shells' weights reproduce any polynomial of degree below their
    /// count in the lobe width exactly (a cubic from four shells, a line
    /// from two) and sum to 1, at and between the shells.
    #[test]
    fn shell_weights_interpolate_polynomials_in_the_width() {
        let widths: Vec<f64> = [1.0f64, 1.24, 1.5376, 1.9066].iter().map(|s| 1.0 / s.sqrt()).collect();
        let cubic = |x: f64| 3.0 - 2.0 * x + 0.7 * x * x - 5.0 * x * x * x;
        for m in 2..=4 {
            let ws = &widths[..m];
            for t in 0..=20 {
                let x = ws[0] + (ws[m - 1] - ws[0]) * t as f64 / 20.0;
                let w = shell_weights(ws, x);
                assert!(w[m..].iter().all(|&w| w == 0.0));
                assert!((w[..m].iter().sum::<f64>() - 1.0).abs() < 1e-12);
                let p = |x: f64| if m == 4 { cubic(x) } else { 2.0 - 3.0 * x };
                let got: f64 = w[..m].iter().zip(ws).map(|(w, &x)| w * p(x)).sum();
                assert!((got - p(x)).abs() < 1e-9, "{m} shells at {x}: {got} against {}", p(x));
            }
        }
        // No extrapolation past the shells; one width takes all the weight.
        assert_eq!(shell_weights(&widths, 2.0), shell_weights(&widths, widths[0]));
        assert_eq!(shell_weights(&[1.0, 1.0], 0.5), [1.0, 0.0, 0.0, 0.0]);
    }

    /// The batch sampler and the lod table give `sample`'s and `lod`'s
    /// numbers bit for bit: shininess below 1, between and at the levels,
    /// past s_max; both radius functions; unnormalised directions.
    #[test]
    fn sample_many_is_sample() {
        let mut rng = SplitMix64(21);
        let mut queries: Vec<(DVec3, f64)> = (0..20_000).map(|_| (rng.unit_vector() * (0.1 + 3.0 * rng.next_f64()), rng.log_uniform(0.05, 5000.0))).collect();
        let cube_map = LevelMap::resolution_matched(32, 6, 2048.0);
        queries.extend((0..8).map(|k| (DVec3::X, cube_map.shininess(k))));
        queries.extend([0.0, 1.0, 2048.0, 1e9].map(|s| (DVec3::new(0.3, -0.2, 0.9), s)));
        let cube = Map::Cube(CubeChain { size: 32, map: cube_map, levels: (0..6).map(|k| texels(6 * (32usize >> k).pow(2), &mut rng)).collect() });
        let table = cube_map.table();
        for &(_, s) in &queries {
            assert_eq!(table.lod(s).to_bits(), cube_map.lod(s).to_bits(), "s {s}");
        }
        let mut maps = vec![cube];
        for kind in [RadiusKind::Log, RadiusKind::Sqrt] {
            maps.push(Map::Volume(Volume { size: 12, map: RadiusMap { kind, s_max: 1024.0, rho_min: 0.15 }, data: texels(12 * 12 * 12, &mut rng) }));
        }
        if let Map::Cube(c) = &maps[0] {
            let mut out = vec![[f32::NAN; 3]; queries.len()];
            c.sampler().sample_many(|i| queries[i], &mut out);
            for (&(d, s), o) in queries.iter().zip(&out) {
                assert_eq!(o.map(f32::to_bits), c.sample(d, s).map(f32::to_bits), "CubeSampler d {d} s {s}");
            }
        }
        for map in &maps {
            let mut out = vec![[f32::NAN; 3]; queries.len()];
            map.sample_many(|i| queries[i], &mut out);
            for (&(d, s), o) in queries.iter().zip(&out) {
                assert_eq!(o.map(f32::to_bits), map.sample(d, s).map(f32::to_bits), "{} d {d} s {s}", map.name());
            }
        }
    }
}

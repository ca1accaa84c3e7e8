//! The fast path for glTF metallic-roughness materials (issue 12): the GGX
//! split sum, as every engine that shades glTF shades it (Karis 2013; the
//! glTF Sample Viewer, Filament, three.js), exactly as msenv-gpu's
//! `render.wgsl` does it on the GPU:
//!
//! ```text
//! L_o = c_diff · I(N) + P(R, r) · (F0·A(N·V, r) + B(N·V, r)),   R = 2(N·V)N − V
//! ```
//!
//! - `I(N) = E(N)/π`, the Lambertian irradiance cube (`IblChain` of the
//!   Lambertian lobe): the diffuse term's exact value is `c_diff/π ∫ L (N·ω)⁺ dω`;
//! - `P(R, r)`, the GGX-prefiltered radiance (`IblChain` read at
//!   `lod(r)`, or `IblVolume` at radius `ρ(r)`: one fetch per pixel at any
//!   roughness the volume holds, and below its sharp ladder's top the
//!   ladder's two layers, `crate::sharp`; [`specular`]);
//! - `A`, `B` from the DFG table (`microfacet::dfg`), read bilinearly at
//!   (N·V, r) as a GPU reads a texture ([`DfgTable::sample`]).
//!
//! `c_diff = kd`, `F0 = ks` and `r` come from the material
//! (`material::metallic_roughness_material`). What this leaves out of the
//! full microfacet integral is the split sum's own approximation; the
//! references (`brute::Model::Ggx`, `brute::Model::SplitSum`) measure it
//! and the map's error apart.

use super::material::SurfaceParams;
use super::scene::reflect;
use crate::ibl::{IblChain, IblVolume};
use crate::microfacet::dfg;
use crate::shininess::MIN_ROUGHNESS;
use crate::image::Image;
use crate::sharp::SharpLadder;
use glam::{DMat3, DVec3};

/// A baked microfacet map the split sum can read: `P(d, r)`.
pub trait RoughLookup: Sync {
    fn lookup(&self, d: DVec3, r: f64) -> [f32; 3];
    /// The smallest roughness the map holds where it cannot hold sharper
    /// lobes (the GGX volume's `r_min`), `None` where it holds every
    /// roughness down to the mirror (a chain: its level 0 is the source).
    fn sharpest(&self) -> Option<f64> {
        None
    }
}

impl RoughLookup for IblChain {
    fn lookup(&self, d: DVec3, r: f64) -> [f32; 3] {
        self.sample(d, r)
    }
}

impl RoughLookup for IblVolume {
    fn lookup(&self, d: DVec3, r: f64) -> [f32; 3] {
        self.sample(d, r)
    }
    fn sharpest(&self) -> Option<f64> {
        Some(self.radius.r_min)
    }
}

/// Below a map's sharpest roughness `r_min` ([`RoughLookup::sharpest`]) the
/// fast path blends the panorama itself (the mirror, `r = 0`) into the
/// map's `r_min` lobe; this is the `r_min` lobe's weight, linear in the lobe
/// width `α = r²` (as `lobe::width_blend` is in Phong's width 1/√s):
/// `clamp(r²/r_min², 0, 1)`, 1 at and above `r_min`, so the blend meets the
/// map there. (A 128³ volume's shells cannot hold a lobe sharper than a
/// voxel or two, and clamping r to r_min blurred every sharper material.)
pub fn sharp_blend(r: f64, r_min: f64) -> f64 {
    if r_min <= 0.0 {
        return 1.0;
    }
    (r * r / (r_min * r_min)).clamp(0.0, 1.0)
}

/// `P(d, r)` as the split sum's fast path reads it:
/// - with a sharp ladder (`crate::sharp`, beside a map that has a
///   sharpest roughness: the volume), the ladder below its `r_top`, and
///   below its first rung the `mirror` panorama (read bilinearly,
///   `shade::sample_latlong_bilinear`, the GPU's read of the same texture)
///   blended into that rung by `sharp::blend`, linear in α²; a volume whose
///   `r_min` lies above `r_top` is blended with the ladder's top the same
///   way between the two;
/// - without one, below the map's sharpest roughness, [`sharp_blend`]
///   mixes the mirror into the map's `r_min` lobe (the fast path before
///   the ladder, kept for a caller that has no ladder; up to 16 % off in
///   median against the exact integral, docs/PERFORMANCE.md);
/// - else the map. Without a mirror the map (or the ladder) is read clamped.
pub fn specular(map: &dyn RoughLookup, sharp: Option<&SharpLadder>, mirror: Option<&Image>, d: DVec3, r: f64) -> [f32; 3] {
    if let (Some(r_min), Some(ladder)) = (map.sharpest(), sharp) {
        let s = ladder.schedule;
        if r >= s.r_top.max(r_min) {
            return map.lookup(d, r);
        }
        if r >= s.r_top {
            // A volume whose sharpest shell is rougher than the ladder's
            // top: the two blended between them, linearly in α².
            let (a, b) = (ladder.sample(d, s.r_top), map.lookup(d, r_min));
            let w = crate::sharp::blend(r, s.r_top, r_min) as f32;
            return std::array::from_fn(|c| a[c] + w * (b[c] - a[c]));
        }
        if r >= s.r_first {
            return ladder.sample(d, r);
        }
        let p = ladder.sample(d, s.r_first);
        let Some(im) = mirror else { return p };
        let m = super::shade::sample_latlong_bilinear(im, d);
        let w = crate::sharp::blend(r, 0.0, s.r_first) as f32;
        return std::array::from_fn(|c| m[c] + w * (p[c] - m[c]));
    }
    match (map.sharpest(), mirror) {
        (Some(r_min), Some(im)) if r < r_min => {
            let w = sharp_blend(r, r_min) as f32;
            let (m, p) = (super::shade::sample_latlong_bilinear(im, d), map.lookup(d, r_min));
            std::array::from_fn(|c| m[c] + w * (p[c] - m[c]))
        }
        _ => map.lookup(d, r),
    }
}

/// The split sum's DFG table as the renderers read it: `[A, B, C]`
/// (`microfacet::dfg`) on an end-point grid, column i at
/// `N·V = max(i/(n−1), MIN_N_DOT_V)`, row j at `r = max(j/(n−1),
/// MIN_ROUGHNESS)`, read bilinearly at (N·V, r) ([`DfgTable::sample`]).
///
/// Why not the engines' texel-centre grid (`dfg::dfg_table`, `msenv lut`'s
/// file, centres at (i+½)/n): clamped at its last centre, a read at r = 1
/// takes r = 1 − 1/2n, and A + B falls steeply there (at N·V = ½, 0.4540
/// against 0.4507 at n = 128: 0.7 % too bright, the white-furnace test's
/// finding). The end-point grid holds both ends of both axes.
#[derive(Clone, Debug, PartialEq)]
pub struct DfgTable {
    pub size: usize,
    pub data: Vec<[f32; 3]>,
}

/// The table size the renderers compute (`msenv lut`'s default too).
pub const DFG_SIZE: usize = 128;


impl DfgTable {
    /// `(N·V, r)` at grid point `(i, j)` of a `size²` table.
    pub fn coords(i: usize, j: usize, size: usize) -> (f64, f64) {
        let t = |k: usize| k as f64 / (size.max(2) - 1) as f64;
        (t(i).max(MIN_N_DOT_V), t(j).max(MIN_ROUGHNESS))
    }

    /// Integrates the table (`DfgQuadrature::standard`, all cores).
    pub fn new(size: usize) -> Self {
        use rayon::prelude::*;
        let size = size.max(2);
        let q = dfg::DfgQuadrature::standard();
        Self { size, data: (0..size * size).into_par_iter().map(|k| Self::point(q, k, size)).collect() }
    }

    /// The renderers' table ([`DFG_SIZE`]²), integrated once per process
    /// (`shared::get_or_build`: safe from inside rayon work).
    pub fn standard() -> &'static Self {
        static T: std::sync::OnceLock<DfgTable> = std::sync::OnceLock::new();
        crate::shared::get_or_build(&T, || DfgTable::new(DFG_SIZE), || DfgTable::new_serial(DFG_SIZE))
    }

    /// [`DfgTable::new`] on the calling thread alone.
    pub fn new_serial(size: usize) -> Self {
        let size = size.max(2);
        let q = dfg::DfgQuadrature::standard();
        Self { size, data: (0..size * size).map(|k| Self::point(q, k, size)).collect() }
    }

    fn point(q: &dfg::DfgQuadrature, k: usize, size: usize) -> [f32; 3] {
        let (nv, r) = Self::coords(k % size, k / size, size);
        let alpha = crate::microfacet::PerceptualRoughness(r).alpha();
        let (a, b) = q.ggx_dfg(nv, alpha).expect("N·V and r within the table's range");
        let c = q.charlie_dg(nv, alpha).expect("N·V and r within the table's range");
        [a as f32, b as f32, c as f32]
    }

    /// Bilinear at `(N·V, r)` on the end-point grid, clamped to the table
    /// (render.wgsl's `dfg` does the same).
    pub fn sample(&self, n_dot_v: f64, r: f64) -> [f32; 3] {
        grid_bilinear(&self.data, self.size, n_dot_v, r)
    }
}

/// Bilinear on a `size²` end-point grid (grid point `(i, j)` at
/// `(i/(size−1), j/(size−1))`, row-major, row j at y), `(x, y)` clamped to
/// [0, 1]: how the renderers read their 2-D tables (the DFG table, the
/// horizon table; render.wgsl's `table2d`).
pub fn grid_bilinear<const N: usize>(data: &[[f32; N]], size: usize, x: f64, y: f64) -> [f32; N] {
    let n = size as i64;
    let m = (n - 1) as f32;
    let x = (x as f32).clamp(0.0, 1.0) * m;
    let y = (y as f32).clamp(0.0, 1.0) * m;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let at = |xi: i64, yi: i64| data[(yi.min(n - 1) * n + xi.min(n - 1)) as usize];
    let (a, b, c, d) = (at(x0, y0), at(x0 + 1, y0), at(x0, y0 + 1), at(x0 + 1, y0 + 1));
    std::array::from_fn(|k| {
        let top = a[k] + fx * (b[k] - a[k]);
        let bot = c[k] + fx * (d[k] - c[k]);
        top + fy * (bot - top)
    })
}

/// Code the GPU shader switches on for the split sum (`MODEL_SPLIT_SUM`
/// in msenv-gpu's prelude, beside `FastModel`'s codes).
pub const CODE_SPLIT_SUM: u32 = 2;

/// The three inputs of the split sum.
pub struct SplitSum<'a> {
    /// The GGX map, `P(d, r)`.
    pub specular: &'a dyn RoughLookup,
    /// The volume's sharp band (`crate::sharp`), read below its `r_top`
    /// ([`specular`]); `None` for a chain, or to blend the mirror into the
    /// volume's sharpest shell as before the ladder.
    pub sharp: Option<&'a SharpLadder>,
    /// The Lambertian irradiance over π, `I(d)` (a lookup whose roughness
    /// is ignored).
    pub irradiance: &'a dyn RoughLookup,
    pub dfg: &'a DfgTable,
}

/// The smallest `N·V` the split sum reads: the G-buffer turns normals to
/// face the viewer, so `N·V ≥ 0`, and the DFG table's first column is
/// clamped there anyway.
pub const MIN_N_DOT_V: f64 = 1e-4;

impl SplitSum<'_> {
    /// One pixel; `rot` takes world directions into the environment's
    /// frame; `mirror` is the panorama (for roughness below the GGX map's
    /// sharpest, [`specular`]).
    pub fn shade(&self, rot: &DMat3, n: DVec3, v: DVec3, p: &SurfaceParams, mirror: Option<&Image>) -> [f32; 3] {
        let nv = n.dot(v).clamp(MIN_N_DOT_V, 1.0);
        let r = reflect(n, v);
        let diffuse = self.irradiance.lookup(*rot * n, 1.0);
        let spec = specular(self.specular, self.sharp, mirror, *rot * r, p.r);
        let [a, b, _] = self.dfg.sample(nv, p.r);
        std::array::from_fn(|c| p.kd[c] * diffuse[c] + spec[c] * (p.ks[c] * a + b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Grid points give the table's values; between them the blend is
    /// linear; outside, the edges.
    #[test]
    fn dfg_sample_is_bilinear_and_clamped() {
        let n = 4;
        let data = (0..n * n).map(|k| [(k % n) as f32, (k / n) as f32, 0.0]).collect();
        let t = DfgTable { size: n, data };
        let c = |i: usize| i as f64 / (n - 1) as f64;
        assert_eq!(t.sample(c(2), c(1)), [2.0, 1.0, 0.0]);
        let m = t.sample(0.5 * (c(1) + c(2)), c(3));
        assert!((m[0] - 1.5).abs() < 1e-6 && m[1] == 3.0);
        assert_eq!(t.sample(0.0, 1.0), [0.0, 3.0, 0.0]);
        assert_eq!(t.sample(1.0, 0.0), [3.0, 0.0, 0.0]);
        assert_eq!(t.sample(-1.0, 2.0), [0.0, 3.0, 0.0]);
    }

    /// A volume-like map whose sharpest shell is `.0`, holding `[r, 1, 2]`.
    struct Shells(f64);
    impl RoughLookup for Shells {
        fn lookup(&self, _: DVec3, r: f64) -> [f32; 3] {
            [r as f32, 1.0, 2.0]
        }
        fn sharpest(&self) -> Option<f64> {
            Some(self.0)
        }
    }

    /// A chain-like map (every roughness down to the mirror), holding `[r, 1, 2]`.
    struct Chain;
    impl RoughLookup for Chain {
        fn lookup(&self, _: DVec3, r: f64) -> [f32; 3] {
            [r as f32, 1.0, 2.0]
        }
    }

    /// Below a volume's r_min the panorama is blended in, linearly in α:
    /// the mirror at r = 0, the map's r_min lobe from r_min on (so the two
    /// meet), half and half at α = α_min/2; a map that holds every
    /// roughness (a chain), or no panorama, is read as it is.
    #[test]
    fn specular_blends_the_mirror_below_the_sharpest_lobe() {
        let shells = Shells(0.2);
        let im = Image::filled(8, 4, [5.0, 5.0, 5.0]);
        let d = DVec3::new(0.3, 0.4, -0.5).normalize();
        assert_eq!(specular(&shells, None, Some(&im), d, 0.0), [5.0; 3]);
        assert_eq!(specular(&shells, None, Some(&im), d, 0.2), [0.2, 1.0, 2.0]);
        assert_eq!(specular(&shells, None, Some(&im), d, 0.6), [0.6, 1.0, 2.0]);
        let half = specular(&shells, None, Some(&im), d, 0.2 / 2f64.sqrt());
        assert!((half[1] - 3.0).abs() < 1e-6 && (half[0] - 2.6).abs() < 1e-6, "{half:?}");
        let below = specular(&shells, None, Some(&im), d, 0.2 - 1e-9);
        assert!((below[0] - 0.2).abs() < 1e-6 && (below[1] - 1.0).abs() < 1e-6, "continuous at r_min: {below:?}");
        assert_eq!(specular(&shells, None, None, d, 0.05), [0.05, 1.0, 2.0]);
        assert_eq!(specular(&Chain, None, Some(&im), d, 0.05), [0.05, 1.0, 2.0]);
        assert_eq!(sharp_blend(0.1, 0.0), 1.0);
    }

    /// With a sharp ladder: the volume from the ladder's r_top on, the
    /// ladder below it, and below its first rung the mirror blended into
    /// that rung, linear in α²; a chain ignores the ladder.
    #[test]
    fn specular_reads_the_sharp_ladder_below_its_top() {
        let shells = Shells(0.15);
        let layer = |v: f32| Image::filled(8, 4, [v; 3]);
        let schedule = crate::sharp::RungSchedule { count: 2, r_first: 0.05, r_top: 0.2 };
        let ladder = SharpLadder { schedule, layers: vec![layer(10.0), layer(20.0)] };
        let im = Image::filled(8, 4, [6.0; 3]);
        let d = DVec3::new(0.3, 0.4, -0.5).normalize();
        let at = |r: f64| specular(&shells, Some(&ladder), Some(&im), d, r)[0];
        assert_eq!(at(0.2), 0.2);
        assert_eq!(at(0.5), 0.5);
        assert_eq!(at(0.05), 10.0);
        assert!((at(0.2 - 1e-12) - 20.0).abs() < 1e-4);
        assert!((at((0.5f64 * (0.05f64.powi(4) + 0.2f64.powi(4))).powf(0.25)) - 15.0).abs() < 1e-4);
        assert_eq!(at(0.0), 6.0);
        assert!((at(0.05 / 2f64.powf(0.25)) - 8.0).abs() < 1e-5, "half way in α² to the first rung");
        assert_eq!(specular(&shells, Some(&ladder), None, d, 0.01)[0], 10.0);
        assert_eq!(specular(&Chain, Some(&ladder), Some(&im), d, 0.1)[0], 0.1);
        // A volume whose sharpest shell (0.3) is rougher than the ladder's top (0.2).
        struct Coarse;
        impl RoughLookup for Coarse {
            fn lookup(&self, _: DVec3, r: f64) -> [f32; 3] {
                [r.max(0.3) as f32 * 100.0; 3]
            }
            fn sharpest(&self) -> Option<f64> {
                Some(0.3)
            }
        }
        let at = |r: f64| specular(&Coarse, Some(&ladder), Some(&im), d, r)[0];
        assert!((at(0.2) - 20.0).abs() < 1e-4 && (at(0.3) - 30.0).abs() < 1e-4 && (at(0.5) - 50.0).abs() < 1e-4);
        let mid = (0.5f64 * (0.2f64.powi(4) + 0.3f64.powi(4))).powf(0.25);
        assert!((at(mid) - 25.0).abs() < 1e-3, "{}", at(mid));
    }

    /// The shared table, asked for from inside parallel work, is the table.
    #[test]
    fn standard_table_from_inside_a_parallel_loop() {
        use rayon::prelude::*;
        let v: Vec<f32> = (0..32).into_par_iter().map(|i| DfgTable::standard().sample(i as f64 / 31.0, 0.5)[0]).collect();
        assert!(v.iter().all(|a| *a > 0.0 && *a <= 1.0));
        assert_eq!(DfgTable::new_serial(9), DfgTable::new(9));
    }

    /// The table holds the integrals at its grid points, both ends
    /// included, and agrees with the engines' texel-centre table where both
    /// have a texel.
    #[test]
    fn table_holds_the_integrals_at_its_ends() {
        let t = DfgTable::new(17);
        for (nv, r) in [(1.0, 1.0), (0.5, 1.0), (1.0, 0.5), (0.2, 0.6)] {
            let (a, b) = dfg::ggx_dfg(nv, crate::microfacet::PerceptualRoughness(r).alpha()).unwrap();
            let s = t.sample(nv, r);
            let tol = if (nv, r) == (0.2, 0.6) { 2e-3 } else { 1e-6 };
            assert!((s[0] as f64 - a).abs() < tol && (s[1] as f64 - b).abs() < tol, "({nv}, {r}): {s:?} vs {a} {b}");
        }
    }
}

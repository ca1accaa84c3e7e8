//! The maps of microfacet image-based lighting (issue 12): a cube mip chain
//! whose level k holds the environment prefiltered with a GGX or Charlie
//! lobe at a perceptual roughness `r_k`, or the Lambertian irradiance cube
//! (one level). What engines shading glTF materials with the split sum read
//! (glTF Sample Viewer, three.js, Filament, Bevy, …).
//!
//! **What a texel holds.** `P(d, r) = ∫ L(ω) K_r(d·ω) dω` with the lobe's
//! normalised kernel (`filter::Kernel`, derived in `microfacet`): GGX
//! `K ∝ D_GGX(h)·max(0, d·ω)`, `h = (d + ω)/|d + ω|`, `α = r²` — the integral
//! glTF-IBL-Sampler's importance-sampled estimate converges to; Charlie the
//! same with `D_Charlie`; Lambertian `K = max(0, d·ω)/π`, so the irradiance
//! cube holds `E(d)/π` (what the glTF Sample Viewer multiplies by the
//! diffuse colour). Level 0 of a chain is `r = 0`, the mirror: the source
//! itself, sampled bicubically (Catmull-Rom, `sample::sample_latlong`) at
//! the texel centres.
//!
//! **Roughness ↔ level** ([`RoughnessMapping`]), with `L` levels and
//! `m = L − 1`:
//! - `Gltf`: `r_k = k/m`, `lod(r) = r·m` (glTF-IBL-Sampler, the glTF Sample
//!   Viewer; three.js's KTX2 path reads it the same way).
//! - `Filament`: `lod(r) = m·r·(2 − r)` (Filament's
//!   `perceptualRoughnessToLod` with `iblRoughnessOneLevel = m`), so
//!   `r_k = 1 − √(1 − k/m)`.
//!
//! A shader reads `textureLod(cube, R, lod(r))`: trilinear, linear between
//! levels, as [`IblChain::sample`] does on the CPU.

use crate::dir;
use crate::filter::{Evaluation, Filter, Kernel, KernelMap};
use crate::microfacet::{LobeError, PerceptualRoughness};
use crate::progress::Progress;
use crate::sample::sample_latlong_at;
use glam::DVec3;
use rayon::prelude::*;
use std::fmt;

/// The lobe a microfacet map is prefiltered with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IblLobe {
    Ggx,
    Charlie,
    Lambertian,
}

impl IblLobe {
    pub fn name(self) -> &'static str {
        match self {
            IblLobe::Ggx => "ggx",
            IblLobe::Charlie => "charlie",
            IblLobe::Lambertian => "lambertian",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "ggx" => Some(IblLobe::Ggx),
            "charlie" => Some(IblLobe::Charlie),
            "lambertian" | "lambert" => Some(IblLobe::Lambertian),
            _ => None,
        }
    }

    /// The kernel at perceptual roughness `r` (in (0, 1]; Lambertian
    /// ignores it).
    pub fn kernel(self, r: PerceptualRoughness) -> Result<Kernel, LobeError> {
        match self {
            IblLobe::Ggx => Kernel::ggx(r.alpha()),
            IblLobe::Charlie => Kernel::charlie(r.alpha()),
            IblLobe::Lambertian => Ok(Kernel::Lambert),
        }
    }

    /// The definition a map's metadata states.
    pub fn quantity(self) -> &'static str {
        match self {
            IblLobe::Ggx => {
                "P(d,r) = integral of L(w) K(d.w) dw, K = D_GGX(h) max(0,d.w) / N(alpha), h = normalize(d+w), \
                 alpha = r^2, D_GGX = alpha^2/(pi((n.h)^2(alpha^2-1)+1)^2), N normalises K over the sphere: linear \
                 radiance, the split sum's prefiltered term with N=V=R (glTF-IBL-Sampler's GGX output)"
            }
            IblLobe::Charlie => {
                "P(d,r) = integral of L(w) K(d.w) dw, K = D_Charlie(h) max(0,d.w) / N(alpha), h = normalize(d+w), \
                 alpha = r^2, D_Charlie = (2+1/alpha) sin(theta_h)^(1/alpha)/(2pi): linear radiance, the sheen \
                 prefilter (KHR_materials_sheen, glTF-IBL-Sampler's Charlie output)"
            }
            IblLobe::Lambertian => {
                "E(d)/pi = integral of L(w) max(0,d.w)/pi dw: linear radiance, the Lambertian irradiance over pi \
                 (multiply by the diffuse colour)"
            }
        }
    }
}

/// Perceptual roughness ↔ mip level of a chain (see the module notes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RoughnessMapping {
    Gltf,
    Filament,
}

impl RoughnessMapping {
    pub fn name(self) -> &'static str {
        match self {
            RoughnessMapping::Gltf => "gltf",
            RoughnessMapping::Filament => "filament",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "gltf" => Some(RoughnessMapping::Gltf),
            "filament" => Some(RoughnessMapping::Filament),
            _ => None,
        }
    }

    /// Code the GPU shaders switch on (`MAPPING_*` in msenv-gpu's prelude).
    pub const fn code(self) -> u32 {
        match self {
            RoughnessMapping::Gltf => 0,
            RoughnessMapping::Filament => 1,
        }
    }

    /// The formula a map's metadata states.
    pub fn formula(self) -> &'static str {
        match self {
            RoughnessMapping::Gltf => "lod = r * (levels - 1)",
            RoughnessMapping::Filament => "lod = (levels - 1) * r * (2 - r)",
        }
    }

    /// The fractional level a shader reads for roughness `r` (clamped to
    /// [0, 1]) in a chain of `levels` levels.
    pub fn lod(self, r: f64, levels: usize) -> f64 {
        let m = levels.saturating_sub(1) as f64;
        let r = if r.is_nan() { 0.0 } else { r.clamp(0.0, 1.0) };
        match self {
            RoughnessMapping::Gltf => r * m,
            RoughnessMapping::Filament => m * r * (2.0 - r),
        }
    }

    /// The roughness level k holds (the inverse of `lod`).
    pub fn roughness(self, k: usize, levels: usize) -> f64 {
        if levels <= 1 {
            return 0.0;
        }
        let t = (k as f64 / (levels - 1) as f64).clamp(0.0, 1.0);
        match self {
            RoughnessMapping::Gltf => t,
            RoughnessMapping::Filament => 1.0 - (1.0 - t).sqrt(),
        }
    }
}

/// A cube mip chain for microfacet IBL: level k, faces `max(1, size >> k)`,
/// holds `P(·, r_k)` (`Lambertian`: one level, `E/π`).
#[derive(Clone, Debug)]
pub struct IblChain {
    pub size: usize,
    pub lobe: IblLobe,
    pub mapping: RoughnessMapping,
    /// Per level, `6·n²` texels (face-major, row-major).
    pub levels: Vec<Vec<[f32; 3]>>,
}

/// A chain a lobe cannot have.
#[derive(Clone, Debug, PartialEq)]
pub enum IblError {
    /// Levels must be 1 to `log2(size) + 1`.
    Levels { size: usize, levels: usize },
    /// The irradiance cube has one level.
    LambertianLevels(usize),
    Size(usize),
    /// Only GGX has a volume.
    VolumeLobe(IblLobe),
    VolumeSize(usize),
    /// `r_min` in (0, 1), `ρ_min` in [0, 0.9).
    RoughnessMin(f64),
    RhoMin(f64),
    /// Domes and harmonics are Phong's only.
    Evaluation(Evaluation),
}

impl fmt::Display for IblError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IblError::Levels { size, levels } => {
                write!(f, "--levels {levels}: a {size}² cube has 1 to {} mip levels", (*size).max(1).ilog2() + 1)
            }
            IblError::LambertianLevels(l) => write!(f, "--levels {l}: the Lambertian irradiance cube has one level"),
            IblError::Size(s) => write!(f, "cube size {s}: must be 1 to 16384"),
            IblError::VolumeLobe(l) => write!(f, "--lobe {}: only GGX has a volume indexed by roughness (use --layout cube)", l.name()),
            IblError::VolumeSize(s) => write!(f, "volume size {s}: must be 2 to 512"),
            IblError::RoughnessMin(r) => write!(f, "--roughness-min {r}: must be in (0, 1)"),
            IblError::RhoMin(r) => write!(f, "--rho-min {r}: must be in [0, 0.9)"),
            IblError::Evaluation(e) => write!(f, "--eval {}: the microfacet maps evaluate at texel centres or by rows", e.name()),
        }
    }
}

impl std::error::Error for IblError {}

impl IblChain {
    pub fn level_size(&self, k: usize) -> usize {
        (self.size >> k).max(1)
    }

    /// The roughness level k holds.
    pub fn roughness(&self, k: usize) -> f64 {
        self.mapping.roughness(k, self.levels.len())
    }

    /// Checks a chain's shape before anything is baked.
    pub fn check(size: usize, lobe: IblLobe, levels: usize) -> Result<(), IblError> {
        if !(1..=16384).contains(&size) {
            return Err(IblError::Size(size));
        }
        if lobe == IblLobe::Lambertian && levels != 1 {
            return Err(IblError::LambertianLevels(levels));
        }
        if levels == 0 || levels > size.ilog2() as usize + 1 {
            return Err(IblError::Levels { size, levels });
        }
        Ok(())
    }

    /// Bakes every level with the filter (all cores): level 0 of a GGX or
    /// Charlie chain is the source (the filter's lat-long, bicubic at the
    /// texel centres), the others the lobe at `r_k`. `eval`:
    /// `TexelCentres` evaluates each texel at its centre (the reference);
    /// `RowKernels` computes the lobe once on lat-long grids
    /// (`Filter::kernel_map`) and resamples it, at the levels where that
    /// costs less ([`Filter::kernel_map_pays`]). Domes and harmonics are Phong's only.
    pub fn bake(
        filter: &Filter,
        size: usize,
        lobe: IblLobe,
        mapping: RoughnessMapping,
        levels: usize,
        eval: Evaluation,
        progress: &dyn Progress,
    ) -> Result<Self, IblError> {
        Self::check(size, lobe, levels)?;
        if matches!(eval, Evaluation::Domes | Evaluation::Harmonics) {
            return Err(IblError::Evaluation(eval));
        }
        let kernels: Vec<Option<Kernel>> = (0..levels).map(|k| Self::level_kernel(lobe, mapping, k, levels)).collect();
        let mut out: Vec<Vec<[f32; 3]>> = vec![vec![]; levels];
        // Levels in parallel as well as within (and a level's kernel-map
        // shares, `Filter::kernel_map`): each level's serial set-up (padding,
        // FFT plans, tap tables) left a core idle. The 256² × 8 GGX chain of
        // a 1024×512 panorama on 2 cores: 0.185 → 0.162 s (median of 10
        // bakes each, alternated; docs/PERFORMANCE.md), the same bits.
        let filtered: Vec<(usize, Vec<[f32; 3]>)> = (0..levels)
            .into_par_iter()
            .filter_map(|k| kernels[k].as_ref().map(|kernel| (k, Self::bake_level(filter, None, Some(kernel), (size >> k).max(1), eval, progress))))
            .collect();
        for (k, level) in filtered {
            out[k] = level;
        }
        // The mirror levels last, from a copy of the source made only then:
        // held through the filtered levels' kernel maps, the copy (or the
        // mirror level made from it) raised a 1024×512 GGX cube bake's peak.
        // First the copy (55–57 MiB resident against 49, when the CLI still
        // held the decoded input too); then, with the input freed by
        // `msenv::bake_owned`, the mirror level itself (45.6–47.3 MiB against
        // 39.7–43.5 with it last; docs/PERFORMANCE.md, "Peak memory").
        if kernels.iter().any(Option::is_none) {
            let source = filter.pyramid.levels[0].to_image();
            for k in (0..levels).filter(|&k| kernels[k].is_none()) {
                out[k] = Self::bake_level(filter, Some(&source), None, (size >> k).max(1), eval, progress);
            }
        }
        Ok(IblChain { size, lobe, mapping, levels: out })
    }

    /// One `n`² level as the chain stores it: with no kernel the mirror,
    /// `source` itself (`source_level`); else `kernel`, faces up to
    /// `cube_fit::FIT_FACE` fitted to the fetch (`cube_fit`) from the level
    /// baked at `cube_fit::field_size(n)`, larger ones the point values
    /// (`centre_values`).
    pub fn bake_level(filter: &Filter, source: Option<&crate::image::Image>, kernel: Option<&Kernel>, n: usize, eval: Evaluation, progress: &dyn Progress) -> Vec<[f32; 3]> {
        let Some(kernel) = kernel else {
            let level = Self::source_level(source.expect("a GGX or Charlie chain keeps its source"), n);
            progress.inc((6 * n * n) as u64);
            return level;
        };
        crate::cube_fit::stored_level(n, progress, |m, p| Self::centre_values(filter, kernel, m, eval, p))
    }

    /// One `n`² level of `kernel` at the texel centres (through the kernel
    /// map where `eval` asks for row kernels and the map pays).
    pub fn centre_values(filter: &Filter, kernel: &Kernel, n: usize, eval: Evaluation, progress: &dyn Progress) -> Vec<[f32; 3]> {
        // Charlie's and Lambert's truncation bisects: once per level.
        let x_min = filter.truncation_cos(kernel);
        let map = (eval == Evaluation::RowKernels && filter.kernel_map_pays(kernel, x_min, 6 * n * n)).then(|| filter.kernel_map(kernel));
        let uv = map.as_ref().map(|_| dir::CubeUv::new(n));
        let mut data = vec![[0.0f32; 3]; 6 * n * n];
        data.par_chunks_mut(n).enumerate().for_each(|(row, px)| {
            let (f, j) = (row / n, row % n);
            for (i, p) in px.iter_mut().enumerate() {
                let read = map.as_ref().zip(uv.as_ref()).and_then(|(m, uv)| {
                    let (u, v) = uv.uv(f, i, j);
                    m.sample_uv(u, v)
                });
                *p = match read {
                    Some(v) => v,
                    None => filter.eval_kernel_cut(dir::cube_texel_dir(f, i, j, n), kernel, x_min),
                };
            }
            progress.inc(n as u64);
        });
        data
    }

    /// The kernel level `k` of a chain of `levels` is prefiltered with:
    /// the lobe at `r_k` (every level of the Lambertian cube: the cosine),
    /// or `None` at `r_k = 0`, the mirror, where the level is the source
    /// itself ([`IblChain::source_level`]). The CPU and GPU bakes both ask.
    pub fn level_kernel(lobe: IblLobe, mapping: RoughnessMapping, k: usize, levels: usize) -> Option<Kernel> {
        if lobe == IblLobe::Lambertian {
            return Some(Kernel::Lambert);
        }
        let r = mapping.roughness(k, levels);
        // r in (0, 1]: every lobe accepts it.
        (r > 0.0).then(|| lobe.kernel(PerceptualRoughness(r)).expect("roughness in (0, 1]"))
    }

    /// An `n`² level holding the source itself (`r = 0`): the lat-long
    /// sampled bicubically (Catmull-Rom, `sample::sample_latlong`) at the
    /// texel centres, face after face.
    pub fn source_level(source: &crate::image::Image, n: usize) -> Vec<[f32; 3]> {
        let uv = dir::CubeUv::new(n);
        let mut data = vec![[0.0f32; 3]; 6 * n * n];
        data.par_chunks_mut(n).enumerate().for_each(|(row, px)| {
            let (f, j) = (row / n, row % n);
            for (i, p) in px.iter_mut().enumerate() {
                let (u, v) = uv.uv(f, i, j);
                *p = sample_latlong_at(source, u, v);
            }
        });
        data
    }

    /// Units of work `bake` reports (texels).
    pub fn work_units(size: usize, levels: usize) -> u64 {
        crate::layout::CubeChain::work_units(size, levels)
    }

    /// What a GPU reads: `textureLod(cube, d, lod(r))`, seamless bilinear
    /// within a level, linear between levels.
    pub fn sample(&self, d: DVec3, r: f64) -> [f32; 3] {
        crate::layout::sample_chain_lod(&self.levels, self.size, d, self.mapping.lod(r, self.levels.len()))
    }

    pub fn bytes(&self) -> usize {
        self.levels.iter().map(|l| l.len() * 12).sum()
    }
}

/// Roughness ↔ radius of the microfacet volume: `ρ(r) = ρ_min + (1 −
/// ρ_min)·g(r)`, `g(r_min) = 1` (the sharpest lobe on the outer shell, where
/// the shells have the most voxels), `g(1) = 0`; r is clamped to
/// `[r_min, 1]` and the shells inside `ρ_min` hold `r = 1`, so the singular
/// centre is never read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughnessRadius {
    pub kind: RoughnessRadiusKind,
    pub r_min: f64,
    pub rho_min: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RoughnessRadiusKind {
    /// `g = (1 − r)/(1 − r_min)`: equal roughness steps between shells.
    Linear,
    /// `g = ln r / ln r_min`: equal relative steps (GGX's width is `α = r²`,
    /// so equal relative steps in the lobe width).
    Log,
}

impl RoughnessRadiusKind {
    pub fn name(self) -> &'static str {
        match self {
            RoughnessRadiusKind::Linear => "linear",
            RoughnessRadiusKind::Log => "log",
        }
    }
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "linear" => Some(RoughnessRadiusKind::Linear),
            "log" => Some(RoughnessRadiusKind::Log),
            _ => None,
        }
    }
    /// Code the GPU shaders switch on (`GGX_RADIUS_*` in msenv-gpu's prelude).
    pub const fn code(self) -> u32 {
        match self {
            RoughnessRadiusKind::Linear => 0,
            RoughnessRadiusKind::Log => 1,
        }
    }

    /// The formula a map's metadata states.
    pub fn formula(self) -> &'static str {
        match self {
            RoughnessRadiusKind::Linear => "g = (1 - r)/(1 - r_min)",
            RoughnessRadiusKind::Log => "g = ln(r)/ln(r_min)",
        }
    }
}

impl RoughnessRadius {
    fn g(&self, r: f64) -> f64 {
        let r = if r.is_nan() { 1.0 } else { r.clamp(self.r_min, 1.0) };
        match self.kind {
            RoughnessRadiusKind::Linear => (1.0 - r) / (1.0 - self.r_min),
            RoughnessRadiusKind::Log => r.ln() / self.r_min.ln(),
        }
    }

    /// Radius in [ρ_min, 1] for roughness r (clamped to [r_min, 1]).
    pub fn rho(&self, r: f64) -> f64 {
        self.rho_min + (1.0 - self.rho_min) * self.g(r)
    }

    /// Roughness stored at radius ρ (clamped).
    pub fn roughness(&self, rho: f64) -> f64 {
        let g = ((rho - self.rho_min) / (1.0 - self.rho_min)).clamp(0.0, 1.0);
        match self.kind {
            RoughnessRadiusKind::Linear => 1.0 - g * (1.0 - self.r_min),
            RoughnessRadiusKind::Log => self.r_min.powf(g),
        }
    }
}

/// The multi-scale volume indexed by roughness (the paper's layout for a
/// microfacet lobe): `N³` voxels, texture coordinate `t = 0.5 + 0.5·ρ(r)·R`,
/// trilinear, clamp to edge; voxel centre `p` holds `P(p/|p|, r(|p|))`
/// sharpened for that fetch ([`GGX_VOLUME_SHARPEN`]; [`IblVolume::bake_field`]
/// is the field itself). A material with a roughness texture reads its
/// prefiltered radiance in one fetch, at any roughness, with no blend between
/// mip levels.
#[derive(Clone, Debug)]
pub struct IblVolume {
    pub size: usize,
    pub lobe: IblLobe,
    pub radius: RoughnessRadius,
    pub data: Vec<[f32; 3]>,
}

/// The GGX volume's sharpening for its trilinear fetch
/// (`Volume::sharpen_for_trilinear`, as the Phong volume's): `bench --lobe
/// ggx --layout volume --queries 600` on the seven shared panoramas, by row
/// kernels, against none (docs/PERFORMANCE.md, "The GGX volume sharpened
/// for its fetch"); 0.05 was measured too, on two of them, and did less.
/// The texel evaluation and the GPU bake (voxel centres) use the same a,
/// not measured apart (the Phong volume's texel centres take 0.05).
pub const GGX_VOLUME_SHARPEN: f32 = 0.0625;

impl IblVolume {
    /// Bakes every voxel within reach of a fetch (all cores): the field
    /// ([`IblVolume::bake_field`]) sharpened for the trilinear fetch that
    /// reads it by [`GGX_VOLUME_SHARPEN`] (a constant stays that constant).
    pub fn bake(filter: &Filter, size: usize, lobe: IblLobe, radius: RoughnessRadius, eval: Evaluation, progress: &dyn Progress) -> Result<Self, IblError> {
        let mut volume = Self::bake_field(filter, size, lobe, radius, eval, progress)?;
        crate::layout::Volume::sharpen_for_trilinear(&mut volume.data, size, GGX_VOLUME_SHARPEN);
        Ok(volume)
    }

    /// The prefiltered field at every voxel centre out to
    /// `Volume::field_reach` (the fetch's reach and the neighbours the
    /// sharpening reads), unsharpened. GGX only:
    /// Charlie's truncation bound costs a bisection per voxel, and the
    /// Lambertian map has no roughness. `eval`: `TexelCentres` evaluates
    /// each voxel at its own centre and roughness (the reference);
    /// `RowKernels` computes kernel maps (`Filter::kernel_map`) at shells
    /// one voxel of radius apart and blends each voxel's two neighbouring
    /// shells linearly in radius, as the GPU's trilinear fetch blends
    /// voxels. Domes and harmonics are Phong's only.
    pub fn bake_field(filter: &Filter, size: usize, lobe: IblLobe, radius: RoughnessRadius, eval: Evaluation, progress: &dyn Progress) -> Result<Self, IblError> {
        Self::check(size, lobe)?;
        if matches!(eval, Evaluation::Domes | Evaluation::Harmonics) {
            return Err(IblError::Evaluation(eval));
        }
        let n = size;
        let reach = crate::layout::Volume::field_reach(n);
        let c = |i: usize| 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
        let kernel_at = |r: f64| lobe.kernel(PerceptualRoughness(r)).expect("r in [r_min, 1]");
        // Shells ρ_k = ρ_min + k·Δ, k = 0 … K, Δ ≤ one voxel of radius
        // (2/n), ρ_K = 1; a voxel farther out reads ρ = 1 (r clamped to
        // r_min), one inside ρ_min the ρ_min shell (r = 1).
        let shells: Vec<KernelMap> = if eval == Evaluation::RowKernels {
            let count = (((1.0 - radius.rho_min) * n as f64 / 2.0).ceil() as usize).max(1) + 1;
            (0..count)
                .into_par_iter()
                .map(|k| {
                    let rho = radius.rho_min + (1.0 - radius.rho_min) * k as f64 / (count - 1) as f64;
                    filter.kernel_map(&kernel_at(radius.roughness(rho)))
                })
                .collect()
        } else {
            vec![]
        };
        let from_shells = |d: DVec3, rho: f64| -> Option<[f32; 3]> {
            let count = shells.len();
            let x = ((rho - radius.rho_min) / (1.0 - radius.rho_min)).clamp(0.0, 1.0) * (count - 1) as f64;
            let k = (x.floor() as usize).min(count - 2);
            let t = (x - k as f64) as f32;
            let (u, v) = dir::latlong_uv(d);
            let (a, b) = (shells[k].sample_uv(u, v)?, shells[k + 1].sample_uv(u, v)?);
            Some([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])])
        };
        let mut data = vec![[0.0f32; 3]; n * n * n];
        data.par_chunks_mut(n).enumerate().for_each(|(row, out)| {
            let (j, k) = (row % n, row / n);
            for (i, px) in out.iter_mut().enumerate() {
                let p = DVec3::new(c(i), c(j), c(k));
                let len = p.length();
                if len <= reach {
                    let d = if len > 1e-12 { p / len } else { DVec3::Y };
                    let by_shells = if shells.len() >= 2 { from_shells(d, len) } else { None };
                    *px = match by_shells {
                        Some(v) => v,
                        None => filter.eval_kernel(d, &kernel_at(radius.roughness(len))),
                    };
                }
            }
            progress.inc(n as u64);
        });
        Ok(IblVolume { size, lobe, radius, data })
    }

    /// Checks a volume's shape before anything is baked (the CPU and GPU
    /// bakes both ask): GGX only, 2 to 512 voxels a side.
    pub fn check(size: usize, lobe: IblLobe) -> Result<(), IblError> {
        if lobe != IblLobe::Ggx {
            return Err(IblError::VolumeLobe(lobe));
        }
        if !(2..=512).contains(&size) {
            return Err(IblError::VolumeSize(size));
        }
        Ok(())
    }

    /// What a GPU reads for direction d at roughness r.
    pub fn sample(&self, d: DVec3, r: f64) -> [f32; 3] {
        let t = DVec3::splat(0.5) + 0.5 * self.radius.rho(r) * d.normalize();
        crate::layout::trilinear(&self.data, self.size, t)
    }

    pub fn bytes(&self) -> usize {
        self.data.len() * 12
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mappings_round_trip_and_hit_the_ends() {
        for m in [RoughnessMapping::Gltf, RoughnessMapping::Filament] {
            for levels in [2usize, 5, 8, 11] {
                assert_eq!(m.roughness(0, levels), 0.0);
                assert!((m.roughness(levels - 1, levels) - 1.0).abs() < 1e-15);
                for k in 0..levels {
                    let r = m.roughness(k, levels);
                    assert!((m.lod(r, levels) - k as f64).abs() < 1e-12, "{m:?} {levels} {k}");
                }
                // lod is monotone in r.
                let mut last = -1.0;
                for i in 0..=100 {
                    let l = m.lod(i as f64 / 100.0, levels);
                    assert!(l > last || (i == 0 && l == 0.0));
                    last = l;
                }
            }
        }
        // Filament's published values: lod = 4·r(2 − r) for a 5-level chain.
        assert!((RoughnessMapping::Filament.lod(0.5, 5) - 3.0).abs() < 1e-15);
        assert!((RoughnessMapping::Gltf.lod(0.5, 5) - 2.0).abs() < 1e-15);
    }

    #[test]
    fn roughness_radius_round_trips_and_clamps() {
        for kind in [RoughnessRadiusKind::Linear, RoughnessRadiusKind::Log] {
            let m = RoughnessRadius { kind, r_min: 0.18, rho_min: 0.15 };
            assert!((m.rho(0.18) - 1.0).abs() < 1e-15 && (m.rho(1.0) - 0.15).abs() < 1e-15);
            assert_eq!(m.rho(0.01), 1.0); // clamped to r_min
            assert_eq!(m.roughness(0.05), 1.0); // inside rho_min
            for i in 0..=50 {
                let r = 0.18 + 0.82 * i as f64 / 50.0;
                assert!((m.roughness(m.rho(r)) - r).abs() < 1e-12, "{kind:?} {r}");
            }
        }
    }

    #[test]
    fn bad_shapes_are_named() {
        assert_eq!(IblChain::check(256, IblLobe::Ggx, 10), Err(IblError::Levels { size: 256, levels: 10 }));
        assert!(IblChain::check(256, IblLobe::Ggx, 10).unwrap_err().to_string().contains("1 to 9 mip levels"));
        assert_eq!(IblChain::check(32, IblLobe::Lambertian, 3), Err(IblError::LambertianLevels(3)));
        assert_eq!(IblChain::check(0, IblLobe::Ggx, 1), Err(IblError::Size(0)));
        assert!(IblChain::check(256, IblLobe::Charlie, 9).is_ok());
    }
}

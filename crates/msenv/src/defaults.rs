//! The measured defaults of a bake, in one place (docs/PERFORMANCE.md says
//! how each was chosen). The CLI's options, the viewer's qualities and the
//! bindings all start from these.

use msenv_core::filter::Evaluation;
use msenv_core::layout::RadiusKind;

/// The embedded default environment (assets/sunset.hdr, CC0), so every
/// command works with no input.
pub const DEFAULT_ENV_NAME: &str = "sunset.hdr";
pub const DEFAULT_ENV: &[u8] = include_bytes!("../../../assets/sunset.hdr");

pub const CUBE_SIZE: usize = 256;
pub const CUBE_LEVELS: usize = 8;
pub const CUBE_S_MAX: f64 = 2048.0;
/// The Lambertian irradiance cube's face (`bake --lobe lambertian`): E/π
/// is a smooth function of the normal, and 32² faces sampled bilinearly
/// hold it (its error against the exact irradiance: `bench`, docs/PERFORMANCE.md).
pub const IRRADIANCE_SIZE: usize = 32;
pub const VOLUME_SIZE: usize = 128;
/// The GGX volume's outer shell holds r = 0.1486: the Phong volume's
/// sharpest lobe, s_max = 1024, as roughness by the one conversion
/// (`Shininess::perceptual`: r = 0.148634), rounded down so that s = 1024
/// itself is in the volume; a material converted from Phong to glTF keeps
/// its range (tested). Sharper materials blend the mirror into it
/// (`render::split_sum::specular`). α = 0.022 is 1.4 voxels of a 128³ outer
/// shell; with the fetch's sharpening the volume still meets the issue's
/// bar on all seven panoramas (measured at r_min 0.149 over r ∈ [0.149, 1]:
/// median 0.013–0.068 %, p99 0.14–1.48 %, mean 8-bit 0.013–0.075; 0.18,
/// the default until 2026-12-24, over [0.18, 1]: 0.012–0.067 %, 0.15–1.33 %,
/// 0.012–0.071). On courtyard, r = 0.15 and 0.17, which the blend held at
/// 5.2 and 2.2 % median, are read from shells at 0.43 and 0.09 % (`cargo run
/// --release -p msenv-io --example ggx_maps -- PANO.hdr 128 600 linear R_MIN
/// rows`, `R_MIN=0.15 … --example sharp_band`; docs/PERFORMANCE.md).
pub const GGX_VOLUME_R_MIN: f64 = 0.1486;
/// The GGX volume's roughness ↔ radius function, chosen by measurement
/// (courtyard, 128³, 300 queries, r uniform in [0.18, 1], against the exact
/// integral; `cargo run --release -p msenv-io --example ggx_maps`): linear
/// median 0.038 %, p99 0.59 %, mean 8-bit 0.036; log (`ln r / ln r_min`)
/// 0.062 %, 0.47 %, 0.048 (docs/PERFORMANCE.md, "GGX volume").
pub const GGX_VOLUME_RADIUS: msenv_core::ibl::RoughnessRadiusKind = msenv_core::ibl::RoughnessRadiusKind::Linear;
/// The GGX volume's radius of r = 1, its roughest shell, chosen by
/// measurement (128³ by rows, 1200 queries, r uniform in [0.18, 1], against
/// the exact integral; `RHO_MIN=… cargo run --release -p msenv-io --example
/// ggx_maps -- PANO.hdr 128 1200 linear 0.18 rows`, or `msenv bench --lobe
/// ggx --rho-min …`). The rough lobes' inner shells have few voxels around,
/// and a bright source crossing a rough lobe's horizon puts a kink in P(d)
/// that trilinear reads smear: at 0.15 the band r ∈ [0.79, 1] had p99 5.1 %
/// on colorful_studio_2k (the texel evaluation at the same queries: 0.20 %).
/// At 0.25 the median fell on all seven panoramas (e.g. courtyard 0.051 →
/// 0.037 %), colorful_studio_2k's p99 2.11 → 1.41 %, and the worst p99 of
/// the seven is 1.63 % (interior, 1.51 % at 0.15); 0.35 is no better
/// (docs/PERFORMANCE.md, "The GGX volume's ρ_min").
pub const GGX_VOLUME_RHO_MIN: f64 = 0.25;
pub const VOLUME_S_MAX: f64 = 1024.0;
pub const VOLUME_RHO_MIN: f64 = 0.15;
pub const VOLUME_RADIUS: RadiusKind = RadiusKind::Log;

/// Per layout: for the cube, error is dominated by the blend between levels
/// and the row kernels are 6× faster for the same error; for the volume,
/// spherical harmonics (`filter::harmonics`: each shell the exact
/// reference's sum, to 1e-7 of the lobe's peak, broad lobes to 1.5e-5 at
/// s = 2 and 2.5e-3 at s = 1): against the texel
/// evaluation, median 1.9–2.5× lower on the seven shared panoramas, p99
/// lower on six (studio: 1.86 against 1.73 %), and ~20× faster
/// (docs/PERFORMANCE.md, "The volume by spherical harmonics"). The texel
/// evaluation stays the reference evaluator, and the GPU's.
pub const CUBE_EVAL: Evaluation = Evaluation::RowKernels;
pub const VOLUME_EVAL: Evaluation = Evaluation::Harmonics;
/// The microfacet chains (GGX, Charlie, Lambertian): each level's lobe on
/// lat-long grids by row kernels (`Filter::kernel_map`) where that costs
/// less than evaluating its texels: 10–15× faster at 256² × 8, the median
/// error against the exact integral within 1–3× of the texel evaluation's
/// (docs/PERFORMANCE.md, "GGX by row kernels").
pub const IBL_CUBE_EVAL: Evaluation = Evaluation::RowKernels;
/// The GGX volume: kernel maps at shells one voxel of radius apart, each
/// voxel blended from its two shells (`IblVolume::bake`): 128³ in 0.71 s
/// against 17 s voxel by voxel, median 0.050 % against 0.038 % on courtyard
/// (docs/PERFORMANCE.md, "GGX by row kernels"); sharpened for the fetch
/// since 2026-12-24, 0.023 % ("The GGX volume sharpened for its fetch").
pub const IBL_VOLUME_EVAL: Evaluation = Evaluation::RowKernels;

/// The viewer's draft quality: a 128² cube chain of 8 levels, a 64³ volume,
/// the draft filter (interactive re-bakes).
pub const DRAFT_CUBE_SIZE: usize = 128;
pub const DRAFT_VOLUME_SIZE: usize = 64;

#[cfg(test)]
mod tests {
    /// The GGX volume's sharpest roughness is the Phong volume's sharpest
    /// shininess through the one conversion, rounded down (so that s_max
    /// itself is in the volume, not blended).
    #[test]
    fn the_ggx_volume_holds_the_phong_volumes_range() {
        let r = msenv_core::shininess::Shininess(super::VOLUME_S_MAX).perceptual().0;
        assert!(super::GGX_VOLUME_R_MIN <= r && r - super::GGX_VOLUME_R_MIN < 1e-4, "s_max {} is r = {r}", super::VOLUME_S_MAX);
    }
}

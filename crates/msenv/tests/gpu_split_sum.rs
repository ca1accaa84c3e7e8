//! The split sum's maps baked on the GPU (`split_sum_maps` with a baker)
//! against the CPU's texel evaluation of the same maps. Runs on any wgpu adapter
//! (llvmpipe's GL or lavapipe in CI); without one it says SKIPPED, unless
//! MSENV_REQUIRE_GPU=1.

use msenv::Layouts;
use msenv::scene::{GgxMap, split_sum_maps};
use msenv_core::dir;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::ibl::{IblChain, IblLobe, IblVolume, RoughnessMapping};
use msenv_core::image::Image;
use msenv_core::progress::NoProgress;

/// Median and 99th percentile of |a − b| / max(|b|, 1e-3) over every
/// channel of the texels where `b` is not 0 (a volume's voxels beyond the
/// reach of a fetch are 0 on both sides).
fn rel_stats(a: &[[f32; 3]], b: &[[f32; 3]]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let mut r: Vec<f64> =
        a.iter().zip(b).filter(|(_, q)| q[1] > 0.0).flat_map(|(p, q)| (0..3).map(move |c| ((p[c] - q[c]).abs() / q[c].abs().max(1e-3)) as f64)).collect();
    assert!(r.len() * 3 > a.len(), "most texels are lit");
    r.sort_by(f64::total_cmp);
    (r[r.len() / 2], r[r.len() * 99 / 100])
}

#[test]
fn split_sum_maps_bake_on_the_gpu_as_the_cpu_texel_evaluation() {
    let gpu = match msenv_gpu::Gpu::new() {
        Ok(g) => g,
        Err(e) => {
            assert!(!std::env::var("MSENV_REQUIRE_GPU").is_ok_and(|v| v == "1"), "MSENV_REQUIRE_GPU=1 but {e}");
            eprintln!("SKIPPED: no GPU adapter ({e})");
            return;
        }
    };
    let baker = msenv_gpu::bake::GpuBaker::new(&gpu).unwrap();
    let sun = msenv_core::DVec3::new(0.3, 0.5, -0.8).normalize();
    let ll = Image::from_fn(128, 64, |x, y| {
        let d = dir::latlong_texel_dir(x, y, 128, 64);
        let s = if d.dot(sun) > 0.99 { 30.0 } else { 0.0 };
        [(0.4 + 0.6 * d.y.max(0.0) + s) as f32, (0.5 + 0.3 * d.x.abs() + s) as f32, (0.7 + 0.2 * d.z + s) as f32]
    });
    let g = split_sum_maps(&ll, Layouts::Volume, Quality::Draft, Some(&baker), 0.0, &msenv::NoBars).unwrap();
    let filter = Filter::new(&ll, Quality::Draft.params());
    let GgxMap::Volume(v) = &g.specular else { panic!("a volume was asked for") };
    let cpu = IblVolume::bake(&filter, v.size, IblLobe::Ggx, v.radius, Evaluation::TexelCentres, &NoProgress).unwrap();
    let (m, p99) = rel_stats(&v.data, &cpu.data);
    eprintln!("GGX volume {}³: median {m:.2e}, p99 {p99:.2e}", v.size);
    assert!(m <= 1e-3 && p99 <= 1e-2, "GGX volume: median relative difference {m}, p99 {p99}");
    let irr = IblChain::bake(&filter, g.irradiance.size, IblLobe::Lambertian, RoughnessMapping::Gltf, 1, Evaluation::TexelCentres, &NoProgress).unwrap();
    let (m, p99) = rel_stats(&g.irradiance.levels[0], &irr.levels[0]);
    assert!(m <= 1e-3 && p99 <= 1e-2, "irradiance: median relative difference {m}, p99 {p99}");
}

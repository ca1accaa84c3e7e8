//! Criterion benchmarks of the bake's parts on a synthetic 1024×512 sky with
//! a sun (no files needed). `msenv bench` measures whole bakes of real
//! panoramas; these isolate the kernel, the pyramid and the reference.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use msenv_core::dir;
use msenv_core::env::Environment;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, LevelMap, RadiusKind, RadiusMap, Volume};
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::DVec3;
use std::hint::black_box;

fn sky(w: usize, h: usize) -> Image {
    let sun = DVec3::new(0.4, 0.6, -0.7).normalize();
    Image::from_fn(w, h, |x, y| {
        let d = dir::latlong_texel_dir(x, y, w, h);
        let base = 0.3 + 0.7 * d.y.max(0.0) + 0.2 * (3.0 * d.x).sin().abs();
        let s = if d.dot(sun) > 0.9995 { 30000.0 } else { 0.0 };
        [(base * 0.8 + s) as f32, (base + s) as f32, (base * 1.3 + s) as f32]
    })
}

fn benches(c: &mut Criterion) {
    let im = sky(1024, 512);
    let f = Filter::new(&im, Quality::Default.params());
    let mut g = c.benchmark_group("filter_eval");
    for s in [4.0, 64.0, 1024.0] {
        let mut rng = SplitMix64(1);
        let dirs: Vec<DVec3> = (0..64).map(|_| rng.unit_vector()).collect();
        g.bench_with_input(BenchmarkId::from_parameter(s), &s, |b, &s| {
            b.iter(|| dirs.iter().map(|&d| f.eval(d, s)[1]).sum::<f32>())
        });
    }
    g.finish();
    c.bench_function("pyramid_1024x512", |b| b.iter(|| Filter::new(black_box(&im), Quality::Default.params())));
    // The row map at the 256² chain's two sharpest levels (s = 2048 reads the
    // 1024×512 level, s = 575 the 512×256 one): direct row kernels, FFT
    // polar rows and, on AVX2 CPUs, separable rows.
    let mut g = c.benchmark_group("latlong_map");
    g.sample_size(20);
    for s in [2048.0, 575.0] {
        g.bench_with_input(BenchmarkId::from_parameter(s), &s, |b, &s| b.iter(|| f.latlong_map(black_box(s))));
    }
    g.finish();
    let mut g = c.benchmark_group("bake");
    g.sample_size(10);
    // The issue-14 target's chain: 1024×512 → 256² × 8 levels (filter only).
    g.bench_function("cube_256x8_smax2048_rows", |b| {
        b.iter(|| CubeChain::bake(&f, 256, LevelMap::resolution_matched(256, 8, 2048.0), Evaluation::RowKernels, &NoProgress))
    });
    for ev in [Evaluation::TexelCentres, Evaluation::RowKernels] {
        g.bench_function(format!("cube_64x6_smax256_{}", ev.name()), |b| {
            b.iter(|| CubeChain::bake(&f, 64, LevelMap::resolution_matched(64, 6, 256.0), ev, &NoProgress))
        });
        g.bench_function(format!("volume_32_smax256_{}", ev.name()), |b| {
            b.iter(|| Volume::bake(&f, 32, RadiusMap { kind: RadiusKind::Log, s_max: 256.0, rho_min: 0.15 }, ev, &NoProgress))
        });
    }
    g.finish();
    let env = Environment::LatLong(sky(256, 128));
    let r = ExactReference::new(&env);
    c.bench_function("exact_reference_256x128_query", |b| b.iter(|| r.eval(black_box(DVec3::new(0.2, 0.5, -0.8)), 100.0)));
}

criterion_group!(all, benches);
criterion_main!(all);

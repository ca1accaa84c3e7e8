//! Criterion benchmarks of the GPU-exact CPU samplers (`Volume::sample`,
//! `CubeChain::sample`, and `Map::sample_many` for a block of queries) on
//! 10⁶ random queries, one thread: what
//! `Map::sample`, `msenv probe` and the Python package's `Map.sample` cost
//! per query. The maps hold synthetic texels of the default sizes (128³ and
//! 256² × 8); the cost does not depend on their values. `volume_16_in_cache`
//! reads a 16³ volume that stays in L1: the arithmetic alone, without the
//! cache misses of random directions in a 25 MB volume.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use msenv_core::layout::{CubeChain, LevelMap, Map, RadiusKind, RadiusMap, Volume};
use msenv_core::rng::SplitMix64;
use msenv_core::DVec3;

fn texels(n: usize, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = SplitMix64(seed);
    (0..n).map(|_| [rng.next_f64() as f32, rng.next_f64() as f32, rng.next_f64() as f32]).collect()
}

fn queries(n: usize) -> Vec<(DVec3, f64)> {
    let mut rng = SplitMix64(7);
    (0..n).map(|_| (rng.unit_vector(), (rng.next_f64() * 2048f64.ln()).exp())).collect()
}

fn benches(c: &mut Criterion) {
    let q = queries(1_000_000);
    let vol = Volume { size: 128, map: RadiusMap { kind: RadiusKind::Log, s_max: 1024.0, rho_min: 0.15 }, data: texels(128 * 128 * 128, 1) };
    let map = LevelMap::resolution_matched(256, 8, 2048.0);
    let cube = CubeChain { size: 256, map, levels: (0..8).map(|k| texels(6 * (256usize >> k).pow(2), k as u64)).collect() };
    let mut g = c.benchmark_group("sample_1e6_random");
    g.sample_size(10);
    g.throughput(Throughput::Elements(q.len() as u64));
    g.bench_function("volume_128", |b| b.iter(|| q.iter().map(|&(d, s)| vol.sample(d, s)[1]).sum::<f32>()));
    let small = Volume { size: 16, map: vol.map, data: texels(16 * 16 * 16, 1) };
    g.bench_function("volume_16_in_cache", |b| b.iter(|| q.iter().map(|&(d, s)| small.sample(d, s)[1]).sum::<f32>()));
    g.bench_function("cube_256x8", |b| b.iter(|| q.iter().map(|&(d, s)| cube.sample(d, s)[1]).sum::<f32>()));
    let mut out = vec![[0.0f32; 3]; q.len()];
    let sampler = cube.sampler();
    g.bench_function("cube_256x8_padded_sampler", |b| {
        b.iter(|| {
            sampler.sample_many(|i| q[i], &mut out);
            out[0][1]
        })
    });
    for (name, map) in [("volume_128_many", Map::Volume(vol)), ("cube_256x8_many", Map::Cube(cube))] {
        g.bench_function(name, |b| {
            b.iter(|| {
                map.sample_many(|i| q[i], &mut out);
                out[0][1]
            })
        });
    }
    g.finish();
}

criterion_group!(all, benches);
criterion_main!(all);

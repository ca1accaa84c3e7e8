//! Time the row-kernel lat-long maps level by level for a cube chain (128²
//! unless SIZE says otherwise), each stored level (`CubeChain::bake_level`:
//! map, resampling, fit), then the whole chain and the pyramid: the figures
//! of docs/PERFORMANCE.md, "CPU bake-seq" and "Separable rows, a parallel
//! pyramid and a parallel encode".
//! `[RAYON_NUM_THREADS=1] cargo run --release -p msenv-io --example rows -- FRAME.exr [SIZE]`
//! (the same file, copied into an older checkout, times that version: it uses
//! only `Filter::new`, `Filter::latlong_map`, `LevelMap` and `CubeChain`).
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::layout::{CubeChain, LevelMap};
use std::time::Instant;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: rows PANORAMA [SIZE]");
        std::process::exit(2);
    };
    let im = match msenv_io::load::load_image(std::path::Path::new(&path), 1 << 28) {
        Ok(im) => im,
        Err(e) => {
            eprintln!("rows: {e}");
            std::process::exit(1);
        }
    };
    let size: usize = std::env::args().nth(2).map_or(128, |s| s.parse().expect("SIZE is a face size"));
    // Median of nine pyramids (`Filter::new`).
    let mut times: Vec<f64> = (0..9)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(Filter::new(&im, Quality::Default.params()));
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    println!("pyramid (Filter::new): {:.2} ms", times[4] * 1e3);
    let f = Filter::new(&im, Quality::Default.params());
    let map = LevelMap::resolution_matched(size, 8, 2048.0);
    for k in 0..map.levels {
        let s = map.shininess(k);
        // Best of three.
        let mut best = f64::INFINITY;
        let mut map_dims = (0, 0);
        for _ in 0..3 {
            let t = Instant::now();
            let m = f.latlong_map(s);
            best = best.min(t.elapsed().as_secs_f64());
            map_dims = (m.image.width, m.image.height);
        }
        // The stored level (map, resampling onto the faces, fit), median of nine.
        let n = (size >> k).max(1);
        let mut times: Vec<f64> = (0..9)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(CubeChain::bake_level(&f, n, s, Evaluation::RowKernels, &msenv_core::progress::NoProgress));
                t.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!("level {k}: s = {s:9.3}, map {}×{} in {:7.2} ms; stored {n}² level in {:7.2} ms", map_dims.0, map_dims.1, best * 1e3, times[4] * 1e3);
    }
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        std::hint::black_box(CubeChain::bake(&f, size, map, Evaluation::RowKernels, &msenv_core::progress::NoProgress));
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("whole {size}² chain (maps, polar caps, resampling, fits): {:.1} ms", best * 1e3);
}

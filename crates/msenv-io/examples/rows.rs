//! Time the row-kernel lat-long maps level by level for a 128² cube chain,
//! then the whole chain: the figures of docs/PERFORMANCE.md, "CPU bake-seq".
//! `RAYON_NUM_THREADS=1 cargo run --release -p msenv-io --example rows -- FRAME.exr`
//! (the same file, copied into an older checkout, times that version: it uses
//! only `Filter::latlong_map`, `LevelMap` and `CubeChain::bake`).
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::layout::{CubeChain, LevelMap};
use std::time::Instant;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: rows PANORAMA");
        std::process::exit(2);
    };
    let im = match msenv_io::load::load_image(std::path::Path::new(&path), 1 << 28) {
        Ok(im) => im,
        Err(e) => {
            eprintln!("rows: {e}");
            std::process::exit(1);
        }
    };
    let f = Filter::new(&im, Quality::Default.params());
    let map = LevelMap::resolution_matched(128, 8, 2048.0);
    for k in 0..map.levels {
        let s = map.shininess(k);
        // Best of three.
        let mut best = f64::INFINITY;
        let mut size = (0, 0);
        for _ in 0..3 {
            let t = Instant::now();
            let m = f.latlong_map(s);
            best = best.min(t.elapsed().as_secs_f64());
            size = (m.image.width, m.image.height);
        }
        println!("level {k}: s = {s:9.3}, map {}×{} in {:7.2} ms", size.0, size.1, best * 1e3);
    }
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        std::hint::black_box(CubeChain::bake(&f, 128, map, Evaluation::RowKernels, &msenv_core::progress::NoProgress));
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("whole 128² chain (maps, polar caps, resampling): {:.1} ms", best * 1e3);
}

//! The default 256² × 8 cube chain (row kernels) against the exact
//! reference at each level's own shininess, inside the polar caps (where
//! `latlong_map` computes rows by FFT, and earlier versions evaluated texels
//! directly) and outside them: docs/PERFORMANCE.md, "Polar rows by FFT".
//! `cargo run --release -p msenv-io --example polar -- PANORAMA…`
//! (it uses only `CubeChain::bake`, `Filter::polar_cap` and
//! `ExactReference`, so the same file times and measures an older checkout).
use msenv_core::cube_fit;
use msenv_core::dir::cube_texel_dir;
use msenv_core::env::Environment;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::layout::{CubeChain, LevelMap};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use std::time::Instant;

fn main() {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    if paths.is_empty() {
        eprintln!("usage: polar PANORAMA…");
        std::process::exit(2);
    }
    println!("| panorama | chain (s) | polar: median / p99 rel. | elsewhere: median / p99 rel. |");
    println!("| --- | ---: | --- | --- |");
    for path in paths {
        let im = match msenv_io::load::load_image(std::path::Path::new(&path), 1 << 28) {
            Ok(im) => im,
            Err(e) => {
                eprintln!("polar: {e}");
                std::process::exit(1);
            }
        };
        let f = Filter::new(&im, Quality::Default.params());
        let map = LevelMap::resolution_matched(256, 8, 2048.0);
        let mut best = f64::INFINITY;
        let mut chain = None;
        for _ in 0..3 {
            let t = Instant::now();
            chain = Some(CubeChain::bake(&f, 256, map, Evaluation::RowKernels, &msenv_core::progress::NoProgress));
            best = best.min(t.elapsed().as_secs_f64());
        }
        let chain = chain.unwrap();
        let env = Environment::LatLong(im.clone());
        let exact = ExactReference::new(&env);
        let (mut polar, mut rest) = (vec![], vec![]);
        let mut rng = SplitMix64(7);
        // Levels with faces over 16² (smaller ones are evaluated directly)
        // and a polar cap.
        for k in 0..map.levels {
            let n = chain.level_size(k);
            if n <= 16 {
                continue;
            }
            let s = map.shininess(k);
            // Broad lobes have no polar cap: every row is direct there.
            if f.polar_cap(s) == 0.0 {
                continue;
            }
            let cap = f.polar_cap(s).cos();
            // The rows' values at the texel centres (a chain stores its
            // levels of `cube_fit::FIT_FACE` and less fitted to the fetch).
            let values = if cube_fit::field_size(n).is_some() { CubeChain::centre_values(&f, n, s, Evaluation::RowKernels, &msenv_core::progress::NoProgress) } else { chain.levels[k].clone() };
            let (mut np, mut nr) = (0, 0);
            while np < 150 || nr < 150 {
                let t = (rng.next_u64() % (6 * n * n) as u64) as usize;
                let (face, j, i) = (t / (n * n), (t / n) % n, t % n);
                let d = cube_texel_dir(face, i, j, n);
                let is_polar = d.y.abs() > cap;
                if (is_polar && np >= 150) || (!is_polar && nr >= 150) {
                    continue;
                }
                let e = relative_error(values[t].map(|v| v as f64), exact.eval(d, s));
                if is_polar {
                    polar.push(e);
                    np += 1;
                } else {
                    rest.push(e);
                    nr += 1;
                }
            }
        }
        let name = std::path::Path::new(&path).file_name().unwrap().to_string_lossy().into_owned();
        println!(
            "| {name} | {best:.3} | {:.4} % / {:.3} % | {:.4} % / {:.3} % |",
            100.0 * quantile(&polar, 0.5),
            100.0 * quantile(&polar, 0.99),
            100.0 * quantile(&rest, 0.5),
            100.0 * quantile(&rest, 0.99)
        );
    }
}

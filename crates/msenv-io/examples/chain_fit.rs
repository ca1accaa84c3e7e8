//! The cube chains with their coarse levels' texels fitted to the fetch
//! (`cube_fit`) against point values at the texel centres: the error at
//! each level's own s or r against the exact reference (between levels:
//! `msenv bench`). With the library's q and iterations the fit is the one
//! the bake stores; other values refit from the point values.
//! `cargo run --release -p msenv-io --example chain_fit -- PANORAMA [phong|ggx] [max face fitted] [q] [iterations] [queries]`
//! (env TIMING=1: each fitted level's point values, field and fit timed).
use msenv_core::cube_fit;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::ibl::{IblChain, IblLobe, RoughnessMapping};
use msenv_core::layout::{CubeChain, LevelMap};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let l = msenv_io::load::load_environment(&[PathBuf::from(&args[1])], &Default::default()).unwrap();
    let ggx = args.get(2).is_some_and(|s| s == "ggx");
    let max_face: usize = args.get(3).map_or(32, |s| s.parse().unwrap());
    // Defaults: the library's fit.
    let q: usize = args.get(4).map_or(cube_fit::FIT_SUBSAMPLES, |s| s.parse().unwrap());
    let iters: usize = args.get(5).map_or(cube_fit::FIT_ITERATIONS, |s| s.parse().unwrap());
    let nq: usize = args.get(6).map_or(1400, |s| s.parse().unwrap());
    let ll = l.env.to_latlong();
    let f = Filter::new(&ll, Quality::Default.params());
    let f = &f;
    let r = ExactReference::new(&l.env);
    let r = &r;
    let size = 256;
    let levels = 8;
    // Per level: the point values (every level at its texel centres, the
    // chain before the fit), whether the level is filtered (GGX's level 0
    // is the source), the exact reference at the level's s or r, and the
    // chain's sampler at a level.
    type Exact<'a> = Box<dyn Fn(glam::DVec3) -> [f64; 3] + Sync + 'a>;
    let map = LevelMap::resolution_matched(size, levels, 2048.0);
    let kernels: Vec<_> = (0..levels).map(|k| IblChain::level_kernel(IblLobe::Ggx, RoughnessMapping::Gltf, k, levels)).collect();
    let (point, filtered, exacts): (Vec<Vec<[f32; 3]>>, Vec<bool>, Vec<Exact>) = if ggx {
        let source = ll.clone();
        let point = (0..levels)
            .map(|k| match &kernels[k] {
                Some(kr) => IblChain::centre_values(f, kr, (size >> k).max(1), Evaluation::RowKernels, &NoProgress),
                None => IblChain::source_level(&source, (size >> k).max(1)),
            })
            .collect();
        let exacts = kernels.iter().map(|kr| Box::new(move |d| kr.as_ref().map_or([0.0; 3], |kr| r.eval_kernel(d, kr))) as Exact).collect();
        (point, kernels.iter().map(Option::is_some).collect(), exacts)
    } else {
        let point = (0..levels).map(|k| CubeChain::centre_values(f, (size >> k).max(1), map.shininess(k), Evaluation::RowKernels, &NoProgress)).collect();
        let exacts = (0..levels)
            .map(|k| {
                let s = map.shininess(k);
                Box::new(move |d| r.eval(d, s)) as Exact
            })
            .collect();
        (point, vec![true; levels], exacts)
    };
    let sample_at = |lv: &[Vec<[f32; 3]>], d: glam::DVec3, k: usize| msenv_core::layout::sample_chain_lod(lv, size, d, k as f64);
    // `point`: every level at its texel centres (the chain before the fit);
    // `fitted`: the chain as the library bakes it, or refitted here with
    // another q and iteration count.
    let t = Instant::now();
    let mut fitted = point.clone();
    for k in 0..levels {
        let n = (size >> k).max(1);
        if !filtered[k] || n > max_face {
            continue;
        }
        let values: Vec<[f32; 3]> = if ggx {
            let kr = IblChain::level_kernel(IblLobe::Ggx, RoughnessMapping::Gltf, k, levels).unwrap();
            IblChain::centre_values(f, &kr, q * n, Evaluation::RowKernels, &NoProgress)
        } else {
            CubeChain::centre_values(f, q * n, map.shininess(k), Evaluation::RowKernels, &NoProgress)
        };
        fitted[k] = if q == cube_fit::FIT_SUBSAMPLES && iters == cube_fit::FIT_ITERATIONS {
            cube_fit::fit_from_field(n, &values)
        } else {
            cube_fit::fit_level(n, q, &values, &point[k], iters)
        };
    }
    println!("{}: {} chain, levels ≤ {max_face}² fitted with q = {q}, {iters} iterations, in {:.3} s (field and fit)", l.source, if ggx { "ggx" } else { "phong" }, t.elapsed().as_secs_f64());
    if std::env::var("TIMING").is_ok() {
        // Per fitted level: its point values, its field at 2n, the fit (median of 9).
        let med = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        for (k, _) in filtered.iter().enumerate().filter(|(k, f)| **f && (size >> k).max(1) <= max_face) {
            let n = (size >> k).max(1);
            let time = |m: usize| {
                med((0..9)
                    .map(|_| {
                        let t = Instant::now();
                        if ggx {
                            let kr = IblChain::level_kernel(IblLobe::Ggx, RoughnessMapping::Gltf, k, levels).unwrap();
                            IblChain::centre_values(f, &kr, m, Evaluation::RowKernels, &NoProgress);
                        } else {
                            CubeChain::centre_values(f, m, map.shininess(k), Evaluation::RowKernels, &NoProgress);
                        }
                        t.elapsed().as_secs_f64()
                    })
                    .collect())
            };
            let field = if ggx {
                IblChain::centre_values(f, &IblChain::level_kernel(IblLobe::Ggx, RoughnessMapping::Gltf, k, levels).unwrap(), 2 * n, Evaluation::RowKernels, &NoProgress)
            } else {
                CubeChain::centre_values(f, 2 * n, map.shininess(k), Evaluation::RowKernels, &NoProgress)
            };
            let tf = med((0..9)
                .map(|_| {
                    let t = Instant::now();
                    cube_fit::fit_from_field(n, &field);
                    t.elapsed().as_secs_f64()
                })
                .collect());
            println!("  level {k} ({n}²): point values {:.2} ms, field at {}² {:.2} ms, fit {:.2} ms", 1e3 * time(n), 2 * n, 1e3 * time(2 * n), 1e3 * tf);
        }
    }
    let mut rng = SplitMix64(23);
    let (mut all_p, mut all_f) = (vec![], vec![]);
    for k in 0..levels {
        if !filtered[k] {
            continue;
        }
        let ds: Vec<_> = (0..(nq / 7).max(20)).map(|_| rng.unit_vector()).collect();
        let e: Vec<(f64, f64)> = ds
            .par_iter()
            .map(|&d| {
                let x = exacts[k](d);
                let p = relative_error(sample_at(&point, d, k).map(|v| v as f64), x);
                let q = relative_error(sample_at(&fitted, d, k).map(|v| v as f64), x);
                (p, q)
            })
            .collect();
        let (ep, ef): (Vec<f64>, Vec<f64>) = e.into_iter().unzip();
        println!(
            "  level {k} ({}² faces): point median {:.3}% p99 {:.2}%  | fitted median {:.3}% p99 {:.2}%",
            (size >> k).max(1),
            100.0 * quantile(&ep, 0.5),
            100.0 * quantile(&ep, 0.99),
            100.0 * quantile(&ef, 0.5),
            100.0 * quantile(&ef, 0.99)
        );
        all_p.extend(ep);
        all_f.extend(ef);
    }
    println!("  every level at its own s/r: point median {:.3}% p99 {:.2}% | fitted median {:.3}% p99 {:.2}%", 100.0 * quantile(&all_p, 0.5), 100.0 * quantile(&all_p, 0.99), 100.0 * quantile(&all_f, 0.5), 100.0 * quantile(&all_f, 0.99));
}

//! The microfacet chain by row kernels (`Filter::kernel_map`) against the
//! texel evaluation, both against the exact prefilter integral at random
//! texels of each level (values at the texel centres, before the chain's fit
//! of its coarse levels to the fetch), with the bake time of each whole chain
//! (the fit included since 2026-12-21) and of each level's map.
//! `cargo run --release -p msenv-io --example ggx_rows -- PANORAMA [ggx|charlie|lambertian] [size] [levels] [texels per level]`
use msenv_core::dir::cube_texel_dir;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::ibl::{IblChain, IblLobe, RoughnessMapping};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::microfacet::PerceptualRoughness;
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let l = msenv_io::load::load_environment(&[PathBuf::from(&args[1])], &Default::default()).unwrap();
    let lobe = IblLobe::from_name(args.get(2).map_or("ggx", |s| s.as_str())).expect("ggx, charlie or lambertian");
    let size: usize = args.get(3).map_or(256, |s| s.parse().unwrap());
    let levels: usize = args.get(4).map_or(if lobe == IblLobe::Lambertian { 1 } else { 8 }, |s| s.parse().unwrap());
    let nq: usize = args.get(5).map_or(300, |s| s.parse().unwrap());
    let mut params = Quality::Default.params();
    if let Some(k) = std::env::var("TPS").ok().and_then(|v| v.parse().ok()) {
        params.texels_per_sigma = k;
    }
    let f = Filter::new(&l.env.to_latlong(), params);
    let time = |eval: Evaluation| {
        let mut best = f64::INFINITY;
        let mut chain = None;
        for _ in 0..3 {
            let t = Instant::now();
            chain = Some(IblChain::bake(&f, size, lobe, RoughnessMapping::Gltf, levels, eval, &NoProgress).unwrap());
            best = best.min(t.elapsed().as_secs_f64());
        }
        (chain.unwrap(), best)
    };
    let (texel, t_texel) = time(Evaluation::TexelCentres);
    let (rows, t_rows) = time(Evaluation::RowKernels);
    println!("{} {size}² × {levels}: texel {t_texel:.3} s, rows {t_rows:.3} s ({:.1}×), best of 3", lobe.name(), t_texel / t_rows);
    let exact = ExactReference::new(&l.env);
    let mut rng = SplitMix64(11);
    for k in 0..levels {
        let n = (size >> k).max(1);
        let r = texel.roughness(k);
        let kernel = if lobe == IblLobe::Lambertian {
            msenv_core::filter::Kernel::Lambert
        } else if r > 0.0 {
            lobe.kernel(PerceptualRoughness(r)).unwrap()
        } else {
            continue;
        };
        let x_min = f.truncation_cos(&kernel);
        let t = Instant::now();
        let map = f.kernel_map(&kernel);
        let t_map = t.elapsed().as_secs_f64();
        let pays = f.kernel_map_pays(&kernel, x_min, 6 * n * n);
        let t = Instant::now();
        let texels: Vec<usize> = (0..6 * n * n).collect();
        let by_texel: Vec<[f32; 3]> = texels.par_iter().map(|&i| f.eval_kernel_cut(cube_texel_dir(i / (n * n), i % n, (i / n) % n, n), &kernel, x_min)).collect();
        let t_texel = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let by_map: Vec<[f32; 3]> = texels.par_iter().map(|&i| map.sample(cube_texel_dir(i / (n * n), i % n, (i / n) % n, n)).unwrap()).collect();
        let t_sample = t.elapsed().as_secs_f64();
        std::hint::black_box(&by_map);
        let mut et = vec![];
        let mut er = vec![];
        for _ in 0..nq {
            let i = (rng.next_f64() * (6 * n * n) as f64) as usize % (6 * n * n);
            let (face, j, col) = (i / (n * n), (i / n) % n, i % n);
            let d = cube_texel_dir(face, col, j, n);
            let e = exact.eval_kernel(d, &kernel);
            // The texel evaluation's own error: its value at the centre (the
            // chain's coarse levels store texels fitted to the fetch instead).
            et.push(relative_error(by_texel[i].map(|v| v as f64), e));
            er.push(relative_error(map.sample(d).unwrap().map(|v| v as f64), e));
        }
        println!(
            "level {k} r {r:.3} {n}²: texel median {:.4}% p99 {:.3}% | map median {:.4}% p99 {:.3}% | map {t_map:.3} s + sampled {t_sample:.3} s, texels {t_texel:.3} s, {:.1} MB, used: {pays}",
            100.0 * quantile(&et, 0.5),
            100.0 * quantile(&et, 0.99),
            100.0 * quantile(&er, 0.5),
            100.0 * quantile(&er, 0.99),
            map.bytes() as f64 / 1e6
        );
    }
    std::hint::black_box(rows);
}

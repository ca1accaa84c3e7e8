//! How far the split sum is from the full GGX integral, by roughness and
//! N·V, and how much the map adds: for random surface points (N uniform, V
//! at a given N·V), metal (F0 = 1) and dielectric (F0 = 0.04):
//! - split sum (exact P, exact DFG) vs the full GGX integral — the split
//!   sum's own error;
//! - the GGX chain's P (256² × 8, sampled as a GPU does) in the split sum
//!   vs the exact split sum — the map's error.
//!
//! `cargo run --release -p msenv-io --example split_sum -- PANORAMA [queries per cell]`
use msenv_core::filter::{Filter, Kernel, Quality};
use msenv_core::ibl::{IblChain, IblLobe, RoughnessMapping};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::microfacet::reference::{reflect, split_sum, MicrofacetReference};
use msenv_core::microfacet::PerceptualRoughness;
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::DVec3;
use rayon::prelude::*;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let l = msenv_io::load::load_environment(&[PathBuf::from(&args[1])], &Default::default()).unwrap();
    let per: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(24);
    let ll = l.env.to_latlong();
    let f = Filter::new(&ll, Quality::Default.params());
    let chain = IblChain::bake(&f, 256, IblLobe::Ggx, RoughnessMapping::Gltf, 8, msenv_core::filter::Evaluation::RowKernels, &NoProgress).unwrap();
    let full = MicrofacetReference::new(&l.env);
    let exact = ExactReference::new(&l.env);
    let rough = [0.2, 0.4, 0.6, 0.8, 1.0];
    let mus: [f64; 5] = [0.05, 0.2, 0.4, 0.7, 1.0];
    println!("{}: split sum (exact parts) vs full GGX, median relative error [metal F0=1 | dielectric F0=0.04]; map (chain) vs exact split sum", l.source);
    print!("{:>8}", "r \\ N·V");
    for mu in mus {
        print!("  {:>17}", format!("{mu}"));
    }
    println!("  {:>12}", "map (F0=1)");
    for &r in &rough {
        print!("{r:>8}");
        let mut map_err = vec![];
        for (ci, &mu) in mus.iter().enumerate() {
            let queries: Vec<(DVec3, DVec3)> = {
                let mut rng = SplitMix64(1000 + ci as u64 + (r * 100.0) as u64 * 17);
                (0..per)
                    .map(|_| {
                        let n = rng.unit_vector();
                        let (t, b) = msenv_core::dir::orthonormal_basis(n);
                        let phi = 2.0 * std::f64::consts::PI * rng.next_f64();
                        let s = (1.0 - mu * mu).max(0.0).sqrt();
                        (n, (mu * n + s * (phi.cos() * t + phi.sin() * b)).normalize())
                    })
                    .collect()
            };
            let pr = PerceptualRoughness(r);
            let kernel = Kernel::ggx(pr.alpha()).unwrap();
            let rows: Vec<(f64, f64, f64)> = queries
                .par_iter()
                .map(|&(n, v)| {
                    let mu = n.dot(v).clamp(1e-6, 1.0);
                    let rr = reflect(n, v);
                    let p = exact.eval_kernel(rr, &kernel);
                    let (m1, m2) = (full.ggx_specular(n, v, pr, [1.0; 3]).unwrap(), full.ggx_specular(n, v, pr, [0.04; 3]).unwrap());
                    let (s1, s2) = (split_sum(p, mu, pr, [1.0; 3]).unwrap(), split_sum(p, mu, pr, [0.04; 3]).unwrap());
                    let pm = chain.sample(rr, r).map(|x| x as f64);
                    let sm = split_sum(pm, mu, pr, [1.0; 3]).unwrap();
                    (relative_error(s1, m1), relative_error(s2, m2), relative_error(sm, s1))
                })
                .collect();
            let e1: Vec<f64> = rows.iter().map(|r| r.0).collect();
            let e2: Vec<f64> = rows.iter().map(|r| r.1).collect();
            map_err.extend(rows.iter().map(|r| r.2));
            print!("  {:>17}", format!("{:.1}% | {:.1}%", 100.0 * quantile(&e1, 0.5), 100.0 * quantile(&e2, 0.5)));
        }
        println!("  {:>12}", format!("{:.2}%", 100.0 * quantile(&map_err, 0.5)));
    }
}

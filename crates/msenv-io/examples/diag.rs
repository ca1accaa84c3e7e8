//! Error breakdown of the bake against the exact reference: the filter alone,
//! the cube at its own levels' shininess, the layouts at any shininess.
//! `cargo run --release -p msenv-io --example diag -- PANORAMA [k] [tol] [queries]`
//! (env: EVAL=rows, RHO_KIND=log|sqrt, RHO_MIN, NO_CUBE, UNIT7).
use msenv_core::filter::{Evaluation, Filter, FilterParams};
use msenv_core::layout::{CubeChain, LevelMap, RadiusKind, RadiusMap, Volume};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use std::path::PathBuf;

fn stats(name: &str, e: &[f64]) {
    println!("  {name:<28} median {:.4}%  p99 {:.3}%  max {:.2}%", 100.0 * quantile(e, 0.5), 100.0 * quantile(e, 0.99), 100.0 * quantile(e, 1.0));
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = PathBuf::from(&args[1]);
    let k: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(2.5);
    let tol: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(1e-3);
    let nq: usize = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(300);
    let ev = if std::env::var("EVAL").as_deref() == Ok("rows") { Evaluation::RowKernels } else { Evaluation::TexelCentres };
    let l = msenv_io::load::load_environment(&[path], &Default::default()).unwrap();
    let ll = l.env.to_latlong();
    let t = std::time::Instant::now();
    let f = Filter::new(&ll, FilterParams { texels_per_sigma: k, truncation_tolerance: tol });
    println!("{} k={k} tol={tol} eps={:.2e}", l.source, f.energy_dropped);
    let r = ExactReference::new(&l.env);
    let cm = if std::env::var("UNIT7").is_ok() { LevelMap::new(2048.0, 1.0, 8) } else { LevelMap::resolution_matched(256, 8, 2048.0) };
    let chain = if std::env::var("NO_CUBE").is_ok() { CubeChain::bake(&f, 4, LevelMap::resolution_matched(4, 3, 2048.0), ev, &NoProgress) } else { CubeChain::bake(&f, 256, cm, ev, &NoProgress) };
    let cm = chain.map;
    let tc = t.elapsed().as_secs_f64();
    let kind = if std::env::var("RHO_KIND").as_deref() == Ok("log") { RadiusKind::Log } else { RadiusKind::Sqrt };
    let rho_min: f64 = std::env::var("RHO_MIN").ok().map(|v| v.parse().unwrap()).unwrap_or(0.1);
    let vm = RadiusMap { kind, s_max: 1024.0, rho_min };
    let t = std::time::Instant::now();
    let vol = Volume::bake(&f, 128, vm, ev, &NoProgress);
    println!("  cube {tc:.2}s volume {:.2}s", t.elapsed().as_secs_f64());
    let mut rng = SplitMix64(1);
    let q: Vec<_> = (0..nq).map(|i| (rng.unit_vector(), rng.log_uniform(1.0, 2048.0), i)).collect();
    let mut e = [vec![], vec![], vec![], vec![], vec![]];
    for &(d, s, i) in &q {
        let ex = r.eval(d, s);
        e[0].push(relative_error(f.eval(d, s).map(|v| v as f64), ex));
        e[1].push(relative_error(chain.sample(d, s).map(|v| v as f64), ex));
        let kk = i % 7;
        let sk = cm.shininess(kk);
        e[2].push(relative_error(chain.sample(d, sk).map(|v| v as f64), r.eval(d, sk)));
        let sv = s.min(1024.0);
        let exv = if s <= 1024.0 { ex } else { r.eval(d, sv) };
        e[3].push(relative_error(vol.sample(d, sv).map(|v| v as f64), exv));
        // Geometric (log-space) blend between the two cube levels.
        let lod = cm.lod(s);
        let l0 = lod.floor();
        let tt = lod - l0;
        let a = chain.sample_lod(d, l0);
        let b = chain.sample_lod(d, (l0 + 1.0).min(7.0));
        let _ = tt;
        let (s0, s1) = (cm.shininess(l0 as usize), cm.shininess((l0 as usize + 1).min(7)));
        let tv = if s1 < s0 { ((s0 / s).sqrt() - 1.0) / ((s0 / s1).sqrt() - 1.0) } else { 0.0 };
        let g: [f64; 3] = std::array::from_fn(|c| a[c] as f64 + tv * (b[c] as f64 - a[c] as f64));
        e[4].push(relative_error(g, ex));
    }
    stats("filter direct", &e[0]);
    stats("cube any s", &e[1]);
    stats("cube at level s", &e[2]);
    stats("volume any s<=1024", &e[3]);
    stats("cube any s, sigma lod", &e[4]);
}

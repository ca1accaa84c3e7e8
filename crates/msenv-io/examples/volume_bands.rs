//! The 128³ Phong volume against the exact reference by shininess band, by
//! texel centres and by row kernels (`--eval rows`), the same queries.
//! `cargo run --release -p msenv-io --example volume_bands -- PANO.hdr [queries] [size]`
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::layout::{RadiusKind, RadiusMap, Volume};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = PathBuf::from(&args[1]);
    let nq: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(1000);
    let n: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(128);
    let l = msenv_io::load::load_environment(&[path], &Default::default()).unwrap();
    let f = Filter::new(&l.env.to_latlong(), Quality::Default.params());
    let r = ExactReference::new(&l.env);
    let vm = RadiusMap { kind: RadiusKind::Log, s_max: 1024.0, rho_min: 0.15 };
    let bands = [(1.0, 4.0), (4.0, 16.0), (16.0, 64.0), (64.0, 256.0), (256.0, 1024.0)];
    let mut rng = SplitMix64(1);
    let q: Vec<_> = (0..nq).map(|_| (rng.unit_vector(), rng.log_uniform(1.0, 1024.0))).collect();
    let ex: Vec<_> = q.iter().map(|&(d, s)| r.eval(d, s)).collect();
    println!("{}", l.source);
    for ev in [Evaluation::TexelCentres, Evaluation::RowKernels] {
        let t = std::time::Instant::now();
        let vol = Volume::bake(&f, n, vm, ev, &NoProgress);
        let secs = t.elapsed().as_secs_f64();
        let mut e = vec![vec![]; bands.len()];
        let mut all = vec![];
        for (&(d, s), x) in q.iter().zip(&ex) {
            let err = relative_error(vol.sample(d, s).map(|v| v as f64), *x);
            all.push(err);
            for (b, &(lo, hi)) in bands.iter().enumerate() {
                if s >= lo && s < hi {
                    e[b].push(err);
                }
            }
        }
        print!("{:<5} {secs:.2}s all {:.3}%/{:.2}%", ev.name(), 100.0 * quantile(&all, 0.5), 100.0 * quantile(&all, 0.99));
        for (b, &(lo, hi)) in bands.iter().enumerate() {
            print!(" | [{lo},{hi}) {:.3}/{:.2}", 100.0 * quantile(&e[b], 0.5), 100.0 * quantile(&e[b], 0.99));
        }
        println!();
    }
}

//! The Phong filter's error against the exact reference by shininess band,
//! for several caps on the lobe width σ that picks the pyramid level
//! (`lobe::sigma` caps it at 1 rad, `lobe::level_sigma` at `LEVEL_SIGMA_MAX`).
//! `cargo run --release -p msenv-io --example phong_bands -- PANO.hdr [queries] [caps…]`
use msenv_core::filter::{eval_level, level_for_sigma, Filter, Quality};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::lobe;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = PathBuf::from(&args[1]);
    let nq: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(1000);
    let caps: Vec<f64> = if args.len() > 3 { args[3..].iter().map(|s| s.parse().unwrap()).collect() } else { vec![1.0, 0.25, 0.1] };
    let l = msenv_io::load::load_environment(&[path], &Default::default()).unwrap();
    let ll = l.env.to_latlong();
    let f = Filter::new(&ll, Quality::Default.params());
    let k = f.params.texels_per_sigma;
    let r = ExactReference::new(&l.env);
    let bands = [(1.0, 2.0), (2.0, 4.0), (4.0, 16.0), (16.0, 64.0), (64.0, 1024.0)];
    let mut rng = SplitMix64(1);
    let q: Vec<_> = (0..nq).map(|_| (rng.unit_vector(), rng.log_uniform(1.0, 1024.0))).collect();
    let ex: Vec<_> = q.iter().map(|&(d, s)| r.eval(d, s)).collect();
    println!("{}", l.source);
    for cap in caps {
        let heights: Vec<usize> = f.pyramid.levels.iter().map(|l| l.height).collect();
        let mut e = vec![vec![]; bands.len()];
        let mut all = vec![];
        for (&(d, s), x) in q.iter().zip(&ex) {
            // The level `lobe::level_sigma` would pick with this cap (the
            // filter's own choice at cap = LEVEL_SIGMA_MAX, checked).
            let lv = level_for_sigma(heights.iter().copied(), k, lobe::sigma(s).min(cap));
            if cap == lobe::LEVEL_SIGMA_MAX {
                assert_eq!(lv, f.level_for(s));
            }
            let v = eval_level(&f.pyramid.levels[lv], d.normalize(), s, lobe::truncation_cos(s, f.energy_dropped));
            let err = relative_error(v.map(|v| v as f64), *x);
            all.push(err);
            for (b, &(lo, hi)) in bands.iter().enumerate() {
                if s >= lo && s < hi {
                    e[b].push(err);
                }
            }
        }
        print!("cap {cap:<5} all {:.3}%/{:.2}%", 100.0 * quantile(&all, 0.5), 100.0 * quantile(&all, 0.99));
        for (b, &(lo, hi)) in bands.iter().enumerate() {
            print!(" | s[{lo},{hi}) n{} {:.3}%/{:.2}%", e[b].len(), 100.0 * quantile(&e[b], 0.5), 100.0 * quantile(&e[b], 0.99));
        }
        println!();
    }
}

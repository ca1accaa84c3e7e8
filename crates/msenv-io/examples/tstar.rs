//! Where between two cube levels does the exact S(d, s) sit? (optimal blend weight)
use msenv_core::filter::{Filter, Quality};
use msenv_core::layout::{CubeChain, LevelMap};
use msenv_core::metrics::quantile;
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use std::path::PathBuf;
fn main() {
    let path = PathBuf::from(std::env::args().nth(1).unwrap());
    let l = msenv_io::load::load_environment(&[path], &Default::default()).unwrap();
    let ll = l.env.to_latlong();
    let f = Filter::new(&ll, Quality::Draft.params());
    let cm = LevelMap::resolution_matched(256, 8, 2048.0);
    let chain = CubeChain::bake(&f, 256, cm, &NoProgress);
    let r = ExactReference::new(&l.env);
    let mut rng = SplitMix64(3);
    let mut bins: Vec<Vec<f64>> = vec![vec![]; 10];
    for _ in 0..3000 {
        let d = rng.unit_vector();
        let lod = 6.0 * rng.next_f64();
        let k = lod.floor();
        let fr = lod - k;
        let s = cm.s_max / cm.ratio.powf(lod);
        let e = r.eval(d, s);
        let a = chain.sample_lod(d, k);
        let b = chain.sample_lod(d, k + 1.0);
        let (mut num, mut den) = (0.0, 0.0);
        for c in 0..3 { let db = b[c] as f64 - a[c] as f64; num += (e[c] - a[c] as f64) * db; den += db * db; }
        if den > 1e-12 * (e[1] * e[1]) { bins[(fr * 10.0) as usize].push(num / den); }
    }
    for (i, b) in bins.iter().enumerate() {
        println!("frac {:.2}: t* median {:.3} p25 {:.3} p75 {:.3} (n={})", (i as f64 + 0.5) / 10.0, quantile(b, 0.5), quantile(b, 0.25), quantile(b, 0.75), b.len());
    }
}

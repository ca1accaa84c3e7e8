//! A GGX chain from another tool beside msenv's, against the exact prefilter
//! integral on the same random queries (README: "Microfacet maps").
//! `cargo run --release -p msenv-io --example peer_ggx -- PANORAMA PEER.ktx2 [queries] [convention]`
//! `convention`: how the peer's cube directions relate to msenv's (a
//! direction d of msenv is the peer's `(−d.z, d.y, d.x)` for
//! glTF-IBL-Sampler, whose lat-long centre column is +X where msenv's is −Z:
//! `gltf-ibl-sampler`, the default; `same` for none). The peer's levels are
//! read with glTF's mapping, lod = r·(levels − 1).
use msenv_core::filter::{Filter, Quality};
use msenv_core::ibl::{IblChain, IblLobe, RoughnessMapping};
use msenv_core::metrics::{quantile, relative_error, ErrorSummary};
use msenv_core::microfacet::PerceptualRoughness;
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::DVec3;
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let l = msenv_io::load::load_environment(&[PathBuf::from(&args[1])], &Default::default()).unwrap();
    let k = msenv_io::ktx2::Ktx2::read_file(std::path::Path::new(&args[2])).unwrap();
    let nq: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(600);
    let same = args.get(4).map(|s| s == "same").unwrap_or(false);
    assert_eq!(k.faces, 6, "a cube map");
    let levels: Vec<Vec<[f32; 3]>> = (0..k.levels.len()).map(|i| k.decode_level(i).unwrap()).collect();
    let peer = IblChain { size: k.width as usize, lobe: IblLobe::Ggx, mapping: RoughnessMapping::Gltf, levels };
    let to_peer = |d: DVec3| if same { d } else { DVec3::new(-d.z, d.y, d.x) };
    let ll = l.env.to_latlong();
    let t = Instant::now();
    let f = Filter::new(&ll, Quality::Default.params());
    let ours = IblChain::bake(&f, peer.size, IblLobe::Ggx, RoughnessMapping::Gltf, peer.levels.len(), msenv_core::filter::Evaluation::RowKernels, &NoProgress).unwrap();
    let t_ours = t.elapsed().as_secs_f64();
    let exposure = msenv_core::metrics::auto_exposure(&l.env);
    let r = ExactReference::new(&l.env);
    let mut rng = SplitMix64(31);
    let lv = peer.levels.len();
    println!("{} vs {} ({}² × {lv}); msenv's chain baked in {t_ours:.2} s", l.source, args[2], peer.size);
    println!("| queries | msenv median | peer median | ratio | msenv p99 | peer p99 | msenv mean 8-bit | peer mean 8-bit |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    let report = |name: String, q: Vec<(DVec3, f64)>| {
        let exact: Vec<[f64; 3]> = q.par_iter().map(|&(d, rr)| r.eval_kernel(d, &IblLobe::Ggx.kernel(PerceptualRoughness(rr)).unwrap())).collect();
        let a: Vec<[f64; 3]> = q.iter().map(|&(d, rr)| ours.sample(d, rr).map(|v| v as f64)).collect();
        let b: Vec<[f64; 3]> = q.iter().map(|&(d, rr)| peer.sample(to_peer(d), rr).map(|v| v as f64)).collect();
        let (ea, eb) = (ErrorSummary::new(&a, &exact, exposure), ErrorSummary::new(&b, &exact, exposure));
        println!(
            "| {name} | {:.3} % | {:.3} % | {:.1}× | {:.2} % | {:.2} % | {:.3} | {:.3} |",
            100.0 * ea.median_rel,
            100.0 * eb.median_rel,
            eb.median_rel / ea.median_rel.max(1e-12),
            100.0 * ea.p99_rel,
            100.0 * eb.p99_rel,
            ea.mean_8bit,
            eb.mean_8bit
        );
    };
    // Level 0 (r = 0) is the source in both: a check of the direction convention.
    let q: Vec<DVec3> = (0..nq).map(|_| rng.unit_vector()).collect();
    let e0: Vec<f64> = q.iter().map(|&d| relative_error(peer.sample(to_peer(d), 0.0).map(|v| v as f64), msenv_core::sample::sample_latlong(&ll, d).map(|v| v as f64))).collect();
    println!("(level 0 against the source sampled bicubically: median {:.3} %, a check of the direction convention)", 100.0 * quantile(&e0, 0.5));
    for k in 1..lv {
        let rk = ours.roughness(k);
        let q: Vec<(DVec3, f64)> = (0..nq / (lv - 1)).map(|_| (rng.unit_vector(), rk)).collect();
        report(format!("level {k}, r = {rk:.3} ({}² faces)", ours.level_size(k)), q);
    }
    let q: Vec<(DVec3, f64)> = (0..nq).map(|_| (rng.unit_vector(), 0.05 + 0.95 * rng.next_f64())).collect();
    report("any r in [0.05, 1]".into(), q);
}

//! The GGX chain and volume against the exact prefilter integral at random
//! (direction, roughness) queries, with their bake times.
//! `cargo run --release -p msenv-io --example ggx_maps -- PANORAMA [volume side] [queries] [linear|log] [r_min] [rows|texel (the volume's evaluation)]`
use msenv_core::filter::{Filter, Quality};
use msenv_core::ibl::{IblChain, IblLobe, IblVolume, RoughnessMapping, RoughnessRadius, RoughnessRadiusKind};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::microfacet::PerceptualRoughness;
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use std::path::PathBuf;
use std::time::Instant;

fn stats(name: &str, e: &[f64], eight: &[f64]) {
    let mean8 = eight.iter().sum::<f64>() / eight.len() as f64;
    println!("  {name:<34} median {:.3}%  p99 {:.2}%  mean 8-bit {:.3}", 100.0 * quantile(e, 0.5), 100.0 * quantile(e, 0.99), mean8);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let l = msenv_io::load::load_environment(&[PathBuf::from(&args[1])], &Default::default()).unwrap();
    let n: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(128);
    let nq: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(300);
    let kind = RoughnessRadiusKind::from_name(args.get(4).map(|s| s.as_str()).unwrap_or("linear")).unwrap();
    let r_min: f64 = args.get(5).map(|s| s.parse().unwrap()).unwrap_or(0.18);
    let vol_eval = match args.get(6).map_or("rows", |s| s.as_str()) {
        "texel" => msenv_core::filter::Evaluation::TexelCentres,
        _ => msenv_core::filter::Evaluation::RowKernels,
    };
    let ll = l.env.to_latlong();
    let exposure = msenv_core::metrics::auto_exposure(&l.env);
    let t = Instant::now();
    let f = Filter::new(&ll, Quality::Default.params());
    let t_pyr = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let chain = IblChain::bake(&f, 256, IblLobe::Ggx, RoughnessMapping::Gltf, 8, msenv_core::filter::Evaluation::RowKernels, &NoProgress).unwrap();
    let t_chain = t.elapsed().as_secs_f64();
    let rho_min: f64 = std::env::var("RHO_MIN").ok().and_then(|v| v.parse().ok()).unwrap_or(0.25); // msenv::defaults::GGX_VOLUME_RHO_MIN
    let radius = RoughnessRadius { kind, r_min, rho_min };
    let t = Instant::now();
    let vol = (n > 0).then(|| IblVolume::bake(&f, n, IblLobe::Ggx, radius, vol_eval, &NoProgress).unwrap());
    let t_vol = t.elapsed().as_secs_f64();
    println!("{}: pyramid {t_pyr:.3} s, 256²×8 GGX chain {t_chain:.3} s, {n}³ GGX volume ({}, r_min {r_min}, {}) {t_vol:.3} s", l.source, kind.name(), vol_eval.name());
    let r = ExactReference::new(&l.env);
    let mut rng = SplitMix64(17);
    let (mut el, mut e8l, mut eb, mut e8b, mut ev, mut e8v) = (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut evr: Vec<f64> = vec![];
    let mut evt: Vec<f64> = vec![];
    for i in 0..nq {
        let d = rng.unit_vector();
        // At a level's own roughness (levels 1..7), and anywhere in [r_min, 1].
        let k = 1 + i % 7;
        let rk = chain.roughness(k);
        let kr = IblLobe::Ggx.kernel(PerceptualRoughness(rk)).unwrap();
        let x = r.eval_kernel(d, &kr);
        let c = chain.sample(d, rk).map(|v| v as f64);
        el.push(relative_error(c, x));
        e8l.push(msenv_core::metrics::level_difference(c, x, exposure));
        let rr = r_min + (1.0 - r_min) * rng.next_f64();
        let kr = IblLobe::Ggx.kernel(PerceptualRoughness(rr)).unwrap();
        let x = r.eval_kernel(d, &kr);
        let c = chain.sample(d, rr).map(|v| v as f64);
        eb.push(relative_error(c, x));
        e8b.push(msenv_core::metrics::level_difference(c, x, exposure));
        if let Some(v) = &vol {
            let s = v.sample(d, rr).map(|v| v as f64);
            ev.push(relative_error(s, x));
            e8v.push(msenv_core::metrics::level_difference(s, x, exposure));
            evr.push(rr);
            // The texel evaluator at the query itself: the volume's error
            // apart from its interpolation.
            let t = f.eval_kernel(d, &kr).map(|v| v as f64);
            evt.push(relative_error(t, x));
        }
    }
    // Per level, at the level's own roughness.
    let mut rng = SplitMix64(23);
    for k in 1..8 {
        let rk = chain.roughness(k);
        let kr = IblLobe::Ggx.kernel(PerceptualRoughness(rk)).unwrap();
        let (mut e, mut e8) = (vec![], vec![]);
        for _ in 0..(nq / 3).max(20) {
            let d = rng.unit_vector();
            let x = r.eval_kernel(d, &kr);
            let c = chain.sample(d, rk).map(|v| v as f64);
            e.push(relative_error(c, x));
            e8.push(msenv_core::metrics::level_difference(c, x, exposure));
        }
        stats(&format!("chain level {k} (r = {rk:.3}, {}² faces)", chain.level_size(k)), &e, &e8);
    }
    // Lambertian: the 32² irradiance cube and SH9, against the exact E/π.
    let t = Instant::now();
    let irr = IblChain::bake(&f, 32, IblLobe::Lambertian, RoughnessMapping::Gltf, 1, msenv_core::filter::Evaluation::RowKernels, &NoProgress).unwrap();
    let t_irr = t.elapsed().as_secs_f64();
    let sh = msenv_core::microfacet::sh::Sh9Radiance::project_latlong(&ll).irradiance();
    let (mut ei, mut es) = (vec![], vec![]);
    for _ in 0..(nq / 3).max(20) {
        let d = rng.unit_vector();
        let x = r.eval_kernel(d, &msenv_core::filter::Kernel::Lambert);
        ei.push(relative_error(irr.sample(d, 0.0).map(|v| v as f64), x));
        let e = sh.eval(d);
        es.push(relative_error(e.map(|v| v / std::f64::consts::PI), x));
    }
    println!("  irradiance cube 32² ({t_irr:.3} s): median {:.3}%  max {:.3}%;  SH9: median {:.3}%  max {:.3}%", 100.0 * quantile(&ei, 0.5), 100.0 * quantile(&ei, 1.0), 100.0 * quantile(&es, 0.5), 100.0 * quantile(&es, 1.0));
    stats("chain at its levels' roughness", &el, &e8l);
    stats("chain at any r in [r_min, 1]", &eb, &e8b);
    if !ev.is_empty() {
        stats("volume at any r in [r_min, 1]", &ev, &e8v);
        // By roughness: four equal bands of [r_min, 1].
        for b in 0..4 {
            let (lo, hi) = (r_min + (1.0 - r_min) * b as f64 / 4.0, r_min + (1.0 - r_min) * (b + 1) as f64 / 4.0);
            let pick = |v: &[f64]| -> Vec<f64> { v.iter().zip(&evr).filter(|(_, r)| **r >= lo && **r < hi).map(|(e, _)| *e).collect() };
            stats(&format!("  volume, r in [{lo:.2}, {hi:.2})"), &pick(&ev), &pick(&e8v));
            let t = pick(&evt);
            println!("      texel evaluation at the query itself: median {:.3}%  p99 {:.2}%", 100.0 * quantile(&t, 0.5), 100.0 * quantile(&t, 0.99));
        }
    }
}

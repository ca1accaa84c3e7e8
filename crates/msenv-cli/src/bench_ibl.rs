//! `msenv bench --lobe ggx`: the microfacet maps' bake time and their error
//! against the exact prefilter integral, per panorama: the GGX chain at each
//! level's own roughness and between levels, the GGX volume at any
//! roughness, the 32² irradiance cube and SH9 against the exact E/π.

use msenv_core::env::Environment;
use msenv_core::filter::{Filter, Kernel};
use msenv_core::ibl::{IblChain, IblLobe, IblVolume, RoughnessMapping};
use msenv_core::metrics::{ErrorSummary, auto_exposure};
use msenv_core::microfacet::PerceptualRoughness;
use msenv_core::microfacet::sh::Sh9Radiance;
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::render::split_sum::specular;
use msenv_core::sharp::{RungSchedule, SharpLadder};
use crate::common::median;
use rayon::prelude::*;
use std::time::Instant;

/// One panorama: what `bench` loaded.
pub struct Pano<'a> {
    pub name: &'a str,
    pub env: &'a Environment,
}

fn row(what: &str, e: &ErrorSummary) {
    println!("| {what} | {:.3} % | {:.2} % | {:.2} % | {:.3} |", 100.0 * e.median_rel, 100.0 * e.p99_rel, 100.0 * e.max_rel, e.mean_8bit);
}

/// Bakes and measures, printing Markdown tables.
/// `evals`: the chains' (and irradiance cube's) evaluation and the volume's.
pub fn run(panos: &[Pano], plan: &msenv::IblPlan, evals: (msenv_core::filter::Evaluation, msenv_core::filter::Evaluation), quality: msenv_core::filter::Quality, queries: usize, repeats: usize, seed: u64) {
    let (eval, volume_eval) = evals;
    let (cube_size, levels) = plan.cube.unwrap_or((msenv::defaults::CUBE_SIZE, msenv::defaults::CUBE_LEVELS));
    let (vol_size, radius) = plan.volume.expect("bench --lobe ggx measures the volume");
    println!(
        "GGX chain {cube_size}² × {levels} ({} mapping, evaluation {}); GGX volume {vol_size}³ (ρ {}, r_min {}, ρ_min {}, evaluation {}); irradiance cube 32²; {} quality",
        plan.mapping.name(),
        eval.name(),
        radius.kind.name(),
        radius.r_min,
        radius.rho_min,
        volume_eval.name(),
        quality.name()
    );
    println!();
    for p in panos {
        let ll = p.env.to_latlong();
        let exposure = auto_exposure(p.env);
        let mut t_chain = vec![];
        let mut t_vol = vec![];
        let mut t_irr = vec![];
        let mut t_sharp = vec![];
        let (mut chain, mut vol, mut irr, mut sharp) = (None, None, None, None);
        for _ in 0..repeats {
            let t = Instant::now();
            let f = Filter::new(&ll, quality.params());
            let t_pyr = t.elapsed().as_secs_f64();
            let t = Instant::now();
            chain = Some(IblChain::bake(&f, cube_size, IblLobe::Ggx, plan.mapping, levels, eval, &NoProgress).expect("checked plan"));
            t_chain.push(t_pyr + t.elapsed().as_secs_f64());
            let t = Instant::now();
            vol = Some(IblVolume::bake(&f, vol_size, IblLobe::Ggx, radius, volume_eval, &NoProgress).expect("checked plan"));
            t_vol.push(t_pyr + t.elapsed().as_secs_f64());
            let t = Instant::now();
            irr = Some(IblChain::bake(&f, 32, IblLobe::Lambertian, RoughnessMapping::Gltf, 1, eval, &NoProgress).expect("32² × 1"));
            t_irr.push(t_pyr + t.elapsed().as_secs_f64());
            let t = Instant::now();
            sharp = Some(SharpLadder::bake(&f, RungSchedule::DEFAULT, msenv_core::sharp::MAX_WIDTH, &NoProgress).expect("the default schedule"));
            t_sharp.push(t.elapsed().as_secs_f64());
        }
        let (chain, vol, irr, sharp) = (chain.unwrap(), vol.unwrap(), irr.unwrap(), sharp.unwrap());
        let (w, h) = p.env.width_height();
        println!("### {} ({w}×{h})", p.name);
        println!();
        println!(
            "Bake (median of {repeats}, wall clock, pyramid included): chain {:.3} s, volume {:.3} s, irradiance cube {:.3} s; the volume's sharp ladder ({} layers of {}×{}, pyramid not included) {:.3} s",
            median(t_chain),
            median(t_vol),
            median(t_irr),
            sharp.layers.len(),
            sharp.layers[0].width,
            sharp.layers[0].height,
            median(t_sharp)
        );
        println!();
        let reference = ExactReference::new(p.env);
        let mut rng = SplitMix64(seed);
        let r_min = radius.r_min;
        // Queries: per chain level at its own roughness; at any r in [r_min, 1].
        let level_q: Vec<(usize, msenv_core::DVec3)> = (0..queries).map(|i| (1 + i % (levels - 1).max(1), rng.unit_vector())).collect();
        let any_q: Vec<(f64, msenv_core::DVec3)> = (0..queries).map(|_| (r_min + (1.0 - r_min) * rng.next_f64(), rng.unit_vector())).collect();
        // The fast path as the split sum reads it (`split_sum::specular`):
        // below the ladder's r_top and at any r in [0, 1] (from a stream of
        // their own, so the other rows keep their queries).
        let r_top = sharp.schedule.r_top;
        let mut rng2 = SplitMix64(seed ^ 0x5a4b);
        let band_q: Vec<(f64, msenv_core::DVec3)> = (0..queries).map(|_| (r_top * rng2.next_f64(), rng2.unit_vector())).collect();
        let all_q: Vec<(f64, msenv_core::DVec3)> = (0..queries).map(|_| (rng2.next_f64(), rng2.unit_vector())).collect();
        // r = 0 is the mirror: the panorama's bilinear reconstruction.
        let exact_at = |d: msenv_core::DVec3, r: f64| match IblLobe::Ggx.kernel(PerceptualRoughness(r)) {
            Ok(k) => reference.eval_kernel(d, &k),
            Err(_) => msenv_core::render::shade::sample_latlong_bilinear(&ll, d).map(|v| v as f64),
        };
        let level_exact: Vec<[f64; 3]> = level_q.par_iter().map(|&(k, d)| exact_at(d, chain.roughness(k))).collect();
        let any_exact: Vec<[f64; 3]> = any_q.par_iter().map(|&(r, d)| exact_at(d, r)).collect();
        println!("| GGX map against the exact prefilter integral | median | p99 | max | mean 8-bit |");
        println!("| --- | ---: | ---: | ---: | ---: |");
        for k in 1..levels {
            let idx: Vec<usize> = (0..queries).filter(|&i| level_q[i].0 == k).collect();
            if idx.is_empty() {
                continue;
            }
            let approx: Vec<[f64; 3]> = idx.iter().map(|&i| chain.sample(level_q[i].1, chain.roughness(k)).map(|v| v as f64)).collect();
            let exact: Vec<[f64; 3]> = idx.iter().map(|&i| level_exact[i]).collect();
            row(&format!("chain level {k} (r = {:.3}, {}² faces)", chain.roughness(k), chain.level_size(k)), &ErrorSummary::new(&approx, &exact, exposure));
        }
        let approx: Vec<[f64; 3]> = level_q.iter().map(|&(k, d)| chain.sample(d, chain.roughness(k)).map(|v| v as f64)).collect();
        row("chain, every level at its own r", &ErrorSummary::new(&approx, &level_exact, exposure));
        let approx: Vec<[f64; 3]> = any_q.iter().map(|&(r, d)| chain.sample(d, r).map(|v| v as f64)).collect();
        row(&format!("chain, any r in [{r_min}, 1] (between levels)"), &ErrorSummary::new(&approx, &any_exact, exposure));
        let approx: Vec<[f64; 3]> = any_q.iter().map(|&(r, d)| vol.sample(d, r).map(|v| v as f64)).collect();
        row(&format!("volume, any r in [{r_min}, 1]"), &ErrorSummary::new(&approx, &any_exact, exposure));
        let band_exact: Vec<[f64; 3]> = band_q.par_iter().map(|&(r, d)| exact_at(d, r)).collect();
        let all_exact: Vec<[f64; 3]> = all_q.par_iter().map(|&(r, d)| exact_at(d, r)).collect();
        let fast = |q: &[(f64, msenv_core::DVec3)], ladder: Option<&SharpLadder>| -> Vec<[f64; 3]> {
            q.iter().map(|&(r, d)| specular(&vol, ladder, Some(&ll), d, r).map(|v| v as f64)).collect()
        };
        row(&format!("fast path, r in [0, {r_top}]: the sharp ladder"), &ErrorSummary::new(&fast(&band_q, Some(&sharp)), &band_exact, exposure));
        row(&format!("fast path, r in [0, {r_top}]: without it (the mirror blended into the r_min shell)"), &ErrorSummary::new(&fast(&band_q, None), &band_exact, exposure));
        row("fast path, any r in [0, 1] (ladder and volume)", &ErrorSummary::new(&fast(&all_q, Some(&sharp)), &all_exact, exposure));
        // Lambertian: E/π from the 32² cube and from SH9.
        let sh = Sh9Radiance::project(p.env).irradiance();
        let dirs: Vec<msenv_core::DVec3> = (0..queries).map(|_| rng.unit_vector()).collect();
        let exact: Vec<[f64; 3]> = dirs.par_iter().map(|&d| reference.eval_kernel(d, &Kernel::Lambert)).collect();
        let cube: Vec<[f64; 3]> = dirs.iter().map(|&d| irr.sample(d, 0.0).map(|v| v as f64)).collect();
        let shv: Vec<[f64; 3]> = dirs.iter().map(|&d| sh.eval(d).map(|v| v / std::f64::consts::PI)).collect();
        row("irradiance cube 32² (E/π)", &ErrorSummary::new(&cube, &exact, exposure));
        row("SH9 irradiance (E/π)", &ErrorSummary::new(&shv, &exact, exposure));
        println!();
    }
}

//! The GGX volume's sharp ladder (`msenv_core::sharp`) against the exact prefilter
//! integral, by roughness: at each rung and half way (in α²) between rungs, the mirror's
//! blend below the first rung, the volume above the last. `K`, `R1`, `R_TOP` set the
//! schedule (default `RungSchedule::DEFAULT`), `MAXW` the layers' widest size,
//! `BLEND=a` blends linearly in α instead of α² (what the schedule was chosen against),
//! `CENTRES=1` queries the layers' texel centres only (the bake's own error),
//! `UPSRC=2` bakes the layers from the panorama upsampled 2× (finer layers; with `MAXW=2048`).
//! `cargo run --release -p msenv-io --example sharp_ladder -- PANORAMA [queries per r]`
use msenv_core::filter::{Filter, Kernel, Quality, Evaluation};
use msenv_core::ibl::{IblLobe, IblVolume, RoughnessRadius, RoughnessRadiusKind};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::microfacet::Alpha;
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::render::shade::sample_latlong_bilinear;
use msenv_core::render::split_sum::RoughLookup;
use msenv_core::rng::SplitMix64;
use std::path::PathBuf;

fn env<T: std::str::FromStr>(k: &str, d: T) -> T { std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d) }

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let l = msenv_io::load::load_environment(&[PathBuf::from(&args[1])], &Default::default()).unwrap();
    let nq: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(100);
    let d = msenv_core::sharp::RungSchedule::DEFAULT;
    let k_n: usize = env("K", d.count);
    let r1: f64 = env("R1", d.r_first);
    let r_top: f64 = env("R_TOP", d.r_top);
    let a2 = std::env::var("BLEND").map(|v| v != "a").unwrap_or(true);
    let rungs: Vec<f64> = (0..k_n).map(|k| r_top * (r1 / r_top).powf(1.0 - k as f64 / (k_n - 1) as f64)).collect();
    let ll = l.env.to_latlong();
    let (w, h) = (ll.width, ll.height);
    let centres = std::env::var("CENTRES").is_ok();
    let f = Filter::new(&ll, Quality::Default.params());
    let radius = RoughnessRadius { kind: RoughnessRadiusKind::Linear, r_min: 0.1486, rho_min: 0.25 };
    let vol = IblVolume::bake(&f, 128, IblLobe::Ggx, radius, Evaluation::RowKernels, &NoProgress).unwrap();
    let t0 = std::time::Instant::now();
    let schedule = msenv_core::sharp::RungSchedule { count: k_n, r_first: r1, r_top };
    // `UPSRC=2`: the layers baked from the panorama upsampled 2× bilinearly
    // (layers twice as fine: what finer layers would gain; `MAXW` must allow them).
    let up_src: usize = env("UPSRC", 1);
    let f_up = (up_src > 1).then(|| {
        let (uw, uh) = (w * up_src, h * up_src);
        let fine = msenv_core::image::Image::from_fn(uw, uh, |x, y| sample_latlong_bilinear(&ll, msenv_core::dir::latlong_texel_dir(x, y, uw, uh)));
        Filter::new(&fine, Quality::Default.params())
    });
    let ladder = msenv_core::sharp::SharpLadder::bake(f_up.as_ref().unwrap_or(&f), schedule, env("MAXW", 1024), &NoProgress).unwrap();
    eprintln!("{} layers in {:.2} s", rungs.len(), t0.elapsed().as_secs_f64());
    let layer_img = ladder.layers.clone();
    let mut al = vec![0.0];
    al.extend(rungs.iter().map(|&r| r * r));
    let fetch = |i: usize, d| -> [f32; 3] {
        if i == 0 { sample_latlong_bilinear(&ll, d) } else if i <= rungs.len() { sample_latlong_bilinear(&layer_img[i - 1], d) } else { vol.lookup(d, r_top) }
    };
    let exact = ExactReference::new(&l.env);
    println!("{} K {k_n} r {:?} blend {}", l.source, rungs.iter().map(|r| (r * 1000.0).round() / 1000.0).collect::<Vec<_>>(), if a2 { "a2" } else { "a" });
    let mut rng = SplitMix64(5);
    let mut rs: Vec<f64> = vec![0.01, 0.02];
    for i in 1..al.len() - 1 { rs.push(((al[i] + al[i + 1]) / 2.0).sqrt()); }
    for &a in &al[1..] { rs.push(a.sqrt()); }
    rs.push(0.205); rs.push(0.25);
    rs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let (mut all_med, mut all) = (vec![], vec![]);
    for &r in &rs {
        let k = Kernel::ggx(Alpha(r * r)).unwrap();
        let a = r * r;
        let mut e = vec![];
        for _ in 0..nq {
            let d = if centres { let (x, y) = ((rng.next_f64() * w as f64) as usize, (rng.next_f64() * h as f64) as usize); msenv_core::dir::latlong_texel_dir(x, y, w, h) } else { rng.unit_vector() };
            let p = exact.eval_kernel(d, &k);
            let fast: [f64; 3] = if r > r_top { vol.lookup(d, r).map(|v| v as f64) } else {
                let i = (0..al.len() - 1).find(|&i| a <= al[i + 1]).unwrap();
                let t = if a2 { (a * a - al[i] * al[i]) / (al[i + 1] * al[i + 1] - al[i] * al[i]) } else { (a - al[i]) / (al[i + 1] - al[i]) } as f32;
                let (x, y) = (fetch(i, d), fetch(i + 1, d));
                std::array::from_fn(|c| (x[c] + t * (y[c] - x[c])) as f64)
            };
            e.push(relative_error(fast, p));
        }
        println!(" r {r:.4}: median {:.3} %  p99 {:.2} %", 100.0 * quantile(&e, 0.5), 100.0 * quantile(&e, 0.99));
        all_med.push(quantile(&e, 0.5));
        all.extend(e);
    }
    println!("pooled: median {:.3} % p99 {:.2} %", 100.0 * quantile(&all, 0.5), 100.0 * quantile(&all, 0.99));
}

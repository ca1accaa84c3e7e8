//! `msenv bench`: bake time per layout at default settings, and error
//! against the exact reference, in one table.

use msenv::Plan;
use msenv::bake::meta;
use crate::common::{self, LayoutArg, median};
use anyhow::{Result, bail};
use msenv_core::env::Environment;
use msenv_core::filter::Filter;
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, Volume};
use msenv_core::metrics::{ErrorSummary, auto_exposure};
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_io::ktx2::Ktx2;
use msenv_io::meta::ShininessMeta;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Panoramas to measure. Default: every .hdr in ../shared/data/env (or
    /// $MSENV_ENV_DIR) when present, else the embedded default.
    #[arg(long = "env")]
    pub envs: Vec<PathBuf>,
    /// Random directions per panorama and layout (log-uniform s in [1, s_max]).
    #[arg(long, default_value_t = 1000)]
    pub queries: usize,
    /// Timed repetitions of each bake (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    #[arg(long, value_enum, default_value = "both")]
    pub layout: LayoutArg,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, value_enum, default_value = "default")]
    pub quality: common::QualityArg,
    /// Where the filter evaluates (see `msenv bake --eval`).
    #[arg(long, value_enum, default_value = "auto")]
    pub eval: common::EvalArg,
    /// Skip the error measurement (timings only).
    #[arg(long)]
    pub no_error: bool,
    /// phong (the paper's maps) or ggx: the GGX chain and volume and the
    /// irradiance cube against the exact prefilter integral (README:
    /// "Microfacet maps").
    #[arg(long, value_enum, default_value = "phong")]
    pub lobe: crate::opts::LobeArg,
    /// The volume's radius of s = 1 (Phong) or r = 1 (GGX), as `bake
    /// --rho-min` (default: each lobe's measured default).
    #[arg(long)]
    pub rho_min: Option<f64>,
}

fn default_envs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::env::var_os("MSENV_ENV_DIR").map(PathBuf::from).into_iter().collect();
    dirs.extend(["../shared/data/env", "shared/data/env"].map(PathBuf::from));
    for d in dirs {
        if let Ok(rd) = std::fs::read_dir(&d) {
            let mut v: Vec<PathBuf> = rd.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|e| e == "hdr")).collect();
            v.sort();
            if !v.is_empty() {
                return v;
            }
        }
    }
    vec![]
}

struct Pano {
    name: String,
    env: Environment,
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string()))
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{cpu}, {} threads", rayon::current_num_threads())
}


/// A 2× nearest upsampling, for a 2048×1024 timing when no such panorama is at hand.
fn upsample2(im: &Image) -> Image {
    Image::from_fn(im.width * 2, im.height * 2, |x, y| im.get(x / 2, y / 2))
}

pub fn run(a: Args) -> Result<()> {
    if a.queries == 0 || a.repeats == 0 {
        bail!("--queries and --repeats must be at least 1");
    }
    let paths = if a.envs.is_empty() { default_envs() } else { a.envs.clone() };
    let mut panos = vec![];
    if paths.is_empty() {
        let l = msenv_io::load::load_embedded(msenv::defaults::DEFAULT_ENV_NAME, msenv::defaults::DEFAULT_ENV)?;
        panos.push(Pano { name: format!("{} (embedded)", l.source), env: l.env });
    }
    for p in &paths {
        let l = common::load(std::slice::from_ref(p), &common::InputArgs { projection: None, max_pixels: msenv_io::load::DEFAULT_MAX_PIXELS, lens: Default::default() })?;
        panos.push(Pano { name: l.source, env: l.env });
    }
    if a.lobe != crate::opts::LobeArg::Phong {
        if a.lobe != crate::opts::LobeArg::Ggx {
            bail!("bench --lobe: phong or ggx (the ggx bench also measures the irradiance cube)");
        }
        let opts = msenv::BakeOptions { lobe: Some(msenv_core::ibl::IblLobe::Ggx), quality: a.quality.quality(), eval: a.eval.evaluation(), rho_min: a.rho_min, ..Default::default() };
        let plan = Plan::from_options(&opts)?;
        let evals = (plan.cube_eval, plan.volume_eval);
        let ibl = plan.ibl.expect("a microfacet plan");
        println!("# msenv bench --lobe ggx — {}", machine());
        println!();
        let list: Vec<crate::bench_ibl::Pano> = panos.iter().map(|p| crate::bench_ibl::Pano { name: &p.name, env: &p.env }).collect();
        crate::bench_ibl::run(&list, &ibl, evals, a.quality.quality(), a.queries, a.repeats, a.seed);
        return Ok(());
    }
    let mut plan = Plan::defaults(a.layout.layouts());
    (plan.cube_eval, plan.volume_eval) = a.eval.evaluations();
    plan.quality = a.quality.quality();
    if let (Some(rho_min), Some((_, m))) = (a.rho_min, plan.volume.as_mut()) {
        *m = msenv::plan::radius_map(m.kind, m.s_max, rho_min)?;
    }
    println!("# msenv bench — {}", machine());
    println!();
    if let Some((n, m)) = plan.cube {
        println!("cube: {n}² × {} levels, s_max {}, level ratio {:.3} (s = 1 at level {:.2}), {}", m.levels, m.s_max, m.ratio, m.unit_level(), plan.format.name());
    }
    if let Some((n, m)) = plan.volume {
        println!("volume: {n}³, s_max {}, ρ {} with ρ_min {}, {}", m.s_max, m.kind.name(), m.rho_min, plan.format.name());
    }
    println!(
        "quality {}: {:?}; evaluation: cube {}, volume {}",
        plan.quality.name(),
        plan.quality.params(),
        plan.cube_eval.name(),
        plan.volume_eval.name()
    );
    println!();

    // --- Timings: one 1024×512 and one 2048×1024 panorama.
    let find = |w: usize| panos.iter().find(|p| p.env.width_height() == (w, w / 2));
    let mut timed: Vec<(String, Image)> = vec![];
    if let Some(p) = find(1024) {
        timed.push((p.name.clone(), p.env.to_latlong().into_owned()));
    }
    match find(2048) {
        Some(p) => timed.push((p.name.clone(), p.env.to_latlong().into_owned())),
        None => {
            if let Some((name, im)) = timed.first().cloned() {
                timed.push((format!("{name} upsampled 2×"), upsample2(&im)));
            }
        }
    }
    println!("## Bake time (median of {} runs, wall clock, from decoded pixels)", a.repeats);
    println!();
    println!("| panorama | size | layout | pyramid (s) | filter (s) | encode (s) | total (s) |");
    println!("| --- | --- | --- | ---: | ---: | ---: | ---: |");
    for (name, im) in &timed {
        // Per layout: pyramid, filter and encode times of every repeat.
        type Times = (&'static str, Vec<f64>, Vec<f64>, Vec<f64>);
        let mut rows: Vec<Times> = vec![];
        if plan.cube.is_some() {
            rows.push(("cube", vec![], vec![], vec![]));
        }
        if plan.volume.is_some() {
            rows.push(("volume", vec![], vec![], vec![]));
        }
        for _ in 0..a.repeats {
            for row in rows.iter_mut() {
                let t = Instant::now();
                let f = Filter::new(im, plan.quality.params());
                let tp = t.elapsed().as_secs_f64();
                let t = Instant::now();
                let bytes = if row.0 == "cube" {
                    let (n, m) = plan.cube.unwrap();
                    let c = CubeChain::bake(&f, n, m, plan.cube_eval, &NoProgress);
                    let tb = t.elapsed().as_secs_f64();
                    row.2.push(tb);
                    let t = Instant::now();
                    let md = meta("cube", ShininessMeta::cube(&m), name, (im.width, im.height), &plan, f.energy_dropped);
                    let b = msenv_io::ktx2::cube_bytes(&c, plan.format, &md);
                    row.3.push(t.elapsed().as_secs_f64());
                    b
                } else {
                    let (n, m) = plan.volume.unwrap();
                    let v = Volume::bake(&f, n, m, plan.volume_eval, &NoProgress);
                    row.2.push(t.elapsed().as_secs_f64());
                    let t = Instant::now();
                    let md = meta("volume", ShininessMeta::volume(&m), name, (im.width, im.height), &plan, f.energy_dropped);
                    let b = msenv_io::ktx2::volume_bytes(&v, plan.format, &md);
                    row.3.push(t.elapsed().as_secs_f64());
                    b
                };
                std::hint::black_box(bytes);
                row.1.push(tp);
            }
        }
        for (layout, tp, tb, te) in rows {
            let (p, b, e) = (median(tp), median(tb), median(te));
            println!("| {name} | {}×{} | {layout} | {p:.4} | {b:.4} | {e:.4} | {:.4} |", im.width, im.height, p + b + e);
        }
    }
    println!();
    if a.no_error {
        return Ok(());
    }

    // --- Error against the exact reference, every panorama, both layouts.
    println!(
        "## Error against the exact reference ({} random directions per row, log-uniform s in [1, s_max]; map read back from its KTX2 bytes)",
        a.queries
    );
    println!();
    println!("| panorama | layout | median rel. | p99 rel. | max rel. | mean 8-bit | max 8-bit | exposure |");
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |");
    for p in &panos {
        let ll = p.env.to_latlong();
        let f = Filter::new(&ll, plan.quality.params());
        let exposure = auto_exposure(&p.env);
        let reference = ExactReference::new(&p.env);
        let mut layouts: Vec<(&str, f64)> = vec![];
        if let Some((_, m)) = plan.cube {
            layouts.push(("cube", m.s_max));
        }
        if let Some((_, m)) = plan.volume {
            layouts.push(("volume", m.s_max));
        }
        for (layout, s_max) in layouts {
            let mut rng = SplitMix64(a.seed);
            let queries: Vec<_> = (0..a.queries).map(|_| (rng.unit_vector(), rng.log_uniform(1.0, s_max))).collect();
            let exact = reference.eval_many(&queries, &NoProgress);
            let approx: Vec<[f64; 3]> = if layout == "cube" {
                let (n, m) = plan.cube.unwrap();
                let c = CubeChain::bake(&f, n, m, plan.cube_eval, &NoProgress);
                let md = meta("cube", ShininessMeta::cube(&m), &p.name, (ll.width, ll.height), &plan, f.energy_dropped);
                let back = read_back(&msenv_io::ktx2::cube_bytes(&c, plan.format, &md))?;
                let c = CubeChain { levels: back, ..c };
                queries.iter().map(|&(d, s)| c.sample(d, s).map(|v| v as f64)).collect()
            } else {
                let (n, m) = plan.volume.unwrap();
                let v = Volume::bake(&f, n, m, plan.volume_eval, &NoProgress);
                let md = meta("volume", ShininessMeta::volume(&m), &p.name, (ll.width, ll.height), &plan, f.energy_dropped);
                let back = read_back(&msenv_io::ktx2::volume_bytes(&v, plan.format, &md))?;
                let v = Volume { data: back.into_iter().next().unwrap(), ..v };
                queries.iter().map(|&(d, s)| v.sample(d, s).map(|x| x as f64)).collect()
            };
            let e = ErrorSummary::new(&approx, &exact, exposure);
            println!(
                "| {} | {layout} | {:.4} % | {:.3} % | {:.2} % | {:.3} | {} | {exposure:.3} |",
                p.name,
                100.0 * e.median_rel,
                100.0 * e.p99_rel,
                100.0 * e.max_rel,
                e.mean_8bit,
                e.max_8bit
            );
        }
    }
    Ok(())
}

fn read_back(bytes: &[u8]) -> Result<Vec<Vec<[f32; 3]>>> {
    let k = Ktx2::parse(bytes).map_err(|m| anyhow::anyhow!("re-reading the map: {m}"))?;
    (0..k.levels.len()).map(|i| k.decode_level(i).map_err(|m| anyhow::anyhow!(m))).collect()
}


//! The microfacet kernels: the filter (`Filter::eval_kernel`) against the exact
//! prefilter integral at random directions, per roughness, with the time per
//! evaluation. `cargo run --release -p msenv-io --example ggx_probe -- PANORAMA [ggx|charlie|lambert] [queries]`
use msenv_core::filter::{Filter, FilterParams, Kernel};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::microfacet::PerceptualRoughness;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use std::path::PathBuf;

/// This process's CPU seconds (user + system) from /proc: robust to other
/// processes sharing the cores, unlike the wall clock.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = after.split_whitespace().filter_map(|t| t.parse().ok()).collect();
    // Fields after the command: state is skipped by the parse; utime, stime are the 12th, 13th numbers.
    if f.len() > 12 { (f[10] + f[11]) / 100.0 } else { 0.0 }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let l = msenv_io::load::load_environment(&[PathBuf::from(&args[1])], &Default::default()).unwrap();
    let lobe = args.get(2).map(|s| s.as_str()).unwrap_or("ggx").to_string();
    let nq: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(200);
    let ll = l.env.to_latlong();
    let f = Filter::new(&ll, FilterParams { texels_per_sigma: 2.5, truncation_tolerance: 1e-2 });
    let r = ExactReference::new(&l.env);
    let mut rng = SplitMix64(7);
    for &rough in &[1.0 / 7.0, 2.0 / 7.0, 3.0 / 7.0, 5.0 / 7.0, 1.0] {
        let a = PerceptualRoughness(rough).alpha();
        let k = match lobe.as_str() { "charlie" => Kernel::charlie(a).unwrap(), "lambert" => Kernel::Lambert, _ => Kernel::ggx(a).unwrap() };
        let dirs: Vec<_> = (0..nq).map(|_| rng.unit_vector()).collect();
        let got: Vec<_> = dirs.iter().map(|&d| f.eval_kernel(d, &k)).collect();
        let reps = 3000usize;
        let c0 = cpu_seconds();
        let mut sink = 0.0f32;
        for i in 0..reps {
            sink += f.eval_kernel(dirs[i % nq], &k)[1];
        }
        let us = (cpu_seconds() - c0) / reps as f64 * 1e6;
        std::hint::black_box(sink);
        let e: Vec<f64> = dirs.iter().zip(&got).map(|(&d, g)| relative_error(g.map(|v| v as f64), r.eval_kernel(d, &k))).collect();
        println!("{lobe} r={rough:.3} median {:.4}% p99 {:.3}% max {:.2}%  {us:.1} us/eval (CPU)", 100.0 * quantile(&e, 0.5), 100.0 * quantile(&e, 0.99), 100.0 * quantile(&e, 1.0));
    }
}

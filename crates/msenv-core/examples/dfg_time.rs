//! One-off timing of the microfacet tables (no criterion, no assertions):
//! `cargo run --release -p msenv-core --example dfg_time [SIZE...]`.
//! Prints the wall time of `dfg_table(size)` (rayon, all cores) and of an
//! SH9 projection of a 2048×1024 lat-long image, then the truncation caps
//! `1 − x_min` of the GGX and Charlie lobes beside Phong's at the shininess
//! `shininess.rs` maps the same roughness to.

use msenv_core::image::Image;
use msenv_core::lobe;
use msenv_core::microfacet::{dfg, sh, CharlieLobe, GgxLobe, PerceptualRoughness, RadialLobe};
use std::time::Instant;

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let sizes = if sizes.is_empty() { vec![32, 128, 256] } else { sizes };
    println!("threads: {}", rayon::current_num_threads());
    for size in sizes {
        // Warm the quadrature nodes and the thread pool first.
        let _ = dfg::dfg_table(4);
        let t0 = Instant::now();
        let t = dfg::dfg_table(size);
        let dt = t0.elapsed();
        let mid = t[(size / 2) * size + size / 2];
        println!("dfg_table({size}): {:.3} s  (centre texel A={:.5} B={:.5} C={:.5})", dt.as_secs_f64(), mid[0], mid[1], mid[2]);
    }
    let img = Image::from_fn(2048, 1024, |x, y| [x as f32 / 2048.0, y as f32 / 1024.0, 1.0]);
    let t0 = Instant::now();
    let s = sh::Sh9Radiance::project_latlong(&img);
    println!("SH9 projection of 2048×1024: {:.3} s (L00 = {:.4})", t0.elapsed().as_secs_f64(), s.0[0][2]);
    for eps in [1e-3, 1e-5] {
        println!("truncation caps 1 − x_min for ε = {eps:e}:");
        println!("  {:>5} {:>10} {:>10} {:>10} {:>10}", "r", "GGX", "Phong(s)", "s", "Charlie");
        for r in [0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0] {
            let pr = PerceptualRoughness(r);
            let g = GgxLobe::new(pr.alpha()).unwrap().truncation_cos(eps);
            let c = CharlieLobe::new(pr.alpha()).unwrap().truncation_cos(eps);
            let s = pr.shininess().0;
            let p = lobe::truncation_cos(s, eps);
            println!("  {r:>5} {:>10.3e} {:>10.3e} {s:>10.1} {:>10.3e}", 1.0 - g, 1.0 - p, 1.0 - c);
        }
    }
}

use msenv_core::dir;
use msenv_core::env::Environment;
use msenv_core::filter::{Filter, FilterParams};
use msenv_core::image::Image;
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::DVec3;

fn sky(w: usize, h: usize) -> Image {
    let sun = DVec3::new(0.4, 0.6, -0.7).normalize();
    Image::from_fn(w, h, |x, y| {
        let d = dir::latlong_texel_dir(x, y, w, h);
        let base = 0.3 + 0.7 * d.y.max(0.0) + 0.2 * (3.0 * d.x).sin().abs();
        let sunv = if d.dot(sun) > 0.9985 { 2000.0 } else { 0.0 };
        [(base * 0.8 + sunv) as f32, (base + sunv) as f32, (base * 1.3 + sunv * 0.9) as f32]
    })
}

fn main() {
    let im = sky(256, 128);
    let env = Environment::LatLong(im.clone());
    let r = ExactReference::new(&env);
    let mut rng = SplitMix64(11);
    let q: Vec<(DVec3, f64)> = (0..400).map(|_| (rng.unit_vector(), rng.log_uniform(1.0, 200.0))).collect();
    let ex: Vec<[f64; 3]> = q.iter().map(|&(d, s)| r.eval(d, s)).collect();
    for k in [1.5, 2.5, 4.0, 6.0, 1e9] {
        for tol in [1e-3, 1e-5] {
            let f = Filter::new(&im, FilterParams { texels_per_sigma: k, truncation_tolerance: tol });
            let errs: Vec<f64> = q.iter().zip(&ex).map(|(&(d, s), e)| relative_error(f.eval(d, s).map(|v| v as f64), *e)).collect();
            println!("k={k} tol={tol} eps={:.2e} median {:.5} p99 {:.4} max {:.3}", f.energy_dropped, quantile(&errs, 0.5), quantile(&errs, 0.99), quantile(&errs, 1.0));
        }
    }
}

//! The GGX volume's fast path below and near its r_min (`split_sum::specular`: the
//! sharp ladder, or the mirror blended into the r_min shell) against the exact prefilter integral, by
//! roughness. Columns: the texel sum's own normalisation (Σ K ΔΩ over a constant
//! panorama, what the near field mends); the fast path against the exact integral
//! (`ExactReference::eval_kernel`) and against the texel sum of the panorama's bilinear
//! reconstruction sampled UP× finer (itself aliased where α < 3h/UP, so an independent
//! check only above that); the exact integral against that; the mirror alone.
//! `BLEND_P=p` blends with weight `(r/r_min)^(2p)` instead of `sharp_blend` (p = 1).
//! The fast path reads the volume's sharp ladder (`msenv_core::sharp`, the default
//! schedule) below its r_top; `NO_SHARP=1` measures the blend without it.
//! `cargo run --release -p msenv-io --example sharp_band -- PANORAMA [queries per r] [UP]`
use msenv_core::env::Environment;
use msenv_core::filter::{Filter, Kernel, Quality};
use msenv_core::ibl::{IblLobe, IblVolume, RoughnessRadius, RoughnessRadiusKind};
use msenv_core::image::Image;
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::microfacet::Alpha;
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::render::shade::sample_latlong_bilinear;
use msenv_core::render::split_sum::specular;
use msenv_core::rng::SplitMix64;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let l = msenv_io::load::load_environment(&[PathBuf::from(&args[1])], &Default::default()).unwrap();
    let nq: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(100);
    let up: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(4);
    let ll = l.env.to_latlong();
    let exposure = msenv_core::metrics::auto_exposure(&l.env);
    let f = Filter::new(&ll, Quality::Default.params());
    // `R_MIN=…` bakes the volume with another outer shell (default: msenv's
    // default, 0.1486; 0.18 until 2026-12-24).
    let r_min: f64 = std::env::var("R_MIN").ok().and_then(|v| v.parse().ok()).unwrap_or(0.1486);
    let radius = RoughnessRadius { kind: RoughnessRadiusKind::Linear, r_min, rho_min: 0.25 };
    let vol = IblVolume::bake(&f, 128, IblLobe::Ggx, radius, msenv_core::filter::Evaluation::RowKernels, &NoProgress).unwrap();
    // The volume's sharp ladder (the default schedule), unless `NO_SHARP`
    // asks for the mirror blended into the r_min shell (before the ladder).
    let ladder = std::env::var("NO_SHARP").is_err().then(|| {
        msenv_core::sharp::SharpLadder::bake(&f, msenv_core::sharp::RungSchedule::DEFAULT, msenv_core::sharp::MAX_WIDTH, &NoProgress).unwrap()
    });
    let exact = ExactReference::new(&l.env);
    let ones_env = Environment::LatLong(Image::filled(ll.width, ll.height, [1.0; 3]));
    let ones = ExactReference::new(&ones_env);
    // The bilinear reconstruction the mirror reads, sampled `up`× finer.
    let (uw, uh) = (ll.width * up, ll.height * up);
    let mut fine = Image::filled(uw, uh, [0.0; 3]);
    for y in 0..uh {
        for x in 0..uw {
            let d = msenv_core::dir::latlong_texel_dir(x, y, uw, uh);
            fine.data[y * uw + x] = sample_latlong_bilinear(&ll, d);
        }
    }
    let fine_env = Environment::LatLong(fine);
    let fine_ref = ExactReference::new(&fine_env);
    println!("{} ({}×{}), {} queries per r, upsampled {}×, volume 128³ with r_min {r_min}", l.source, ll.width, ll.height, nq, up);
    println!("   r   | texel sum of 1 (min..max) | fast vs exact: median mean8 | fast vs fine: median mean8 | exact vs fine: median mean8 | mirror vs fine mean8");
    let mut rng = SplitMix64(5);
    for &r in &[0.01, 0.03, 0.05, 0.07, 0.09, 0.11, 0.13, 0.15, 0.17, 0.19, 0.22, 0.26, 0.3, 0.4] {
        let k = Kernel::ggx(Alpha(r * r)).unwrap();
        let (mut nmin, mut nmax) = (f64::MAX, f64::MIN);
        let (mut e1, mut e2, mut e3) = (vec![], vec![], vec![]);
        let (mut m1, mut m2, mut m3, mut m4) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..nq {
            let d = rng.unit_vector();
            let n = ones.point_sum_kernel(d, &k)[0];
            nmin = nmin.min(n);
            nmax = nmax.max(n);
            let p = exact.eval_kernel(d, &k);
            let q = fine_ref.point_sum_kernel(d, &k);
            let fast = match std::env::var("BLEND_P").ok().and_then(|v| v.parse::<f64>().ok()) {
                None => specular(&vol, ladder.as_ref(), Some(&ll), d, r).map(|v| v as f64),
                Some(pw) => {
                    use msenv_core::render::split_sum::RoughLookup;
                    let t = (r / r_min).min(1.0).powf(2.0 * pw);
                    let (m, sh) = (sample_latlong_bilinear(&ll, d), vol.lookup(d, r_min));
                    [0, 1, 2].map(|c| (1.0 - t) * m[c] as f64 + t * sh[c] as f64)
                }
            };
            let mirror = sample_latlong_bilinear(&ll, d).map(|v| v as f64);
            e1.push(relative_error(fast, p));
            e2.push(relative_error(fast, q));
            e3.push(relative_error(p, q));
            m1 += msenv_core::metrics::level_difference(fast, p, exposure);
            m2 += msenv_core::metrics::level_difference(fast, q, exposure);
            m3 += msenv_core::metrics::level_difference(p, q, exposure);
            m4 += msenv_core::metrics::level_difference(mirror, q, exposure);
        }
        let nqf = nq as f64;
        println!(
            " {r:.2}  | {nmin:.3}..{nmax:.3}       | {:7.3}% {:6.3}        | {:7.3}% {:6.3}        | {:7.3}% {:6.3}        | {:6.3}",
            100.0 * quantile(&e1, 0.5), m1 / nqf, 100.0 * quantile(&e2, 0.5), m2 / nqf, 100.0 * quantile(&e3, 0.5), m3 / nqf, m4 / nqf
        );
    }
}

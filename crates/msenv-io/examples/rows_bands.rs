//! Where the row kernels' source representation errs, by shininess band:
//! the filter evaluated at each query's exact direction from the box-mean
//! level at power centroids (the texel evaluator), the same level at texel
//! centres (the row kernels before 2026-12-23), the splatted level
//! (`Pyramid::centred`) as it is, with the lobe sharpened by a spread
//! `COMP·h²`, by the level's own spread (`lobe::deblurred`, what the row
//! kernels do), and the box level with the box's spread taken out.
//! `cargo run --release -p msenv-io --example rows_bands -- PANO.hdr [queries] [COMP]`
//! (env: TOL=truncation tolerance; WORST=1 lists the 25 worst queries;
//! QUERY=s,θ,φ gives one query at every level; MAPS=1 compares maps
//! resampled from their grid with direct evaluation).
use msenv_core::filter::{eval_level, Filter, Quality};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::pyramid::Level;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::lobe;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = PathBuf::from(&args[1]);
    let nq: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(1000);
    let comp: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(0.25);
    let l = msenv_io::load::load_environment(&[path], &Default::default()).unwrap();
    let ll = l.env.to_latlong();
    let mut params = Quality::Default.params();
    if let Ok(t) = std::env::var("TOL") {
        params.truncation_tolerance = t.parse().unwrap();
    }
    let f = Filter::new(&ll, params);
    let r = ExactReference::new(&l.env);
    let bands = [(1.0, 4.0), (4.0, 16.0), (16.0, 64.0), (64.0, 256.0), (256.0, 1024.0)];
    let mut rng = SplitMix64(1);
    let q: Vec<_> = (0..nq).map(|_| (rng.unit_vector(), rng.log_uniform(1.0, 1024.0))).collect();
    let ex: Vec<_> = q.iter().map(|&(d, s)| r.eval(d, s)).collect();
    let boxes: Vec<Level> = f.pyramid.levels.iter().map(|lv| Level::from_image(&lv.to_image())).collect();
    println!("{}", l.source);
    if let Ok(qs) = std::env::var("QUERY") {
        let v: Vec<f64> = qs.split(',').map(|x| x.parse().unwrap()).collect();
        let (s, th, ph) = (v[0], v[1], v[2]);
        let d = glam::DVec3::new(th.sin() * ph.sin(), th.cos(), -th.sin() * ph.cos());
        let x = r.eval(d, s);
        println!("exact {x:?}");
        for lv in 0..5 {
            let xm = lobe::truncation_cos(s, f.energy_dropped);
            let a = eval_level(&f.pyramid.levels[lv], d, s, xm);
            let lev = f.pyramid.centred(lv);
            let s2 = lobe::deblurred(s, lev.spread);
            let b = eval_level(lev, d, s2, lobe::truncation_cos(s2, f.energy_dropped));
            println!("level {lv}: centroid {:.3}% splat {:.3}%", 100.0 * relative_error(a.map(|v| v as f64), x), 100.0 * relative_error(b.map(|v| v as f64), x));
        }
        return;
    }
    if std::env::var("WORST").is_ok() {
        let mut rows = vec![];
        for (&(d, s), x) in q.iter().zip(&ex) {
            let lv = f.level_for(s);
            let xm = lobe::truncation_cos(s, f.energy_dropped);
            let a = relative_error(eval_level(&f.pyramid.levels[lv], d.normalize(), s, xm).map(|v| v as f64), *x);
            let lev = f.pyramid.centred(lv);
            let s2 = lobe::deblurred(s, lev.spread);
            let b = relative_error(eval_level(lev, d.normalize(), s2, lobe::truncation_cos(s2, f.energy_dropped)).map(|v| v as f64), *x);
            rows.push((b, a, s, d.y.acos(), d.x.atan2(-d.z), lv));
        }
        rows.sort_by(|a, b| b.0.total_cmp(&a.0));
        for r in &rows[..25] {
            println!("splat {:.3}% centroid {:.3}% s {:.2} theta {:.3} phi {:.3} level {}", 100.0 * r.0, 100.0 * r.1, r.2, r.3, r.4, r.5);
        }
        return;
    }
    if std::env::var("MAPS").is_ok() {
        maps(&f, &r);
        return;
    }
    for mode in 0..6 {
        let mut e = vec![vec![]; bands.len()];
        let mut all = vec![];
        for (&(d, s), x) in q.iter().zip(&ex) {
            let lv = f.level_for(s);
            let xm = lobe::truncation_cos(s, f.energy_dropped);
            let v = match mode {
                0 => eval_level(&f.pyramid.levels[lv], d.normalize(), s, xm),
                1 => eval_level(&boxes[lv], d.normalize(), s, xm),
                2 => eval_level(f.pyramid.centred(lv), d.normalize(), s, xm),
                _ => {
                    let h = std::f64::consts::PI / f.pyramid.levels[lv].height as f64;
                    let q = 1.0 - 0.25f64.powi(lv as i32);
                    let v = match mode { 3 => comp * h * h, 4 => 0.25 * q * h * h, _ => q * h * h / 12.0 };
                    let s2 = s / (1.0 - s * v);
                    let lev = if mode == 5 { &f.pyramid.levels[lv] } else { f.pyramid.centred(lv) };
                    eval_level(lev, d.normalize(), s2, lobe::truncation_cos(s2, f.energy_dropped))
                }
            };
            let err = relative_error(v.map(|v| v as f64), *x);
            all.push(err);
            for (b, &(lo, hi)) in bands.iter().enumerate() {
                if s >= lo && s < hi {
                    e[b].push(err);
                }
            }
        }
        print!("{} all {:.3}%/{:.2}%", ["centroid", "box-centre", "splat", "splat+comp", "splat+exact", "centroid+comp"][mode], 100.0 * quantile(&all, 0.5), 100.0 * quantile(&all, 0.99));
        for (b, &(lo, hi)) in bands.iter().enumerate() {
            print!(" | [{lo},{hi}) {:.3}/{:.2}", 100.0 * quantile(&e[b], 0.5), 100.0 * quantile(&e[b], 0.99));
        }
        println!();
    }
}

pub fn maps(f: &Filter, r: &ExactReference) {
    let mut rng = SplitMix64(7);
    for &s in &[1.5, 3.0, 6.0, 12.0, 25.0, 50.0, 100.0, 200.0, 400.0, 800.0] {
        let m = f.latlong_map(s);
        let (mut a, mut b) = (vec![], vec![]);
        for _ in 0..300 {
            let d = rng.unit_vector();
            let x = r.eval(d, s);
            let lv = f.level_for(s);
            let lev = f.pyramid.centred(lv);
            let s2 = lobe::deblurred(s, lev.spread);
            let direct = eval_level(lev, d, s2, lobe::truncation_cos(s2, f.energy_dropped));
            let mapped = msenv_core::sample::sample_latlong(&m.image, d);
            a.push(relative_error(direct.map(|v| v as f64), x));
            b.push(relative_error(mapped.map(|v| v as f64), x));
        }
        println!("s {s:7.1} level {} ({}x{}) direct {:.3}/{:.2}  map {:.3}/{:.2}", f.level_for(s), f.pyramid.levels[f.level_for(s)].width, f.pyramid.levels[f.level_for(s)].height, 100.0 * quantile(&a, 0.5), 100.0 * quantile(&a, 0.99), 100.0 * quantile(&b, 0.5), 100.0 * quantile(&b, 0.99));
    }
}

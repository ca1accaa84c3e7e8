//! The 128³ Phong volume against the exact reference by shininess band, by
//! texel centres and by row kernels (`--eval rows`), the same queries.
//! `cargo run --release -p msenv-io --example volume_bands -- PANO.hdr [queries] [size]`
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::layout::{RadiusKind, RadiusMap, Volume};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = PathBuf::from(&args[1]);
    let nq: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(1000);
    let n: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(128);
    let l = msenv_io::load::load_environment(&[path], &Default::default()).unwrap();
    let f = Filter::new(&l.env.to_latlong(), Quality::Default.params());
    let r = ExactReference::new(&l.env);
    let vm = RadiusMap { kind: RadiusKind::Log, s_max: 1024.0, rho_min: 0.15 };
    let bands = [(1.0, 4.0), (4.0, 16.0), (16.0, 64.0), (64.0, 256.0), (256.0, 1024.0)];
    let mut rng = SplitMix64(1);
    let q: Vec<_> = (0..nq).map(|_| (rng.unit_vector(), rng.log_uniform(1.0, 1024.0))).collect();
    let ex: Vec<_> = q.iter().map(|&(d, s)| r.eval(d, s)).collect();
    println!("{}", l.source);
    let mut per = vec![];
    // EVALS=texel,rows,harmonics (the default: texel,rows); WORST compares
    // the first two.
    let evals: Vec<Evaluation> = std::env::var("EVALS")
        .unwrap_or_else(|_| "texel,rows".into())
        .split(',')
        .map(|e| match e {
            "texel" => Evaluation::TexelCentres,
            "rows" => Evaluation::RowKernels,
            "harmonics" => Evaluation::Harmonics,
            other => panic!("EVALS: {other}?"),
        })
        .collect();
    for (which, &ev) in evals.iter().enumerate() {
        let t = std::time::Instant::now();
        let vol = Volume::bake(&f, n, vm, ev, &NoProgress);
        let secs = t.elapsed().as_secs_f64();
        if let Ok(qs) = std::env::var("QUERY") {
            let v: Vec<f64> = qs.split(',').map(|x| x.parse().unwrap()).collect();
            let (s, th, ph) = (v[0], v[1], v[2]);
            let d = glam::DVec3::new(th.sin() * ph.sin(), th.cos(), -th.sin() * ph.cos());
            let p = d * vm.rho(s);
            let g = |t: f64| (t + 1.0) * 0.5 * n as f64 - 0.5;
            let (gx, gy, gz) = (g(p.x), g(p.y), g(p.z));
            let c = |i: usize| 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
            println!("{} sample {:.3}% (exact {:?})", ev.name(), 100.0 * relative_error(vol.sample(d, s).map(|v| v as f64), r.eval(d, s)), r.eval(d, s));
            for dz in 0..2 { for dy in 0..2 { for dx in 0..2 {
                let (i, j, k) = (gx.floor() as usize + dx, gy.floor() as usize + dy, gz.floor() as usize + dz);
                let pc = glam::DVec3::new(c(i), c(j), c(k));
                let (dv, sv) = (pc / pc.length(), vm.shininess(pc.length()));
                let val = vol.data[(k * n + j) * n + i];
                let exv = r.eval(dv, sv);
                println!("  voxel ({i},{j},{k}) s {sv:.1}: value {:.5} exact {:.5} err {:.3}%", val[1], exv[1], 100.0 * relative_error(val.map(|v| v as f64), exv));
            }}}
            continue;
        }
        let mut e = vec![vec![]; bands.len()];
        let mut all = vec![];
        let voxels = std::env::var("VOXELS").is_ok();
        for (&(d, s), x) in q.iter().zip(&ex) {
            let err = if voxels {
                // A voxel at the query's radius near its direction: its value against the exact S there.
                let c = |i: usize| 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
                let p = d * vm.rho(s);
                let idx = |t: f64| (((t + 1.0) * 0.5 * n as f64).floor() as usize).min(n - 1);
                let (i, j, k) = (idx(p.x), idx(p.y), idx(p.z));
                let pc = glam::DVec3::new(c(i), c(j), c(k));
                let (dv, sv) = (pc / pc.length(), vm.shininess(pc.length()));
                let v = vol.data[(k * n + j) * n + i];
                relative_error(v.map(|v| v as f64), r.eval(dv, sv))
            } else {
                relative_error(vol.sample(d, s).map(|v| v as f64), *x)
            };
            all.push(err);
            if which == 1 { per.push((err, s, d)); }
            for (b, &(lo, hi)) in bands.iter().enumerate() {
                if s >= lo && s < hi {
                    e[b].push(err);
                }
            }
        }
        print!("{:<5} {secs:.2}s all {:.3}%/{:.2}%", ev.name(), 100.0 * quantile(&all, 0.5), 100.0 * quantile(&all, 0.99));
        for (b, &(lo, hi)) in bands.iter().enumerate() {
            print!(" | [{lo},{hi}) {:.3}/{:.2}", 100.0 * quantile(&e[b], 0.5), 100.0 * quantile(&e[b], 0.99));
        }
        println!();
        if which == 0 {
            per = q.iter().zip(&ex).map(|(&(d, s), x)| (relative_error(vol.sample(d, s).map(|v| v as f64), *x), s, d)).collect();
        }
    }
    if std::env::var("WORST").is_ok() {
        let texel: Vec<f64> = per[..nq].iter().map(|p| p.0).collect();
        let mut rows: Vec<(f64, f64, f64, glam::DVec3)> = per[nq..].iter().zip(&texel).map(|(p, &t)| (p.0, t, p.1, p.2)).collect();
        rows.sort_by(|a, b| b.0.total_cmp(&a.0));
        for r in &rows[..20] {
            println!("rows {:.3}% texel {:.3}% s {:.1} rho {:.3} theta {:.3} phi {:.3}", 100.0 * r.0, 100.0 * r.1, r.2, vm.rho(r.2), r.3.y.acos(), r.3.x.atan2(-r.3.z));
        }
    }
}

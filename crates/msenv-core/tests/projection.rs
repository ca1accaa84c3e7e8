//! Disk projections against the lat-long they were drawn from: the exact
//! reference of each, within a bound computed from the pixels' footprints.
//!
//! The field is smooth and known: per channel
//! `L(ω) = (1 + ½ a·ω + ¼ (b·ω)²) · m(ω)`, `m` = 1 for a projection that sees
//! the whole sphere and otherwise a ramp `clamp(ω·axis − cos θmax, 0, 1)`
//! that vanishes where the disks do not see (so both images hold the same
//! continuous field). On the sphere `|∇L| ≤ K = ¾ + 1.75·[m ≠ 1]`, `L ≤ 1.75`.
//!
//! Both references are quadratures of the same integral with exact
//! weights, so `|Σⱼ f(ωⱼ) ΔΩⱼ − ∫ f| ≤ Σⱼ ΔΩⱼ δⱼ max_{Pⱼ} |∇f|`, δⱼ the largest
//! angle between ωⱼ and a point of the footprint Pⱼ, `f = L (d·ω)₊^s` with
//! `|∇f| ≤ K g + L_max |∇g|`, `|∇g| = s x^{s−1} √(1−x²)` (x = d·ω, s ≥ 1) bounded
//! over the footprint's range of x. The projection's pixels also carry
//! the bilinear resampling's error `eⱼ = |vⱼ − L(ωⱼ)|` (measured; below
//! `K · δ_tap`). The bound is the sum of both sides' terms times (s+1)/(2π).

use msenv_core::dir;
use msenv_core::env::Environment;
use msenv_core::image::Image;
use msenv_core::projection::{self, Kind, LensParams, Mapping, Projected};
use msenv_core::reference::ExactReference;
use msenv_core::DVec3;
use std::f64::consts::PI;

const A: [[f64; 3]; 3] = [[0.6, 0.0, -0.8], [0.0, 1.0, 0.0], [-0.48, 0.6, 0.64]];
const B: [[f64; 3]; 3] = [[0.0, 0.6, 0.8], [1.0, 0.0, 0.0], [0.36, 0.48, -0.8]];

struct Field {
    caps: Vec<(DVec3, f64)>, // (axis, cos θmax) of each disk; empty: m = 1
}

impl Field {
    fn of(m: &Mapping) -> Self {
        let full = (m.covered_solid_angle() - 4.0 * PI).abs() < 1e-9;
        Field { caps: if full { vec![] } else { m.disks.iter().map(|d| (d.axis, d.theta_max.cos())).collect() } }
    }
    fn mask(&self, w: DVec3) -> f64 {
        if self.caps.is_empty() { 1.0 } else { self.caps.iter().map(|&(a, c)| (w.dot(a) - c).clamp(0.0, 1.0)).fold(0.0, f64::max) }
    }
    fn lipschitz(&self) -> f64 {
        if self.caps.is_empty() { 0.75 } else { 0.75 + 1.75 }
    }
    fn value(&self, w: DVec3) -> [f32; 3] {
        let m = self.mask(w);
        std::array::from_fn(|c| {
            let (a, b) = (DVec3::from(A[c]), DVec3::from(B[c]));
            ((1.0 + 0.5 * a.dot(w) + 0.25 * b.dot(w).powi(2)) * m) as f32
        })
    }
}

/// Max of s x^{s−1} √(1−x²) over x ∈ [lo, hi] ∩ [0, 1] (unimodal).
fn grad_lobe_max(s: f64, lo: f64, hi: f64) -> f64 {
    let (lo, hi) = (lo.max(0.0), hi.min(1.0));
    if hi <= lo {
        return if hi >= 0.0 && lo <= 1.0 { s * hi.max(0.0).powf(s - 1.0) * (1.0 - hi * hi).max(0.0).sqrt() } else { 0.0 };
    }
    let f = |x: f64| s * x.powf(s - 1.0) * (1.0 - x * x).max(0.0).sqrt();
    let peak = ((s - 1.0) / s).sqrt();
    let mut m = f(lo).max(f(hi));
    if peak > lo && peak < hi {
        m = m.max(f(peak));
    }
    m
}

/// One quadrature point: direction, weight, footprint radius, value error.
struct Texel {
    w: DVec3,
    da: f64,
    delta: f64,
    err: f64,
}

fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

fn projection_texels(p: &Projected, field: &Field) -> Vec<Texel> {
    let m = p.mapping();
    let mut out = vec![];
    for y in 0..m.height {
        for x in 0..m.width {
            let da = p.solid_angle(x, y);
            if da <= 0.0 {
                continue;
            }
            let w = m.texel_dir(x, y).unwrap();
            let disk = m.disk_of(x);
            // The footprint's boundary, 16 points, clamped onto the covered disk.
            let mut delta: f64 = 0.0;
            for k in 0..16 {
                let t = k as f64 / 4.0;
                let (px, py) = match k / 4 {
                    0 => (x as f64 + t, y as f64),
                    1 => (x as f64 + 1.0, y as f64 + t - 1.0),
                    2 => (x as f64 + 3.0 - t, y as f64 + 1.0),
                    _ => (x as f64, y as f64 + 4.0 - t),
                };
                if let Some(q) = disk.dir_at(px, py, f64::INFINITY) {
                    delta = delta.max(angle(w, q));
                }
            }
            let v = p.image().get(x, y);
            let exact = field.value(w);
            let err = (0..3).map(|c| (v[c] - exact[c]).abs() as f64).fold(0.0, f64::max);
            out.push(Texel { w, da, delta: 1.1 * delta, err });
        }
    }
    out
}

fn latlong_texels(w: usize, h: usize) -> Vec<Texel> {
    let mut out = vec![];
    for y in 0..h {
        let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
        let smax = if t0 < 0.5 * PI && t1 > 0.5 * PI { 1.0 } else { t0.sin().max(t1.sin()) };
        // Half the texel's extent in latitude, plus half its widest in azimuth.
        let delta = 0.5 * PI / h as f64 + PI / w as f64 * smax;
        for x in 0..w {
            out.push(Texel { w: dir::latlong_texel_dir(x, y, w, h), da: dir::latlong_texel_solid_angle(y, w, h), delta, err: 0.0 });
        }
    }
    out
}

/// The bound on |quadrature − integral| for S(d, s), per channel.
fn bound(texels: &[Texel], k: f64, d: DVec3, s: f64) -> f64 {
    let lmax = 1.75;
    let mut b = 0.0;
    for t in texels {
        let a = angle(d, t.w);
        let (hi, lo) = ((a - t.delta).max(0.0).cos(), (a + t.delta).min(PI).cos());
        if hi <= 0.0 {
            continue; // the whole footprint is behind the lobe
        }
        let gmax = hi.powf(s);
        let grad = k * gmax + lmax * grad_lobe_max(s, lo, hi);
        let g_here = d.dot(t.w).max(0.0).powf(s);
        b += t.da * (t.delta * grad + t.err * g_here);
    }
    b * (s + 1.0) / (2.0 * PI)
}

fn queries() -> Vec<DVec3> {
    let mut v = vec![DVec3::NEG_Z, DVec3::Z, DVec3::Y, DVec3::NEG_Y, DVec3::X, DVec3::new(0.3, -0.4, -0.8).normalize()];
    v.extend((0..6).map(|i| {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / 6.0;
        let phi = i as f64 * 2.4;
        DVec3::new((1.0 - z * z).sqrt() * phi.cos(), z, (1.0 - z * z).sqrt() * phi.sin())
    }));
    v
}

fn cases() -> Vec<(&'static str, Mapping)> {
    let l = LensParams::default;
    let fov = |v: &[f64]| LensParams { fov_deg: v.to_vec(), ..Default::default() };
    vec![
        ("angular", Mapping::new(Kind::Angular, &l(), 256, 256).unwrap()),
        ("mirrorball (rim cut 320°)", Mapping::new(Kind::MirrorBall, &l(), 256, 256).unwrap()),
        ("fisheye 180°", Mapping::new(Kind::Fisheye, &l(), 256, 256).unwrap()),
        (
            "fisheye 220° tilted",
            Mapping::new(Kind::Fisheye, &LensParams { fov_deg: vec![220.0], view: Some(DVec3::new(0.3, -0.4, -0.8)), ..Default::default() }, 256, 256).unwrap(),
        ),
        ("dual-fisheye 190°", Mapping::new(Kind::DualFisheye, &l(), 512, 256).unwrap()),
        ("dual-fisheye 200°,185°", Mapping::new(Kind::DualFisheye, &fov(&[200.0, 185.0]), 512, 256).unwrap()),
    ]
}

#[test]
fn a_panorama_drawn_in_each_projection_keeps_its_exact_reference() {
    let (lw, lh) = (512, 256);
    let ll_texels = latlong_texels(lw, lh);
    for (name, m) in cases() {
        let field = Field::of(&m);
        let ll = Image::from_fn(lw, lh, |x, y| field.value(dir::latlong_texel_dir(x, y, lw, lh)));
        let img = projection::from_latlong(&ll, &m);
        let p = Projected::new(img, m.clone()).unwrap();
        let texels = projection_texels(&p, &field);
        let env_p = Environment::Projected(p);
        let env_l = Environment::LatLong(ll);
        let (rp, rl) = (ExactReference::new(&env_p), ExactReference::new(&env_l));
        let k = field.lipschitz();
        let (mut worst_rel, mut worst_ratio): (f64, f64) = (0.0, 0.0);
        for d in queries() {
            for s in [1.0, 8.0, 64.0] {
                let (a, b) = (rp.eval(d, s), rl.eval(d, s));
                let bd = bound(&texels, k, d, s) + bound(&ll_texels, k, d, s);
                for c in 0..3 {
                    let diff = (a[c] - b[c]).abs();
                    assert!(diff <= bd, "{name}: S({d}, {s})[{c}] = {} vs lat-long {}: differ by {diff:e} > bound {bd:e}", a[c], b[c]);
                    worst_ratio = worst_ratio.max(diff / bd);
                    if b[c].abs() > 1e-3 {
                        worst_rel = worst_rel.max(diff / b[c].abs());
                    }
                }
            }
        }
        let max_err = texels.iter().map(|t| t.err).fold(0.0, f64::max);
        let max_delta = texels.iter().map(|t| t.delta).fold(0.0, f64::max);
        println!(
            "{name}: worst relative difference {worst_rel:.2e}, worst difference / bound {worst_ratio:.3}, \
             max resampling error {max_err:.2e}, max footprint radius {:.2}°",
            max_delta.to_degrees()
        );
    }
}

#[test]
fn white_furnace_through_full_sphere_projections() {
    // L ≡ 1 read through a projection that covers the sphere: S(d, s) = 1 up
    // to the quadrature bound; the sum of weights is 4π to 1e-12.
    for (name, m) in cases() {
        if (m.covered_solid_angle() - 4.0 * PI).abs() > 1e-9 {
            continue;
        }
        let img = projection::from_fn(&m, |_| [1.0; 3]);
        let p = Projected::new(img, m).unwrap();
        assert!((p.covered_solid_angle() - 4.0 * PI).abs() < 1e-11 * 4.0 * PI, "{name}");
        let field = Field { caps: vec![] };
        let texels: Vec<Texel> = projection_texels(&p, &field).into_iter().map(|t| Texel { err: 0.0, ..t }).collect();
        let env = Environment::Projected(p);
        let mean = env.mean();
        assert!(mean.iter().all(|&v| (v - 1.0).abs() < 1e-12), "{name}: mean {mean:?}");
        let r = ExactReference::new(&env);
        let mut worst: f64 = 0.0;
        for d in queries() {
            for s in [1.0, 8.0, 64.0, 512.0] {
                let v = r.eval(d, s)[0];
                let bd = bound(&texels, 0.0, d, s) / 1.75; // L ≤ 1 here
                assert!((v - 1.0).abs() <= bd, "{name}: S({d}, {s}) = {v}, bound {bd:e}");
                worst = worst.max((v - 1.0).abs());
            }
        }
        println!("{name}: white furnace within {worst:.2e} of 1 (s up to 512)");
    }
}

#[test]
fn a_single_pixel_gives_the_closed_form() {
    // One lit pixel: S(d, s) = L₀ ΔΩ (s+1)/(2π) max(0, d·ω₀)^s, to 1e-12.
    let m = Mapping::new(Kind::DualFisheye, &LensParams::default(), 64, 32).unwrap();
    let mut img = Image::new(64, 32);
    let (x, y) = (15, 9); // inside the front lens's blend band? whichever: its weight is in ΔΩ
    img.set(x, y, [2.0, 3.0, 5.0]);
    let p = Projected::new(img, m).unwrap();
    let (da, w0) = (p.solid_angle(x, y), p.mapping().texel_dir(x, y).unwrap());
    assert!(da > 0.0);
    let env = Environment::Projected(p);
    let r = ExactReference::new(&env);
    for d in queries() {
        for s in [1.0, 30.0] {
            let want = 2.0 * da * (s + 1.0) / (2.0 * PI) * d.dot(w0).max(0.0).powf(s);
            let got = r.eval(d, s)[0];
            assert!((got - want).abs() <= 1e-12 * want.max(1e-300), "{got} vs {want}");
        }
    }
}

#[test]
fn to_latlong_resamples_within_the_bilinear_bound() {
    // What the bake reads: the projection's lat-long, compared with the field.
    for (name, m) in cases() {
        let field = Field::of(&m);
        let p = Projected::new(projection::from_fn(&m, |w| field.value(w)), m.clone()).unwrap();
        let texels = projection_texels(&p, &field);
        let ll = Environment::Projected(p).to_latlong().into_owned();
        let (w, h) = m.latlong_size();
        assert_eq!((ll.width, ll.height), (w, h));
        // Bilinear from taps about a pixel away: within K · 2δ, δ a pixel's
        // footprint radius (the 99th percentile; rims are left out below).
        let mut deltas: Vec<f64> = texels.iter().map(|t| t.delta).collect();
        deltas.sort_by(f64::total_cmp);
        let mut errs = vec![];
        for y in 0..h {
            for x in 0..w {
                let d = dir::latlong_texel_dir(x, y, w, h);
                // Only where every disk that sees d sees it well inside (rims blur).
                let inner = m.disks.iter().all(|k| angle(d, k.axis) < k.theta_max - 0.05 || angle(d, k.axis) > k.theta_max + 0.05);
                if !inner {
                    continue;
                }
                let got = ll.get(x, y);
                let want = field.value(d);
                errs.push((0..3).map(|c| (got[c] - want[c]).abs() as f64).fold(0.0, f64::max));
            }
        }
        errs.sort_by(f64::total_cmp);
        let worst = *errs.last().unwrap();
        let med = errs[errs.len() / 2];
        let bound = field.lipschitz() * 2.0 * deltas[deltas.len() * 99 / 100];
        println!("{name}: lat-long {w}×{h}: median error {med:.2e}, worst {worst:.2e}, bound at 99th-percentile footprint {bound:.2e}");
        assert!(med <= bound, "{name}: median resampling error {med:e} > {bound:e}");
    }
}

#[test]
fn drawing_a_small_sun_keeps_its_energy() {
    // A sun of a few lat-long texels, 10⁴ times the sky: each projection
    // pixel takes its footprint's mean, so the energy Σ L ΔΩ survives the
    // resampling (point sampling would hit or miss the sun).
    let (w, h) = (1024, 512);
    let sun = DVec3::new(0.35, 0.5, -0.79).normalize();
    let ll = Image::from_fn(w, h, |x, y| {
        let d = dir::latlong_texel_dir(x, y, w, h);
        let v = if angle(d, sun) < 0.6f64.to_radians() { 1e4 } else { 1.0 };
        [v; 3]
    });
    let energy = |env: &Environment| {
        let mut e = 0.0;
        env.for_each_texel(|_, da, l| e += da * l[0] as f64);
        e
    };
    let want = energy(&Environment::LatLong(ll.clone()));
    for (name, m) in cases() {
        if (m.covered_solid_angle() - 4.0 * PI).abs() > 1e-9 {
            continue;
        }
        let got = energy(&Environment::Projected(Projected::new(projection::from_latlong(&ll, &m), m).unwrap()));
        println!("{name}: energy {got:.5} vs lat-long {want:.5} ({:+.2e})", got / want - 1.0);
        assert!((got / want - 1.0).abs() < 0.02, "{name}: {got} vs {want}");
    }
}

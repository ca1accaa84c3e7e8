//! Analytic truths for the bake, the layouts and the exact reference.

mod common;
use common::sky;
use msenv_core::dir;
use msenv_core::env::Environment;
use msenv_core::filter::{Evaluation, Filter, FilterParams, Quality};
use msenv_core::image::{CubeFaces, Image};
use msenv_core::layout::{CubeChain, LevelMap, RadiusKind, RadiusMap, Volume};
use msenv_core::sample::sample_cube_level;
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::DVec3;
use std::f64::consts::PI;

fn close(a: [f32; 3], b: [f32; 3], tol: f32) -> bool {
    (0..3).all(|c| (a[c] - b[c]).abs() <= tol * b[c].abs().max(1e-6))
}

#[test]
fn white_furnace_every_level_and_layout() {
    let c = [0.7f32, 1.3, 2.9];
    let im = Image::filled(128, 64, c);
    for (q, ev) in [
        (Quality::Draft, Evaluation::TexelCentres),
        (Quality::Default, Evaluation::TexelCentres),
        (Quality::High, Evaluation::TexelCentres),
        (Quality::Default, Evaluation::RowKernels),
        (Quality::Default, Evaluation::Domes),
        (Quality::Default, Evaluation::Harmonics),
    ] {
        let f = Filter::new(&im, q.params());
        let chain = CubeChain::bake(&f, 16, LevelMap::new(512.0, 1.0, 5), ev, &NoProgress);
        for (k, level) in chain.levels.iter().enumerate() {
            for px in level {
                assert!(close(*px, c, 1e-5), "{q:?} level {k}: {px:?}");
            }
        }
        let vol = Volume::bake(&f, 12, RadiusMap { kind: RadiusKind::Sqrt, s_max: 512.0, rho_min: 0.2 }, ev, &NoProgress);
        let mut rng = SplitMix64(7);
        for _ in 0..500 {
            let d = rng.unit_vector();
            let s = rng.log_uniform(1.0, 512.0);
            assert!(close(vol.sample(d, s), c, 1e-5), "volume at {d:?} s={s}");
            assert!(close(chain.sample(d, s), c, 1e-5), "cube at {d:?} s={s}");
        }
    }
    // The exact reference of a constant environment is that constant (up to
    // the discretisation of the lobe's integral, tiny for broad lobes).
    let env = Environment::LatLong(Image::filled(256, 128, c));
    let r = ExactReference::new(&env);
    for s in [0.0, 1.0, 10.0] {
        let v = r.eval(DVec3::new(0.3, -0.5, 0.8), s);
        for k in 0..3 {
            assert!((v[k] / c[k] as f64 - 1.0).abs() < 2e-3, "s={s}: {v:?}");
        }
    }
}

#[test]
fn single_texel_environment_exact_reference_matches_closed_form() {
    // S(d, s) = L0 ΔΩ (s+1)/(2π) max(0, d·ω0)^s.
    let (w, h) = (64, 32);
    let (x0, y0) = (40, 9);
    let l0 = [5.0f32, 2.0, 1.0];
    let mut im = Image::new(w, h);
    im.set(x0, y0, l0);
    let w0 = dir::latlong_texel_dir(x0, y0, w, h);
    let da = dir::latlong_texel_solid_angle(y0, w, h);
    let env = Environment::LatLong(im);
    let r = ExactReference::new(&env);
    let mut rng = SplitMix64(3);
    for _ in 0..200 {
        let d = rng.unit_vector();
        let s = rng.log_uniform(0.5, 300.0);
        let want = (s + 1.0) / (2.0 * PI) * d.dot(w0).max(0.0).powf(s) * da;
        let got = r.eval(d, s);
        for c in 0..3 {
            let e = want * l0[c] as f64;
            assert!((got[c] - e).abs() <= 1e-12 * e.max(1e-300), "{got:?} vs {e}");
        }
    }
    // And the same for a cube environment with its exact texel solid angle.
    let n = 8;
    let mut cube = CubeFaces::new(n);
    let (f0, i0, j0) = (4, 2, 5);
    cube.face_mut(f0)[j0 * n + i0] = l0;
    let w0 = dir::cube_texel_dir(f0, i0, j0, n);
    let da = dir::cube_texel_solid_angle(i0, j0, n);
    let env = Environment::Cube(cube);
    let r = ExactReference::new(&env);
    for _ in 0..200 {
        let d = rng.unit_vector();
        let s = rng.log_uniform(0.5, 300.0);
        let want = (s + 1.0) / (2.0 * PI) * d.dot(w0).max(0.0).powf(s) * da * 5.0;
        assert!((r.eval(d, s)[0] - want).abs() <= 1e-12 * want.max(1e-300));
    }
}

#[test]
fn single_texel_environment_filter_matches_closed_form() {
    // The fast filter at the finest level, no truncation to speak of, against
    // the closed form: only the discrete normalisation differs.
    let (w, h) = (256, 128);
    let (x0, y0) = (100, 50);
    let mut im = Image::new(w, h);
    im.set(x0, y0, [1.0, 1.0, 1.0]);
    let w0 = dir::latlong_texel_dir(x0, y0, w, h);
    let da = dir::latlong_texel_solid_angle(y0, w, h);
    let params = FilterParams { texels_per_sigma: 1e9, truncation_tolerance: 1e-9 };
    let f = Filter::new(&im, params);
    assert_eq!(f.level_for(20.0), 0);
    for s in [5.0f64, 20.0, 80.0] {
        for k in 0..50 {
            // Directions on a small circle around ω0, inside the lobe.
            let (t, b) = dir::orthonormal_basis(w0);
            let ang = 0.5 / s.sqrt() * (k % 5) as f64;
            let d = (w0 * ang.cos() + (t * (k as f64).cos() + b * (k as f64).sin()) * ang.sin()).normalize();
            let want = (s + 1.0) / (2.0 * PI) * d.dot(w0).max(0.0).powf(s) * da;
            let got = f.eval(d, s)[1] as f64;
            assert!((got / want - 1.0).abs() < 2e-3, "s={s} k={k}: {got} vs {want}");
        }
    }
}


/// The filter (`Filter::eval`, default quality) against the exact reference
/// on a `w`×`h` sky with a sun 2000× it, at `n` random directions with s
/// log-uniform in `s_range`: the filter, and the median and p99 relative
/// error.
fn filter_on_the_sun_sky(w: usize, h: usize, seed: u64, n: usize, s_range: (f64, f64)) -> (Filter, f64, f64) {
    let im = sky(w, h, 2000.0);
    let env = Environment::LatLong(im.clone());
    let r = ExactReference::new(&env);
    let f = Filter::new(&im, Quality::Default.params());
    let mut rng = SplitMix64(seed);
    let errs: Vec<f64> = (0..n)
        .map(|_| {
            let (d, s) = (rng.unit_vector(), rng.log_uniform(s_range.0, s_range.1));
            relative_error(f.eval(d, s).map(|v| v as f64), r.eval(d, s))
        })
        .collect();
    let (med, p99) = (quantile(&errs, 0.5), quantile(&errs, 0.99));
    (f, med, p99)
}

#[test]
fn filter_at_texel_centres_matches_exact_reference() {
    let (_, med, p99) = filter_on_the_sun_sky(256, 128, 11, 400, (1.0, 200.0));
    eprintln!("filter at texel centres: median {med}, p99 {p99}");
    // Stated tolerances for the filter alone (no layout interpolation).
    assert!(med < 2e-3 && p99 < 2e-2, "median {med}, p99 {p99}");
}

/// Broad lobes (s in [1, 4]) on a sky with a sun 2000x it: a coarse
/// level's 20° texel placed at its power centroid weights the sun wrongly
/// by a large part of its share, so the filter reads no level coarser than
/// `lobe::LEVEL_SIGMA_MAX` asks for. Measured here: median 0.0061 %, p99
/// 0.35 %; with the level of σ(s) alone (the 1 rad cap) 0.068 % / 2.4 %.
#[test]
fn broad_lobes_read_a_level_fine_enough_for_a_small_bright_source() {
    let (f, med, p99) = filter_on_the_sun_sky(512, 256, 12, 300, (1.0, 4.0));
    eprintln!("broad lobes: median {:.4} %, p99 {:.3} %", 100.0 * med, 100.0 * p99);
    assert!(med < 5e-4 && p99 < 5e-3, "median {med}, p99 {p99}");
    assert_eq!(f.level_for(1.0), f.level_for(40.0), "every broad lobe reads the level of the cap");
}

/// A small source (64×32: degrees past its width alias onto the
/// constant's orders) with sharp shells: the volume by harmonics still keeps
/// a constant, its sharp shells by row kernels.
#[test]
fn harmonics_keep_a_constant_on_a_small_source() {
    let c = [0.7f32, 1.3, 2.9];
    for (w, h) in [(64, 32), (128, 64)] {
        let f = Filter::new(&Image::filled(w, h, c), Quality::Default.params());
        let vol = Volume::bake(&f, 16, RadiusMap { kind: RadiusKind::Log, s_max: 1024.0, rho_min: 0.15 }, Evaluation::Harmonics, &NoProgress);
        let mut rng = SplitMix64(3);
        for _ in 0..500 {
            let (d, s) = (rng.unit_vector(), rng.log_uniform(1.0, 1024.0));
            assert!(close(vol.sample(d, s), c, 1e-5), "{w}×{h} at {d:?} s={s}: {:?}", vol.sample(d, s));
        }
    }
}

#[test]
fn layouts_match_exact_reference_at_small_sizes() {
    // Smooth sky: tight tolerances. With a sun 4000x the sky, the far tails
    // of sharp lobes (where the sun still dominates S) are exponential across
    // a texel and bilinear interpolation is off by tens of percent there, on
    // any texel grid; p99 then measures that, the median stays small.
    // Domes interpolate linearly between vertices σ/2.5 apart (before the
    // layout interpolates again): a looser p99 on the smooth sky.
    for (ev, smooth_p99, sun_p99) in
        [(Evaluation::TexelCentres, 3e-2, 0.6), (Evaluation::RowKernels, 3e-2, 0.6), (Evaluation::Domes, 5e-2, 0.8), (Evaluation::Harmonics, 3e-2, 0.6)]
    {
        for (sun, med_tol, p99_tol) in [(0.0, 5e-3, smooth_p99), (2000.0, 1e-2, sun_p99)] {
            check_layouts(&sky(256, 128, sun), ev, med_tol, p99_tol);
        }
    }
}

fn check_layouts(im: &Image, ev: Evaluation, med_tol: f64, p99_tol: f64) {
    let env = Environment::LatLong(im.clone());
    let r = ExactReference::new(&env);
    let f = Filter::new(im, Quality::Default.params());
    let s_max = 64.0;
    let chain = CubeChain::bake(&f, 32, LevelMap::resolution_matched(32, 6, s_max), ev, &NoProgress);
    let vol = Volume::bake(&f, 48, RadiusMap { kind: RadiusKind::Sqrt, s_max, rho_min: 0.25 }, ev, &NoProgress);
    let mut rng = SplitMix64(5);
    let (mut ec, mut evol) = (vec![], vec![]);
    for i in 0..600 {
        let d = rng.unit_vector();
        // The cube at its levels' own shininess (angular interpolation alone);
        // the volume anywhere in [1, s_max].
        let k = i % (chain.map.unit_level().round() as usize + 1);
        let sc = chain.map.shininess(k);
        ec.push(relative_error(chain.sample(d, sc).map(|v| v as f64), r.eval(d, sc)));
        let s = rng.log_uniform(1.0, s_max);
        evol.push(relative_error(vol.sample(d, s).map(|v| v as f64), r.eval(d, s)));
    }
    for (name, e) in [("cube", &ec), ("volume", &evol)] {
        let (med, p99) = (quantile(e, 0.5), quantile(e, 0.99));
        eprintln!("{ev:?} {name}: median {med}, p99 {p99}");
        assert!(med < med_tol && p99 < p99_tol, "{name}: median {med}, p99 {p99}");
    }
}

#[test]
fn cube_sampling_is_continuous_across_edges_and_corners() {
    // A smooth field stored at texel centres; sampling just either side of
    // every edge and near every corner must agree (a wrong neighbour jumps).
    let n = 8;
    let field = |d: DVec3| (1.0 + 0.5 * d.x + 0.3 * d.y - 0.2 * d.z) as f32;
    let mut data = vec![[0.0f32; 3]; 6 * n * n];
    for f in 0..6 {
        for j in 0..n {
            for i in 0..n {
                let v = field(dir::cube_texel_dir(f, i, j, n));
                data[(f * n + j) * n + i] = [v, v, v];
            }
        }
    }
    let mut rng = SplitMix64(9);
    let mut worst = 0.0f32;
    for _ in 0..5000 {
        let d = rng.unit_vector();
        let v = sample_cube_level(&data, n, d)[0];
        worst = worst.max((v - field(d)).abs());
        // A nudge across whatever edge is nearest changes little.
        let e = d + DVec3::new(1e-7, -1e-7, 1e-7);
        assert!((sample_cube_level(&data, n, e)[0] - v).abs() < 1e-4);
    }
    // Bilinear error of a smooth field on an 8×8 face is small everywhere,
    // including at the corners where three faces meet.
    assert!(worst < 0.02, "worst {worst}");
    for corner in [DVec3::new(1.0, 1.0, 1.0), DVec3::new(-1.0, 1.0, -1.0), DVec3::new(1.0, -1.0, -1.0)] {
        let c = corner.normalize();
        assert!((sample_cube_level(&data, n, c)[0] - field(c)).abs() < 0.02);
    }
    // Along each edge, approaching from either face gives the same value.
    for f in 0..6 {
        let (nrm, t, b) = dir::face_frame(f);
        for k in 0..20 {
            let s = -0.95 + 1.9 * k as f64 / 19.0;
            let inside = nrm + t * (1.0 - 1e-9) + b * s;
            let outside = nrm + t * (1.0 + 1e-9) + b * s;
            let (vi, vo) = (sample_cube_level(&data, n, inside)[0], sample_cube_level(&data, n, outside)[0]);
            assert!((vi - vo).abs() < 1e-5, "face {f} s={s}: {vi} vs {vo}");
        }
    }
}

#[test]
fn volume_trilinear_reproduces_linear_fields() {
    let n = 10;
    let c = |i: usize| 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
    let mut data = vec![[0.0f32; 3]; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                data[(k * n + j) * n + i] = [c(i) as f32, c(j) as f32, c(k) as f32];
            }
        }
    }
    let vol = Volume { size: n, map: RadiusMap { kind: RadiusKind::Log, s_max: 100.0, rho_min: 0.1 }, data };
    let mut rng = SplitMix64(1);
    for _ in 0..200 {
        let p = rng.unit_vector() * 0.8;
        let v = vol.sample_texcoord(DVec3::splat(0.5) + 0.5 * p);
        for a in 0..3 {
            assert!((v[a] as f64 - p[a]).abs() < 1e-5, "{p:?} -> {v:?}");
        }
    }
}

#[test]
fn shininess_maps_round_trip() {
    for kind in [RadiusKind::Sqrt, RadiusKind::Log] {
        let m = RadiusMap { kind, s_max: 2048.0, rho_min: 0.2 };
        assert!((m.rho(1.0) - 0.2).abs() < 1e-12 && (m.rho(2048.0) - 1.0).abs() < 1e-12);
        for s in [1.0, 3.7, 100.0, 2047.0] {
            assert!((m.shininess(m.rho(s)) / s - 1.0).abs() < 1e-9);
        }
        assert!(m.rho(10.0) < m.rho(11.0));
    }
    let l = LevelMap::new(1024.0, 1.0, 8);
    for k in 0..8 {
        assert!((l.lod(l.shininess(k)) - k as f64).abs() < 1e-9);
    }
    assert!((l.shininess(7) - 1.0).abs() < 1e-9);
    assert_eq!(l.lod(1e6), 0.0);
    assert_eq!(l.lod(0.01), 7.0);
    let m = LevelMap::resolution_matched(256, 8, 2048.0);
    assert!((m.shininess(6) - 1.0).abs() < 1e-9 && (m.unit_level() - 6.0).abs() < 1e-9);
    assert!(m.shininess(7) < 1.0);
}

#[test]
fn cube_environment_bakes_like_its_latlong() {
    // The same smooth field as a cube and as a lat-long must filter alike.
    let n = 32;
    let field = |d: DVec3| [(1.0 + d.x) as f32, (1.5 + d.y) as f32, (1.2 - 0.5 * d.z) as f32];
    let mut cube = CubeFaces::new(n);
    for f in 0..6 {
        for j in 0..n {
            for i in 0..n {
                cube.face_mut(f)[j * n + i] = field(dir::cube_texel_dir(f, i, j, n));
            }
        }
    }
    let env = Environment::Cube(cube);
    let ll = env.to_latlong();
    assert_eq!((ll.width, ll.height), (128, 64));
    let f = Filter::new(&ll, Quality::Default.params());
    let r = ExactReference::new(&env);
    let mut rng = SplitMix64(2);
    for _ in 0..100 {
        let d = rng.unit_vector();
        let s = rng.log_uniform(1.0, 30.0);
        let e = relative_error(f.eval(d, s).map(|v| v as f64), r.eval(d, s));
        assert!(e < 5e-3, "{d:?} s={s}: {e}");
    }
}

#[test]
fn row_kernels_agree_with_direct_evaluation_including_the_poles() {
    // A sharp lobe (s = 2000), so latlong_map computes its polar rows by FFT;
    // sample the layout right at, near and away from the poles.
    let im = sky(512, 256, 0.0);
    let f = Filter::new(&im, Quality::Default.params());
    let s = 2000.0;
    let polar = f.polar_cap(s);
    assert!(polar > 0.0, "the polar path must be exercised");
    let direct = CubeChain::bake(&f, 64, LevelMap::resolution_matched(64, 1, s), Evaluation::TexelCentres, &NoProgress);
    let rows = CubeChain::bake(&f, 64, LevelMap::resolution_matched(64, 1, s), Evaluation::RowKernels, &NoProgress);
    let (mut errs, mut polar_errs) = (vec![], vec![]);
    for (k, (a, b)) in direct.levels[0].iter().zip(&rows.levels[0]).enumerate() {
        let e = relative_error(b.map(|v| v as f64), a.map(|v| v as f64));
        errs.push(e);
        let (face, i, j) = (k / (64 * 64), k % 64, (k / 64) % 64);
        if msenv_core::dir::cube_texel_dir(face, i, j, 64).y.abs() > polar.cos() {
            polar_errs.push(e);
        }
    }
    let (med, max) = (quantile(&errs, 0.5), quantile(&errs, 1.0));
    assert!(med < 2e-3 && max < 3e-2, "median {med}, max {max}");
    // Within the polar caps (the FFT rows, resampled across the pole) as
    // everywhere, the +Y and -Y face centres included. This catches gross
    // failures there (rows left at 0, a wrong scale); the FFT rows' own
    // check against the direct kernel, to f32 rounding, is
    // `polar_rows_by_fft_match_the_direct_row_kernel` (filter/rows.rs).
    assert!(polar_errs.len() > 50, "{} polar texels", polar_errs.len());
    let (med, max) = (quantile(&polar_errs, 0.5), quantile(&polar_errs, 1.0));
    assert!(med < 2e-3 && max < 3e-2, "polar caps: median {med}, max {max}");
    for f in [2usize, 3] {
        let i = (f * 64 + 32) * 64 + 32;
        let e = relative_error(rows.levels[0][i].map(|v| v as f64), direct.levels[0][i].map(|v| v as f64));
        assert!(e < 2e-3, "pole face {f}: {e}");
    }
}

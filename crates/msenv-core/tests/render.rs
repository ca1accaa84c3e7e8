//! The renderer and the brute-force references, from analytic truths.

mod common;
use common::sky;
use glam::{Vec2, Vec3};
use msenv_core::dir;
use msenv_core::env::Environment;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, LevelMap, RadiusKind, RadiusMap, Volume};
use msenv_core::metrics::ImageDiff;
use msenv_core::progress::NoProgress;
use msenv_core::render::brute::{Model, Reference, render_reference};
use msenv_core::render::material::{Colour, Material, ShininessSource, Texture};
use msenv_core::render::mesh::Mesh;
use msenv_core::render::raster::GBuffer;
use msenv_core::render::scene::{Camera, Object, Projection, Scene, reflect};
use msenv_core::render::shade::{Background, FastModel, Lookup, render_cpu, shade_gbuffer};
use msenv_core::DVec3;

fn ortho_sphere_scene(size: usize, material: Material) -> Scene {
    Scene {
        camera: Camera {
            position: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            projection: Projection::Orthographic { view_height: 2.2 },
            width: size,
            height: size,
        },
        objects: vec![Object { mesh: Mesh::sphere(256, 128), material }],
        env_rotation_deg: 0.0,
        exposure: 1.0,
        brdf: Default::default(),
    }
}

/// The world point an orthographic pixel centre looks at, in the z = 0 plane.
fn ortho_xy(x: usize, y: usize, size: usize) -> (f64, f64) {
    let px = ((x as f64 + 0.5) / size as f64 * 2.0 - 1.0) * 1.1;
    let py = (1.0 - (y as f64 + 0.5) / size as f64 * 2.0) * 1.1;
    (px, py)
}

#[test]
fn orthographic_unit_sphere_gbuffer_matches_analytic_normals() {
    let n = 96;
    let scene = ortho_sphere_scene(n, Material::default());
    let g = GBuffer::new(&scene);
    let mut worst = 0.0f64;
    for y in 0..n {
        for x in 0..n {
            let (px, py) = ortho_xy(x, y, n);
            let r2 = px * px + py * py;
            let i = y * n + x;
            // The tessellated silhouette lies within 1 − cos(π/256) of r = 1.
            if r2 < 0.995 {
                assert_eq!(g.mask[i], 1.0, "pixel ({x},{y}) r²={r2} should be covered");
                let want = DVec3::new(px, py, (1.0 - r2).sqrt());
                let got = DVec3::new(g.n[i][0] as f64, g.n[i][1] as f64, g.n[i][2] as f64);
                let ang = want.dot(got).clamp(-1.0, 1.0).acos();
                // Beyond r = 0.95 the normal turns fast; there the
                // faceted position moves it by more than interpolation error.
                if r2 < 0.9 {
                    worst = worst.max(ang);
                }
                // Orthographic: V is the camera's back direction everywhere.
                assert!((g.v[i][2] - 1.0).abs() < 1e-6 && g.v[i][0].abs() < 1e-6);
            } else if r2 > 1.0 {
                assert_eq!(g.mask[i], 0.0, "pixel ({x},{y}) r²={r2} should be empty");
            }
        }
    }
    assert!(worst < 2e-3, "worst normal error {worst} rad");
}

#[test]
fn white_furnace_reference_and_fast_path() {
    let c = 0.7f32;
    let im = Image::filled(256, 128, [c; 3]);
    let env = Environment::LatLong(im.clone());
    let reference = Reference::new(&env);
    // Every model at normal incidence, the exact one everywhere: the
    // constant comes back (kd + ks = 1 here).
    for s in [0.0, 1.0, 10.0, 100.0] {
        for model in [Model::Exact, Model::Phong, Model::Modified] {
            let (d, p) = reference.point(model, DVec3::Y, DVec3::Y, s);
            for ch in 0..3 {
                assert!((d[ch] - c as f64).abs() < 2e-4, "diffuse {d:?}");
                assert!((p[ch] - c as f64).abs() < 2e-3, "{model:?} s={s}: {p:?}");
            }
        }
        // At grazing view the horizon cuts the Phong lobe: less than c.
        let v = DVec3::new(0.99, 0.141, 0.0).normalize();
        let (_, p) = reference.point(Model::Phong, DVec3::Y, v, s.max(1.0));
        assert!(p[0] < c as f64 * 0.95, "{p:?}");
        let (_, e) = reference.point(Model::Exact, DVec3::Y, v, s);
        assert!((e[0] - c as f64).abs() < 2e-3);
    }
    // The fast path: the renderer's image of a sphere is kd·c + ks·c.
    let f = Filter::new(&im, Quality::Default.params());
    let vol = Volume::bake(&f, 24, RadiusMap { kind: RadiusKind::Log, s_max: 256.0, rho_min: 0.2 }, Evaluation::TexelCentres, &NoProgress);
    let mat = Material { kd: Colour::Const([0.25; 3]), ks: Colour::Const([0.75; 3]), shininess: ShininessSource::Const(40.0) };
    let scene = ortho_sphere_scene(32, mat);
    let img = render_cpu(&scene, &vol, &Background::LatLong(&im), 4, FastModel::Prefiltered);
    for p in &img.data {
        for ch in 0..3 {
            assert!((p[ch] - c).abs() < 2e-3, "{p:?}");
        }
    }
}

#[test]
fn skipping_negligible_texels_changes_nothing_measurable() {
    let env = Environment::LatLong(sky(256, 128, 2000.0));
    let mut full = Reference::new(&env);
    let skip = Reference::new(&env);
    full.no_skip = true;
    let mut rng = msenv_core::rng::SplitMix64(7);
    for _ in 0..40 {
        let n = rng.unit_vector();
        let v = (n + rng.unit_vector()).normalize();
        let s = 1000f64.powf(rng.next_f64());
        for model in [Model::Exact, Model::Phong, Model::Modified] {
            let (d0, p0) = full.point(model, n, v, s);
            let (d1, p1) = skip.point(model, n, v, s);
            for c in 0..3 {
                assert!((d0[c] - d1[c]).abs() <= 1e-12 * d0[c].abs().max(1e-300));
                assert!((p0[c] - p1[c]).abs() <= skip.skipped_bound(s) + 1e-12 * p0[c].abs(), "{model:?} s={s} {p0:?} {p1:?}");
            }
        }
    }
}

#[test]
fn single_texel_reference_matches_closed_form() {
    let (w, h) = (64, 32);
    let (tx, ty) = (20, 9);
    let mut im = Image::new(w, h);
    im.set(tx, ty, [5.0, 2.0, 1.0]);
    let w0 = dir::latlong_texel_dir(tx, ty, w, h);
    let da = dir::latlong_texel_solid_angle(ty, w, h);
    let reference = Reference::new(&Environment::LatLong(im));
    let n = DVec3::new(0.3, 0.8, -0.2).normalize();
    let v = DVec3::new(-0.1, 0.5, 0.4).normalize();
    let r = reflect(n, v);
    let s = 7.0;
    let (d, p) = reference.point(Model::Modified, n, v, s);
    let want_d = 5.0 * da * n.dot(w0).max(0.0) / std::f64::consts::PI;
    let want_p = 5.0 * da * (s + 2.0) / (2.0 * std::f64::consts::PI) * r.dot(w0).max(0.0).powf(s) * n.dot(w0).max(0.0);
    assert!((d[0] - want_d).abs() < 1e-12 * want_d.max(1e-12), "{d:?} {want_d}");
    assert!((p[0] - want_p).abs() < 1e-12 * want_p.max(1e-12), "{p:?} {want_p}");
}

/// A shininess texture: 8 vertical bands from g = 0 to g = 1.
fn bands() -> Texture {
    Texture { width: 64, height: 4, data: (0..256).map(|i| [((i % 64) / 8) as f32 / 7.0; 3]).collect() }
}

#[test]
fn fast_path_matches_exact_reference_at_small_sizes() {
    let im = sky(512, 256, 300.0);
    let env = Environment::LatLong(im.clone());
    let mat = Material {
        kd: Colour::Const([0.1, 0.1, 0.1]),
        ks: Colour::Const([0.8, 0.8, 0.8]),
        shininess: ShininessSource::Exponential { texture: bands(), min: 1.0, max: 256.0 },
    };
    let mut scene = ortho_sphere_scene(64, mat);
    scene.camera.projection = Projection::Perspective { fov_y_deg: 30.0 };
    scene.camera.position = Vec3::new(0.0, 1.0, 4.5);
    let g = GBuffer::new(&scene);
    let reference = Reference::new(&env);
    let bg = |d: DVec3| msenv_core::render::shade::sample_latlong_bilinear(&im, d);
    let exact = render_reference(&scene, &g, &reference, Model::Exact, &bg, &NoProgress);
    let f = Filter::new(&im, Quality::Default.params());
    let vol = Volume::bake(&f, 96, RadiusMap { kind: RadiusKind::Log, s_max: 256.0, rho_min: 0.15 }, Evaluation::TexelCentres, &NoProgress);
    let chain = CubeChain::bake(&f, 64, LevelMap::resolution_matched(64, 7, 256.0), Evaluation::TexelCentres, &NoProgress);
    let mask: Vec<bool> = g.mask.iter().map(|&m| m > 0.5).collect();
    let exposure = 0.5;
    let check = |map: &dyn Lookup, name: &str, mean_tol: f64, p999_tol: f64| {
        let fast = shade_gbuffer(&scene, &g, map, &Background::LatLong(&im), FastModel::Prefiltered);
        let d = ImageDiff::from_linear(&fast.data, &exact.data, Some(&mask), exposure);
        eprintln!("{name}: {d:?}");
        assert!(d.pixels > 1000);
        for c in 0..3 {
            assert!(d.mean[c] <= mean_tol && d.p999[c] <= p999_tol, "{name}: {d:?}");
        }
    };
    // The volume at the targets (mean ≤ 0.25, p99.9 ≤ 3; measured
    // 0.13 and 3); the cube chain, which blends two levels 3.5× apart in s,
    // at what it gives (measured mean 0.79, p99.9 31).
    check(&vol, "volume 96³", 0.25, 3.0);
    check(&chain, "cube 64²", 1.0, 40.0);
    // Outside the mask both show the same background.
    let fast = shade_gbuffer(&scene, &g, &vol, &Background::LatLong(&im), FastModel::Prefiltered);
    let bgmask: Vec<bool> = mask.iter().map(|m| !m).collect();
    assert_eq!(ImageDiff::from_linear(&fast.data, &exact.data, Some(&bgmask), exposure).max, [0; 3]);
}

#[test]
fn uv_projection_for_meshes_without_uvs() {
    let mut m = Mesh::sphere(32, 16);
    let want = m.uvs.clone();
    m.uvs.clear();
    m.ensure_uvs();
    // The spherical projection of a unit sphere is its own lat-long UVs
    // (away from the seam, where the duplicated column may take u = 0 or 1).
    for (a, b) in m.uvs.iter().zip(&want) {
        if b.x > 0.01 && b.x < 0.99 && b.y > 0.01 && b.y < 0.99 {
            assert!((*a - *b).length() < 1e-4, "{a} {b}");
        }
    }
    let _ = Vec2::ZERO;
}


/// The Phong models' tables (render::horizon) in the fast path: under a
/// uniform sky `ks·H·S` and `ks·M·S` are the phong and modified references
/// (to the table's interpolation and the sky's texel sums); under a real
/// sky they bring the fast path closer to those references than the
/// prefilterable model alone, every shininess band.
#[test]
fn horizon_tables_bring_the_fast_path_to_the_phong_models() {
    let c = 0.6f32;
    let flat = Image::filled(256, 128, [c; 3]);
    let reference = Reference::new(&Environment::LatLong(flat.clone()));
    let f = Filter::new(&flat, Quality::Default.params());
    let vol = Volume::bake(&f, 24, RadiusMap { kind: RadiusKind::Log, s_max: 256.0, rho_min: 0.2 }, Evaluation::TexelCentres, &NoProgress);
    let mut rng = msenv_core::rng::SplitMix64(9);
    for _ in 0..200 {
        let n = rng.unit_vector();
        let v = (n + 1.2 * rng.unit_vector()).normalize();
        if n.dot(v) <= 0.0 {
            continue;
        }
        let s = rng.log_uniform(0.5, 200.0);
        let p = msenv_core::render::material::SurfaceParams { kd: [0.0; 3], ks: [1.0; 3], s, r: 0.0 };
        for (fm, m) in [(FastModel::Phong, Model::Phong), (FastModel::Modified, Model::Modified)] {
            let fast = msenv_core::render::shade::shade_point(&vol, &glam::DMat3::IDENTITY, n, v, &p, fm)[0] as f64;
            let want = reference.point(m, n, v, s).1[0];
            assert!((fast - want).abs() < 8e-3 * c as f64, "{fm:?} s={s} N·V={}: {fast} vs {want}", n.dot(v));
        }
    }
    // A real sky, a sphere with shininess in bands from 1 to 256.
    let im = sky(256, 128, 300.0);
    let env = Environment::LatLong(im.clone());
    let mat = Material { kd: Colour::Const([0.1; 3]), ks: Colour::Const([0.8; 3]), shininess: ShininessSource::Exponential { texture: bands(), min: 1.0, max: 256.0 } };
    let mut scene = ortho_sphere_scene(48, mat);
    scene.camera.projection = Projection::Perspective { fov_y_deg: 30.0 };
    scene.camera.position = Vec3::new(0.0, 1.0, 4.5);
    let g = GBuffer::new(&scene);
    let reference = Reference::new(&env);
    let bg = |d: DVec3| msenv_core::render::shade::sample_latlong_bilinear(&im, d);
    let f = Filter::new(&im, Quality::Default.params());
    let vol = Volume::bake(&f, 64, RadiusMap { kind: RadiusKind::Log, s_max: 256.0, rho_min: 0.15 }, Evaluation::TexelCentres, &NoProgress);
    let mask: Vec<bool> = g.mask.iter().map(|&m| m > 0.5).collect();
    for m in [Model::Phong, Model::Modified] {
        let truth = render_reference(&scene, &g, &reference, m, &bg, &NoProgress);
        let table = if m == Model::Phong { FastModel::Phong } else { FastModel::Modified };
        let mean = |fm: FastModel| ImageDiff::from_linear(&shade_gbuffer(&scene, &g, &vol, &Background::LatLong(&im), fm).data, &truth.data, Some(&mask), 0.5).mean_max_channel();
        let (without, with) = (mean(FastModel::Prefiltered), mean(table));
        eprintln!("vs {}: prefiltered {without:.3}, with the table {with:.3}", m.name());
        // Measured: phong 6.18 → 1.51, modified 23.7 → 0.42 (this sky's sun is 300× the sky:
        // what the table cannot know is where the light is below the horizon).
        assert!(with < 0.5 * without, "{m:?}: {with} vs {without}");
    }
}

/// The diffuse term of a lat-long panorama in closed form per row (prefix
/// sums over the run of texels above the surface) is the texel sum: on
/// noise (every texel different), at random normals and at the awkward
/// ones — the poles, the seam (φ_N = ±π), a normal in the equator's plane.
#[test]
fn diffuse_rows_are_the_texel_sum() {
    let mut rng = msenv_core::rng::SplitMix64(21);
    let (w, h) = (96, 48);
    let im = Image::from_fn(w, h, |_, _| [rng.next_f64() as f32, 2.0 * rng.next_f64() as f32, 0.0]);
    let env = Environment::LatLong(im);
    let rows = Reference::new(&env);
    let mut texels = Reference::new(&env);
    texels.no_skip = true;
    let mut normals: Vec<DVec3> = (0..300).map(|_| rng.unit_vector()).collect();
    normals.extend([DVec3::Y, -DVec3::Y, DVec3::new(0.0, 0.3, 1.0).normalize(), DVec3::new(1e-12, 0.2, 1.0).normalize(), DVec3::new(-1e-12, -0.4, 1.0).normalize(), DVec3::X, DVec3::new(0.0, 0.0, -1.0)]);
    for n in normals {
        let (a, b) = (rows.diffuse(n), texels.diffuse(n));
        for c in 0..2 {
            assert!((a[c] - b[c]).abs() <= 1e-12 * b[c].abs().max(1e-300), "n = {n}: {a:?} vs {b:?}");
        }
    }
}

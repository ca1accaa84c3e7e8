//! The GGX split sum in the fast path (issue 12) against its references:
//! the white furnace in closed form, one bright texel, and a sphere whose
//! roughness varies over its surface against `Model::SplitSum` (the maps'
//! own error, the target) and `Model::Ggx` (the truth).

mod common;
use common::sky;
use glam::Vec3;
use msenv_core::DVec3;
use msenv_core::env::Environment;
use msenv_core::filter::{Filter, Quality};
use msenv_core::ibl::{IblChain, IblLobe, IblVolume, RoughnessMapping, RoughnessRadius, RoughnessRadiusKind};
use msenv_core::image::Image;
use msenv_core::metrics::ImageDiff;
use msenv_core::microfacet::dfg::ggx_dfg;
use msenv_core::microfacet::reference::MicrofacetReference;
use msenv_core::microfacet::{Alpha, PerceptualRoughness};
use msenv_core::progress::NoProgress;
use msenv_core::render::brute::{Model, Reference, render_reference};
use msenv_core::render::material::{Brdf, Colour, MetallicRoughness, ShininessSource, Texture};
use msenv_core::render::mesh::Mesh;
use msenv_core::render::raster::GBuffer;
use msenv_core::render::scene::{Camera, Object, Projection, Scene};
use msenv_core::render::shade::{Background, Shading, shade_gbuffer_with};
use msenv_core::render::split_sum::{DFG_SIZE, DfgTable, RoughLookup, SplitSum};

fn sphere_scene(size: usize, material: msenv_core::render::material::Material) -> Scene {
    Scene {
        camera: Camera {
            position: Vec3::new(0.0, 1.0, 4.5),
            target: Vec3::ZERO,
            up: Vec3::Y,
            projection: Projection::Perspective { fov_y_deg: 30.0 },
            width: size,
            height: size,
        },
        objects: vec![Object { mesh: Mesh::sphere(256, 128), material }],
        env_rotation_deg: 20.0,
        exposure: 1.0,
        brdf: Brdf::Ggx,
    }
}

/// Roughness in 8 vertical bands from 0.2 to 0.9; metallic in two halves.
fn banded() -> msenv_core::render::material::Material {
    let rough = Texture { width: 64, height: 4, data: (0..256).map(|i| [0.2 + 0.1 * ((i % 64) / 8) as f32; 3]).collect() };
    let metal = Texture { width: 2, height: 1, data: vec![[1.0; 3], [0.0; 3]] };
    MetallicRoughness { base: Colour::Const([0.95, 0.7, 0.4]), metallic: Colour::Texture(metal), roughness: ShininessSource::Roughness(rough) }.material()
}

/// White furnace: under a constant environment L the truth is
/// `L·(c_diff + F0·A + B)` with the DFG integrals at the pixel's own
/// (N·V, r). The full GGX reference, the split-sum reference and the fast
/// path (its table read bilinearly, the maps exact for a constant) agree.
#[test]
fn white_furnace_split_sum() {
    let c = 0.8f32;
    let im = Image::filled(256, 128, [c; 3]);
    let env = Environment::LatLong(im.clone());
    let reference = Reference::new(&env);
    let f = Filter::new(&im, Quality::Default.params());
    let radius = RoughnessRadius { kind: RoughnessRadiusKind::Linear, r_min: 0.18, rho_min: 0.15 };
    let vol = IblVolume::bake(&f, 16, IblLobe::Ggx, radius, msenv_core::filter::Evaluation::TexelCentres, &NoProgress).unwrap();
    let irr = IblChain::bake(&f, 8, IblLobe::Lambertian, RoughnessMapping::Gltf, 1, msenv_core::filter::Evaluation::TexelCentres, &NoProgress).unwrap();
    let dfg = DfgTable::new(DFG_SIZE);
    let ss = SplitSum { specular: &vol, sharp: None, irradiance: &irr, dfg: &dfg };
    let mut rng = msenv_core::rng::SplitMix64(11);
    for &r in &[0.25, 0.5, 0.8, 1.0] {
        for &mu in &[0.15, 0.5, 0.95] {
            let n = rng.unit_vector();
            let (t, _) = msenv_core::dir::orthonormal_basis(n);
            let v = (mu * n + (1.0 - mu * mu).sqrt() * t).normalize();
            for (kd, ks) in [([0.0f32; 3], [1.0f32; 3]), ([0.6; 3], [0.04; 3])] {
                let (a, b) = ggx_dfg(n.dot(v), Alpha(r * r)).unwrap();
                let want = c as f64 * (kd[0] as f64 + ks[0] as f64 * a + b);
                let d = reference.diffuse(n)[0];
                for model in [Model::Ggx, Model::SplitSum] {
                    let got = kd[0] as f64 * d + reference.microfacet_specular(model, n, v, r, ks)[0];
                    assert!((got - want).abs() <= 3e-3 * want, "{model:?} r={r} μ={mu}: {got} vs {want}");
                }
                let p = msenv_core::render::material::SurfaceParams { kd, ks, s: 0.0, r };
                let fast = ss.shade(&glam::DMat3::IDENTITY, n, v, &p, Some(&im))[0] as f64;
                assert!((fast - want).abs() <= 4e-3 * want, "fast r={r} μ={mu}: {fast} vs {want}");
            }
        }
    }
    // Below the volume's r_min the fast path blends the panorama (the
    // mirror) into the r_min shell: a constant sky stays exact there too.
    for &r in &[0.0, 0.05, 0.12, 0.17] {
        for &mu in &[0.15, 0.5, 0.95] {
            let n = rng.unit_vector();
            let (t, _) = msenv_core::dir::orthonormal_basis(n);
            let v = (mu * n + (1.0 - mu * mu).sqrt() * t).normalize();
            let (a, b) = ggx_dfg(n.dot(v), Alpha(f64::max(r, msenv_core::shininess::MIN_ROUGHNESS).powi(2))).unwrap();
            let want = c as f64 * (a + b);
            let p = msenv_core::render::material::SurfaceParams { kd: [0.0; 3], ks: [1.0; 3], s: 0.0, r };
            let fast = ss.shade(&glam::DMat3::IDENTITY, n, v, &p, Some(&im))[0] as f64;
            assert!((fast - want).abs() <= 4e-3 * want, "fast r={r} μ={mu}: {fast} vs {want}");
        }
    }
}

/// One bright texel: `Reference::ggx_specular` (run culling) is the
/// independent per-texel sum of `MicrofacetReference`, and skipping runs
/// below the surface changes nothing.
#[test]
fn ggx_reference_culls_only_zeros() {
    let im = sky(128, 64, 500.0);
    let env = Environment::LatLong(im);
    let fast = Reference::new(&env);
    let mut full = Reference::new(&env);
    full.no_skip = true;
    let m = MicrofacetReference::new(&env);
    let mut rng = msenv_core::rng::SplitMix64(3);
    for _ in 0..20 {
        let n = rng.unit_vector();
        let v = (n + 0.8 * rng.unit_vector()).normalize();
        if n.dot(v) <= 0.01 {
            continue;
        }
        // Lobes the texel sum resolves (α ≥ 3h: r ≥ 0.38 here); narrower
        // ones get a near field (`narrow_lobes_pass_the_white_furnace`).
        let r = PerceptualRoughness(0.4 + 0.6 * rng.next_f64());
        let a = m.ggx_specular(n, v, r, [0.5, 0.04, 1.0]).unwrap();
        let b = fast.ggx_specular(n, v, r, [0.5, 0.04, 1.0]).unwrap();
        let c = full.ggx_specular(n, v, r, [0.5, 0.04, 1.0]).unwrap();
        for ch in 0..3 {
            assert!((a[ch] - b[ch]).abs() <= 1e-12 * a[ch].abs().max(1e-300), "{a:?} {b:?}");
            assert_eq!(b[ch], c[ch]);
        }
    }
}

/// White furnace for lobes narrower than the texels: under a constant
/// environment both microfacet references give the DFG albedo `F0·A + B`
/// (the split sum's prefilter is 1) to 10⁻³ from r = 0.01 (α = 10⁻⁴),
/// where the texel centres alone weigh the lobe by up to 150× its mass, at
/// views from normal to grazing (N·V = 0.01: the full lobe about R is then
/// 100× narrower across the plane of incidence than along it).
#[test]
fn narrow_lobes_pass_the_white_furnace() {
    let env = Environment::LatLong(Image::filled(256, 128, [1.0; 3]));
    let rf = Reference::new(&env);
    // The DFG integrals by a rule 4× finer than the table's (whose stated
    // error, 10⁻³ absolute, is this test's whole margin).
    let fine = msenv_core::microfacet::dfg::DfgQuadrature::new(80, 64);
    let mut rng = msenv_core::rng::SplitMix64(9);
    for r in [0.01, 0.05, 0.15] {
        let kernel = msenv_core::filter::Kernel::ggx(Alpha(r * r)).unwrap();
        for nv in [0.9, 0.5, 0.1, 0.03, 0.01] {
            let n = rng.unit_vector();
            let (t, _) = msenv_core::dir::orthonormal_basis(n);
            let v = nv * n + (1.0f64 - nv * nv).sqrt() * t;
            let p = rf.prefiltered(rng.unit_vector(), &kernel)[0];
            assert!((p - 1.0).abs() < 1e-4, "r {r}: prefilter of a constant {p}");
            let got = rf.ggx_specular(n, v, PerceptualRoughness(r), [0.5; 3]).unwrap()[0];
            let (a, b) = fine.ggx_dfg(n.dot(v), Alpha(r * r)).unwrap();
            let want = 0.5 * a + b;
            assert!((got - want).abs() < 1e-3 * want, "r {r}, N·V {nv}: {got} against the DFG's {want}");
        }
    }
}

/// A sphere whose roughness and metalness vary over the surface, under a
/// sky with a sun 300× brighter: the fast path against the split sum with
/// exact parts — the maps' and the table's error, the target mean
/// 8-bit ≤ 0.25 — and against the full GGX integral (measured, printed).
#[test]
fn split_sum_fast_path_matches_its_reference() {
    let im = sky(256, 128, 300.0);
    let env = Environment::LatLong(im.clone());
    let scene = sphere_scene(48, banded());
    let g = GBuffer::new(&scene);
    let reference = Reference::new(&env);
    let bg = |d: DVec3| msenv_core::render::shade::sample_latlong_bilinear(&im, d);
    let exact_ss = render_reference(&scene, &g, &reference, Model::SplitSum, &bg, &NoProgress);
    let truth = render_reference(&scene, &g, &reference, Model::Ggx, &bg, &NoProgress);
    let f = Filter::new(&im, Quality::Default.params());
    let radius = RoughnessRadius { kind: RoughnessRadiusKind::Linear, r_min: 0.18, rho_min: 0.15 };
    let vol = IblVolume::bake(&f, 64, IblLobe::Ggx, radius, msenv_core::filter::Evaluation::TexelCentres, &NoProgress).unwrap();
    let chain = IblChain::bake(&f, 64, IblLobe::Ggx, RoughnessMapping::Gltf, 7, msenv_core::filter::Evaluation::TexelCentres, &NoProgress).unwrap();
    let irr = IblChain::bake(&f, 32, IblLobe::Lambertian, RoughnessMapping::Gltf, 1, msenv_core::filter::Evaluation::TexelCentres, &NoProgress).unwrap();
    let dfg = DfgTable::new(DFG_SIZE);
    let mask: Vec<bool> = g.mask.iter().map(|&m| m > 0.5).collect();
    let exposure = 0.5;
    let run = |spec: &dyn RoughLookup| shade_gbuffer_with(&scene, &g, &Shading::SplitSum(SplitSum { specular: spec, sharp: None, irradiance: &irr, dfg: &dfg }), &Background::LatLong(&im));
    let vol_img = run(&vol);
    let d = ImageDiff::from_linear(&vol_img.data, &exact_ss.data, Some(&mask), exposure);
    eprintln!("ggx volume 64³ vs split-sum reference: {d:?}");
    assert!(d.pixels > 1000);
    for c in 0..3 {
        assert!(d.mean[c] <= 0.25, "volume: {d:?}");
    }
    let chain_img = run(&chain);
    let dc = ImageDiff::from_linear(&chain_img.data, &exact_ss.data, Some(&mask), exposure);
    eprintln!("ggx chain 64² × 7 vs split-sum reference: {dc:?}");
    // The split sum's own error is far larger than the map's, and measured.
    let dt = ImageDiff::from_linear(&exact_ss.data, &truth.data, Some(&mask), exposure);
    eprintln!("split-sum reference vs full GGX: {dt:?}");
    assert!(dt.mean[1] > d.mean[1], "the split sum's own error should dominate the map's here: {dt:?} vs {d:?}");
    // Outside the mask every image shows the same background.
    let bgmask: Vec<bool> = mask.iter().map(|m| !m).collect();
    assert_eq!(ImageDiff::from_linear(&vol_img.data, &truth.data, Some(&bgmask), exposure).max, [0; 3]);
}


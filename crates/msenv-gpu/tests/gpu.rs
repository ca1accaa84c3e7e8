//! The GPU path against the CPU path it mirrors. Runs on any wgpu adapter
//! (lavapipe in CI). Without one the tests say so loudly and pass, unless
//! MSENV_REQUIRE_GPU=1 (set by CI, which installs lavapipe): then a
//! missing adapter fails.

use glam::Vec3;
use msenv_core::dir;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, LevelMap, RadiusKind, RadiusMap, Volume};
use msenv_core::metrics::ImageDiff;
use msenv_core::progress::NoProgress;
use msenv_core::ibl::{IblChain, IblLobe, IblVolume, RoughnessMapping, RoughnessRadius, RoughnessRadiusKind};
use msenv_core::render::material::{Brdf, Colour, Material, MetallicRoughness, ShininessSource, Texture};
use msenv_core::render::mesh::{Mesh, model_matrix};
use msenv_core::render::scene::{Camera, Object, Projection, Scene};
use msenv_core::render::shade::{Background, FastModel, Lookup, Shading, render_cpu, render_cpu_with};
use msenv_core::render::split_sum::{DfgTable, RoughLookup, SplitSum};
use msenv_core::sharp::{RungSchedule, SharpLadder};
use msenv_core::DVec3;
use msenv_gpu::{BackgroundRef, Gpu, GpuError, MapRef, Renderer, SplitSumRef};

fn gpu() -> Option<Gpu> {
    match Gpu::new() {
        Ok(g) => {
            eprintln!("GPU: {}", g.describe());
            // CI runs these tests once per backend and says which it means.
            if let Ok(b) = std::env::var("MSENV_EXPECT_BACKEND") {
                let want = match b.as_str() {
                    "gl" => msenv_gpu::wgpu::Backend::Gl,
                    "vulkan" => msenv_gpu::wgpu::Backend::Vulkan,
                    other => panic!("MSENV_EXPECT_BACKEND={other}: gl or vulkan"),
                };
                assert_eq!(g.info.backend, want, "MSENV_EXPECT_BACKEND={b} but the adapter is {}", g.describe());
            }
            Some(g)
        }
        Err(e) => {
            if std::env::var("MSENV_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("MSENV_REQUIRE_GPU=1 but {e}");
            }
            eprintln!("SKIPPED: no GPU adapter ({e}); install mesa-vulkan-drivers for lavapipe");
            None
        }
    }
}

fn sky(w: usize, h: usize) -> Image {
    let sun = DVec3::new(0.4, 0.6, -0.7).normalize();
    Image::from_fn(w, h, |x, y| {
        let d = dir::latlong_texel_dir(x, y, w, h);
        let base = 0.3 + 0.7 * d.y.max(0.0) + 0.2 * (3.0 * d.x).sin().abs() + 0.3 * (5.0 * d.z).cos().abs();
        let sunv = if d.dot(sun) > 0.998 { 60.0 } else { 0.0 };
        [(base * 0.8 + sunv) as f32, (base + sunv) as f32, (base * 1.3 + sunv * 0.9) as f32]
    })
}

fn scene(w: usize, h: usize) -> Scene {
    let bands = Texture { width: 64, height: 32, data: (0..64 * 32).map(|i| [((i % 64) / 8) as f32 / 7.0; 3]).collect() };
    let kd_tex = Texture { width: 8, height: 8, data: (0..64).map(|i| if (i / 8 + i % 8) % 2 == 0 { [0.2, 0.05, 0.05] } else { [0.05, 0.05, 0.2] }).collect() };
    let mut sphere = Mesh::sphere(64, 32);
    sphere.transform(model_matrix([0.0, 0.0, 0.0], [0.0, 30.0, 0.0], [1.0; 3]));
    let mut plane = Mesh::plane(4);
    plane.transform(model_matrix([0.0, -1.0, 0.0], [0.0; 3], [3.0; 3]));
    Scene {
        camera: Camera {
            position: Vec3::new(0.3, 0.9, 3.6),
            target: Vec3::new(0.0, -0.2, 0.0),
            up: Vec3::Y,
            projection: Projection::Perspective { fov_y_deg: 45.0 },
            width: w,
            height: h,
        },
        objects: vec![
            Object { mesh: sphere, material: Material { kd: Colour::Const([0.05; 3]), ks: Colour::Const([0.9; 3]), shininess: ShininessSource::Exponential { texture: bands, min: 1.0, max: 512.0 } } },
            Object { mesh: plane, material: Material { kd: Colour::Texture(kd_tex), ks: Colour::Const([0.3; 3]), shininess: ShininessSource::Const(40.0) } },
        ],
        env_rotation_deg: 35.0,
        exposure: 0.5,
        brdf: Default::default(),
    }
}

fn compare(gpu_img: &Image, cpu_img: &Image, what: &str, exposure: f64) -> ImageDiff {
    let d = ImageDiff::from_linear(&gpu_img.data, &cpu_img.data, None, exposure);
    eprintln!("{what}: GPU vs CPU {d:?}");
    d
}

#[test]
fn gpu_matches_cpu_for_both_layouts_and_sample_counts() {
    let Some(gpu) = gpu() else { return };
    let im = sky(256, 128);
    let f = Filter::new(&im, Quality::Draft.params());
    let vol = Volume::bake(&f, 32, RadiusMap { kind: RadiusKind::Log, s_max: 512.0, rho_min: 0.15 }, Evaluation::TexelCentres, &NoProgress);
    let chain = CubeChain::bake(&f, 32, LevelMap::resolution_matched(32, 6, 512.0), Evaluation::RowKernels, &NoProgress);
    let sc = scene(120, 90);
    for samples in [1, 4] {
        for (name, map, lookup) in [("volume", MapRef::Volume(&vol), &vol as &dyn Lookup), ("cube", MapRef::Cube(&chain), &chain as &dyn Lookup)] {
            for model in [FastModel::Prefiltered, FastModel::Phong, FastModel::Modified] {
                let r = Renderer::new(&gpu, &sc, map, BackgroundRef::LatLong(&im), samples, model).unwrap();
                let g = r.render().unwrap();
                let c = render_cpu(&sc, lookup, &Background::LatLong(&im), samples, model);
                let d = compare(&g, &c, &format!("{name} ×{samples} {model:?}"), sc.exposure);
                // The target: the two paths agree to a mean 8-bit
                // difference ≤ 0.1 per channel.
                for ch in 0..3 {
                    assert!(d.mean[ch] <= 0.1, "{name} samples {samples} {model:?}: {d:?}");
                }
            }
        }
    }
}

/// The split sum (a `brdf = "ggx"` scene: metallic-roughness with a
/// roughness texture) on the GPU against the CPU, with the GGX volume and
/// the GGX chain: the same bar, mean 8-bit ≤ 0.1 per channel.
#[test]
fn gpu_matches_cpu_for_the_split_sum() {
    let Some(gpu) = gpu() else { return };
    let im = sky(256, 128);
    let f = Filter::new(&im, Quality::Draft.params());
    let radius = RoughnessRadius { kind: RoughnessRadiusKind::Linear, r_min: 0.18, rho_min: 0.15 };
    let vol = IblVolume::bake(&f, 24, IblLobe::Ggx, radius, msenv_core::filter::Evaluation::TexelCentres, &NoProgress).unwrap();
    let chain = IblChain::bake(&f, 32, IblLobe::Ggx, RoughnessMapping::Gltf, 6, msenv_core::filter::Evaluation::TexelCentres, &NoProgress).unwrap();
    let irr = IblChain::bake(&f, 16, IblLobe::Lambertian, RoughnessMapping::Gltf, 1, msenv_core::filter::Evaluation::TexelCentres, &NoProgress).unwrap();
    let dfg = DfgTable::new(32);
    let mut sc = scene(120, 90);
    sc.brdf = Brdf::Ggx;
    let rough = Texture { width: 8, height: 1, data: (0..8).map(|i| [0.1 + 0.12 * i as f32; 3]).collect() };
    let metal = Colour::Texture(Texture { width: 2, height: 2, data: vec![[0.0; 3], [1.0; 3], [1.0; 3], [0.3; 3]] });
    sc.objects[0].material = MetallicRoughness { base: Colour::Const([0.9, 0.6, 0.3]), metallic: metal, roughness: ShininessSource::Roughness(rough) }.material();
    sc.objects[1].material = MetallicRoughness { base: Colour::Const([0.5; 3]), metallic: Colour::Const([0.0; 3]), roughness: ShininessSource::roughness(0.45) }.material();
    for samples in [1, 4] {
        for (name, map, lookup) in [("ggx volume", MapRef::GgxVolume(&vol), &vol as &dyn RoughLookup), ("ggx cube", MapRef::GgxCube(&chain), &chain as &dyn RoughLookup)] {
            let r = Renderer::new_split_sum(&gpu, &sc, SplitSumRef { specular: map, sharp: None, irradiance: &irr, dfg: &dfg }, BackgroundRef::LatLong(&im), samples).unwrap();
            let g = r.render().unwrap();
            let ss = Shading::SplitSum(SplitSum { specular: lookup, sharp: None, irradiance: &irr, dfg: &dfg });
            let c = render_cpu_with(&sc, &ss, &Background::LatLong(&im), samples);
            let d = compare(&g, &c, &format!("split sum, {name} ×{samples}"), sc.exposure);
            for ch in 0..3 {
                assert!(d.mean[ch] <= 0.1, "{name} samples {samples}: {d:?}");
            }
        }
    }
    // Below the volume's r_min (0.18) both paths blend the panorama into the
    // r_min shell (split_sum::specular): a sharp gold sphere and plane, where
    // every pixel reads that blend (a GPU that clamped r to r_min instead
    // would be far from the CPU here: the sky has a sun).
    let mut sharp = sc.clone();
    for (o, r) in sharp.objects.iter_mut().zip([0.06, 0.12]) {
        o.material = MetallicRoughness { base: Colour::Const([0.95, 0.7, 0.4]), metallic: Colour::Const([1.0; 3]), roughness: ShininessSource::roughness(r) }.material();
    }
    let r = Renderer::new_split_sum(&gpu, &sharp, SplitSumRef { specular: MapRef::GgxVolume(&vol), sharp: None, irradiance: &irr, dfg: &dfg }, BackgroundRef::LatLong(&im), 1).unwrap();
    let g = r.render().unwrap();
    let ss = Shading::SplitSum(SplitSum { specular: &vol, sharp: None, irradiance: &irr, dfg: &dfg });
    let c = render_cpu_with(&sharp, &ss, &Background::LatLong(&im), 1);
    let d = compare(&g, &c, "split sum, ggx volume below r_min ×1", sharp.exposure);
    for ch in 0..3 {
        assert!(d.mean[ch] <= 0.1, "below r_min: {d:?}");
    }
    // With the volume's sharp ladder (sharp::SharpLadder): below its first
    // rung the mirror blended into it (the sphere at r = 0.02), between its
    // rungs the two layers (the plane at r = 0.1); against the render
    // without it, which must differ (the ladder is read at all).
    let ladder = SharpLadder::bake(&f, RungSchedule { count: 4, r_first: 0.035, r_top: 0.17 }, 256, &NoProgress).unwrap();
    for (o, r) in sharp.objects.iter_mut().zip([0.02, 0.1]) {
        o.material = MetallicRoughness { base: Colour::Const([0.95, 0.7, 0.4]), metallic: Colour::Const([1.0; 3]), roughness: ShininessSource::roughness(r) }.material();
    }
    let mut r = Renderer::new_split_sum(&gpu, &sharp, SplitSumRef { specular: MapRef::GgxVolume(&vol), sharp: Some(&ladder), irradiance: &irr, dfg: &dfg }, BackgroundRef::LatLong(&im), 1).unwrap();
    let g = r.render().unwrap();
    let with = Shading::SplitSum(SplitSum { specular: &vol, sharp: Some(&ladder), irradiance: &irr, dfg: &dfg });
    let c = render_cpu_with(&sharp, &with, &Background::LatLong(&im), 1);
    let d = compare(&g, &c, "split sum, ggx volume and sharp ladder ×1", sharp.exposure);
    for ch in 0..3 {
        assert!(d.mean[ch] <= 0.1, "with the sharp ladder: {d:?}");
    }
    let without = render_cpu_with(&sharp, &Shading::SplitSum(SplitSum { specular: &vol, sharp: None, irradiance: &irr, dfg: &dfg }), &Background::LatLong(&im), 1);
    let apart = compare(&without, &c, "split sum, with and without the ladder (CPU)", sharp.exposure);
    assert!(apart.mean.iter().any(|&m| m > 0.5), "the ladder changes the sharp objects: {apart:?}");
    // This volume's r_min (0.18) lies above the ladder's top (0.17): between
    // them both paths blend the two.
    let mut band = sharp.clone();
    for (o, r) in band.objects.iter_mut().zip([0.175, 0.172]) {
        o.material = MetallicRoughness { base: Colour::Const([0.95, 0.7, 0.4]), metallic: Colour::Const([1.0; 3]), roughness: ShininessSource::roughness(r) }.material();
    }
    let rb = Renderer::new_split_sum(&gpu, &band, SplitSumRef { specular: MapRef::GgxVolume(&vol), sharp: Some(&ladder), irradiance: &irr, dfg: &dfg }, BackgroundRef::LatLong(&im), 1).unwrap();
    let cb = render_cpu_with(&band, &with, &Background::LatLong(&im), 1);
    let d = compare(&rb.render().unwrap(), &cb, "split sum, between the ladder's top and r_min ×1", band.exposure);
    assert!(d.mean.iter().all(|&m| m <= 0.1), "{d:?}");
    // set_split_sum keeps a ladder given with the new maps, and drops it when none is.
    r.set_split_sum(SplitSumRef { specular: MapRef::GgxVolume(&vol), sharp: None, irradiance: &irr, dfg: &dfg }, None).unwrap();
    let d = compare(&r.render().unwrap(), &without, "set_split_sum without the ladder", sharp.exposure);
    assert!(d.mean.iter().all(|&m| m <= 0.1), "{d:?}");
    r.set_split_sum(SplitSumRef { specular: MapRef::GgxVolume(&vol), sharp: Some(&ladder), irradiance: &irr, dfg: &dfg }, None).unwrap();
    let d = compare(&r.render().unwrap(), &c, "set_split_sum with the ladder", sharp.exposure);
    assert!(d.mean.iter().all(|&m| m <= 0.1), "{d:?}");
    // A Phong map cannot stand in for the GGX map, nor a GGX map for a Phong one.
    assert!(Renderer::new_split_sum(&gpu, &sc, SplitSumRef { sharp: None, specular: MapRef::Volume(&Volume::bake(&f, 8, RadiusMap { kind: RadiusKind::Log, s_max: 64.0, rho_min: 0.15 }, Evaluation::TexelCentres, &NoProgress)), irradiance: &irr, dfg: &dfg }, BackgroundRef::LatLong(&im), 1).is_err());
    assert!(Renderer::new(&gpu, &sc, MapRef::GgxVolume(&vol), BackgroundRef::LatLong(&im), 1, FastModel::Prefiltered).is_err());
}

#[test]
fn background_only_matches_cpu_and_map_background_works() {
    let Some(gpu) = gpu() else { return };
    let im = sky(128, 64);
    let f = Filter::new(&im, Quality::Draft.params());
    let vol = Volume::bake(&f, 16, RadiusMap { kind: RadiusKind::Sqrt, s_max: 64.0, rho_min: 0.2 }, Evaluation::TexelCentres, &NoProgress);
    let mut sc = scene(64, 48);
    // Move the objects out of view: only the background remains.
    sc.camera.target = Vec3::new(0.0, 5.0, 50.0);
    let r = Renderer::new(&gpu, &sc, MapRef::Volume(&vol), BackgroundRef::LatLong(&im), 1, FastModel::Prefiltered).unwrap();
    let g = r.render().unwrap();
    let c = render_cpu(&sc, &vol, &Background::LatLong(&im), 1, FastModel::Prefiltered);
    let d = compare(&g, &c, "background", 0.5);
    assert!(d.max.iter().all(|&m| m <= 1), "{d:?}");
    let r = Renderer::new(&gpu, &sc, MapRef::Volume(&vol), BackgroundRef::Map(64.0), 1, FastModel::Prefiltered).unwrap();
    let g = r.render().unwrap();
    let c = render_cpu(&sc, &vol, &Background::Map(&vol, 64.0), 1, FastModel::Prefiltered);
    let d = compare(&g, &c, "map background", 0.5);
    assert!(d.mean.iter().all(|&m| m <= 0.1), "{d:?}");
}

/// Seamless cube filtering, the property the GL backend lacked (issue 9): a
/// chain whose six faces are six constant colours, read at every level. A
/// filter that clamps at face borders returns each face's own colour up to
/// its edge; a seamless one (Vulkan's rule, the CPU sampler's) blends the
/// neighbouring faces there, and on the 2² and 1² levels almost everywhere.
#[test]
fn cube_filtering_is_seamless_across_face_edges() {
    let Some(gpu) = gpu() else { return };
    let colours = [[4.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 4.0], [4.0, 4.0, 0.0], [0.0, 4.0, 4.0], [4.0, 0.0, 4.0]];
    let (size, levels) = (8usize, 4usize);
    let map = LevelMap::new(64.0, 1.0, levels);
    let chain = CubeChain {
        size,
        map,
        levels: (0..levels).map(|k| {
            let n = (size >> k).max(1);
            (0..6).flat_map(|f| std::iter::repeat_n(colours[f], n * n)).collect()
        }).collect(),
    };
    let mut sc = scene(96, 72);
    sc.camera.target = Vec3::new(0.0, 5.0, 50.0);
    sc.camera.projection = Projection::Perspective { fov_y_deg: 120.0 };
    for k in 0..levels {
        let s = map.s_max / map.ratio.powi(k as i32);
        let r = Renderer::new(&gpu, &sc, MapRef::Cube(&chain), BackgroundRef::Map(s), 1, FastModel::Prefiltered).unwrap();
        let g = r.render().unwrap();
        let c = render_cpu(&sc, &chain, &Background::Map(&chain, s), 1, FastModel::Prefiltered);
        let d = compare(&g, &c, &format!("six-colour cube, level {k}"), 0.2);
        assert!(d.max.iter().all(|&m| m <= 2), "level {k}: {d:?}");
    }
}

/// A device without seamless cube maps or compute shaders (a GL context
/// where the seamless switch failed, GL 3.3) refuses what it would do wrong,
/// by name, so `--device auto` can take the CPU path and `--device gpu` can
/// say why; the volume still renders.
#[test]
fn missing_capabilities_are_refused_by_name() {
    let Some(mut gpu) = gpu() else { return };
    gpu.caps = msenv_gpu::Capabilities { seamless_cube: false, compute: false };
    let im = sky(64, 32);
    let f = Filter::new(&im, Quality::Draft.params());
    let chain = CubeChain::bake(&f, 8, LevelMap::resolution_matched(8, 4, 64.0), Evaluation::TexelCentres, &NoProgress);
    let vol = Volume::bake(&f, 8, RadiusMap { kind: RadiusKind::Log, s_max: 64.0, rho_min: 0.15 }, Evaluation::TexelCentres, &NoProgress);
    let sc = scene(16, 12);
    let e = Renderer::new(&gpu, &sc, MapRef::Cube(&chain), BackgroundRef::LatLong(&im), 1, FastModel::Prefiltered).err().unwrap();
    assert!(matches!(&e, GpuError::Unsupported(m) if m.contains("does not filter cube maps across face edges")), "{e}");
    let mut r = Renderer::new(&gpu, &sc, MapRef::Volume(&vol), BackgroundRef::LatLong(&im), 1, FastModel::Prefiltered).unwrap();
    let e = r.set_map(MapRef::Cube(&chain), None).err().unwrap();
    assert!(matches!(&e, GpuError::Unsupported(m) if m.contains("does not filter cube maps across face edges")), "{e}");
    r.render().unwrap();
    let e = msenv_gpu::bake::GpuBaker::new(&gpu).err().unwrap();
    assert!(matches!(&e, GpuError::Unsupported(m) if m.contains("no compute shaders")), "{e}");
}

#[test]
fn device_limits_are_checked_first() {
    let Some(gpu) = gpu() else { return };
    let im = sky(64, 32);
    let f = Filter::new(&im, Quality::Draft.params());
    let vol = Volume::bake(&f, 8, RadiusMap { kind: RadiusKind::Sqrt, s_max: 64.0, rho_min: 0.2 }, Evaluation::TexelCentres, &NoProgress);
    let big = gpu.limits.max_texture_dimension_2d as usize + 1;
    let sc = scene(big, 4);
    let e = Renderer::new(&gpu, &sc, MapRef::Volume(&vol), BackgroundRef::LatLong(&im), 1, FastModel::Prefiltered).err().unwrap();
    assert!(matches!(e, GpuError::Limit { what: "max_texture_dimension_2d", .. }), "{e}");
}

/// Median and 99th percentile of |a − b| / max(|b|, floor) over every channel.
fn relative_stats(a: &[[f32; 3]], b: &[[f32; 3]], floor: f32) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let mut r: Vec<f64> = a
        .iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |c| ((p[c] - q[c]).abs() / q[c].abs().max(floor)) as f64))
        .collect();
    r.sort_by(f64::total_cmp);
    (r[r.len() / 2], r[r.len() * 99 / 100])
}

/// The GPU bake against the CPU bake with the same evaluation (texel
/// centres): the bar is a median relative difference ≤ 0.1 %.
#[test]
fn gpu_bake_matches_cpu_bake() {
    let Some(gpu) = gpu() else { return };
    let baker = msenv_gpu::bake::GpuBaker::new(&gpu).unwrap();
    let im = sky(256, 128);
    let filter = Filter::new(&im, Quality::Default.params());
    assert_eq!(msenv_core::pyramid::level_sizes(256, 128).len(), filter.pyramid.levels.len());
    let cube_map = LevelMap::resolution_matched(32, 6, 2048.0);
    let vol_map = RadiusMap { kind: RadiusKind::Log, s_max: 1024.0, rho_min: 0.15 };
    let cpu_cube = CubeChain::bake(&filter, 32, cube_map, Evaluation::TexelCentres, &NoProgress);
    let cpu_vol = Volume::bake(&filter, 24, vol_map, Evaluation::TexelCentres, &NoProgress);
    let g = baker.bake(&im, filter.params, filter.energy_dropped, Some((32, cube_map)), Some((24, vol_map))).unwrap();
    let (gc, gv) = (g.cube.unwrap(), g.volume.unwrap());
    for k in 0..cube_map.levels {
        let (med, p99) = relative_stats(&gc.levels[k], &cpu_cube.levels[k], 1e-3);
        eprintln!("cube level {k} (s = {:.3}): median {:.2e}, p99 {:.2e}", cube_map.shininess(k), med, p99);
        assert!(med <= 1e-3, "cube level {k}: median relative difference {med}");
        assert!(p99 <= 1e-2, "cube level {k}: p99 relative difference {p99}");
    }
    // Voxels inside the reach (the rest are 0 on both).
    let (med, p99) = relative_stats(&gv.data, &cpu_vol.data, 1e-3);
    eprintln!("volume 24³: median {med:.2e}, p99 {p99:.2e}");
    assert!(med <= 1e-3 && p99 <= 1e-2, "volume: median {med}, p99 {p99}");
    assert!(gv.data.iter().filter(|p| p[1] > 0.0).count() > 24 * 24 * 24 / 3);
    assert_eq!(g.passes.len(), (filter.pyramid.levels.len() - 1) + cube_map.levels + 1);
    for p in &g.passes {
        eprintln!("pass {}: {:?} ms", p.label, p.gpu_ms);
    }
}

/// The microfacet GPU bake against the CPU bake at texel centres (the
/// reference evaluation): every level of a GGX, a Charlie and a Lambertian
/// chain and the GGX volume, at the Phong bake's bar (median relative
/// difference ≤ 0.1 %, p99 ≤ 1 %); level 0 of the GGX and Charlie chains
/// (the source, resampled on the CPU by both) to the bit.
#[test]
fn gpu_microfacet_bake_matches_cpu_bake() {
    let Some(gpu) = gpu() else { return };
    let baker = msenv_gpu::bake::GpuBaker::new(&gpu).unwrap();
    let im = sky(256, 128);
    let filter = Filter::new(&im, Quality::Default.params());
    let radius = RoughnessRadius { kind: RoughnessRadiusKind::Linear, r_min: 0.18, rho_min: 0.15 };
    for (lobe, size, levels) in [(IblLobe::Ggx, 32, 6), (IblLobe::Charlie, 32, 4), (IblLobe::Lambertian, 16, 1)] {
        let volume = (lobe == IblLobe::Ggx).then_some((20, radius));
        let g = baker.bake_ibl(&im, filter.params, filter.energy_dropped, lobe, Some((size, RoughnessMapping::Gltf, levels)), volume).unwrap();
        let cpu = IblChain::bake(&filter, size, lobe, RoughnessMapping::Gltf, levels, Evaluation::TexelCentres, &NoProgress).unwrap();
        let gc = g.chain.unwrap();
        assert_eq!((gc.size, gc.lobe, gc.levels.len()), (size, lobe, levels));
        for k in 0..levels {
            let (med, p99) = relative_stats(&gc.levels[k], &cpu.levels[k], 1e-3);
            eprintln!("{} level {k} (r = {:.3}): median {med:.2e}, p99 {p99:.2e}", lobe.name(), cpu.roughness(k));
            if k == 0 && lobe != IblLobe::Lambertian {
                assert_eq!(gc.levels[0], cpu.levels[0], "level 0 is the source on both");
            }
            assert!(med <= 1e-3, "{} level {k}: median relative difference {med}", lobe.name());
            assert!(p99 <= 1e-2, "{} level {k}: p99 relative difference {p99}", lobe.name());
        }
        if let Some((n, radius)) = volume {
            let cpu_vol = IblVolume::bake(&filter, n, lobe, radius, Evaluation::TexelCentres, &NoProgress).unwrap();
            let gv = g.volume.unwrap();
            // The voxels within reach (those beyond are 0 on both sides).
            let inside: Vec<usize> = (0..cpu_vol.data.len()).filter(|&i| cpu_vol.data[i][1] > 0.0).collect();
            assert!(inside.len() > n * n * n / 3);
            let pick = |d: &[[f32; 3]]| inside.iter().map(|&i| d[i]).collect::<Vec<_>>();
            let (med, p99) = relative_stats(&pick(&gv.data), &pick(&cpu_vol.data), 1e-3);
            eprintln!("ggx volume {n}³ ({} voxels within reach): median {med:.2e}, p99 {p99:.2e}", inside.len());
            assert!(med <= 1e-3 && p99 <= 1e-2, "ggx volume: median {med}, p99 {p99}");
            assert!(gv.data.iter().filter(|p| p[1] > 0.0).count() > n * n * n / 3);
        }
        for p in &g.passes {
            eprintln!("pass {}: {:?} ms", p.label, p.gpu_ms);
        }
    }
    // Bad shapes are refused by name, before anything runs.
    let e = baker.bake_ibl(&im, filter.params, 0.0, IblLobe::Charlie, None, Some((16, radius))).err().unwrap();
    assert!(e.to_string().contains("only GGX has a volume"), "{e}");
    let e = baker.bake_ibl(&im, filter.params, 0.0, IblLobe::Ggx, Some((16, RoughnessMapping::Gltf, 9)), None).err().unwrap();
    assert!(e.to_string().contains("levels"), "{e}");
}

/// The white furnace on the GPU: a constant environment comes back as that
/// constant at every texel of every microfacet map (each kernel's parts
/// are summed before the one normalisation).
#[test]
fn gpu_microfacet_bake_white_furnace() {
    let Some(gpu) = gpu() else { return };
    let baker = msenv_gpu::bake::GpuBaker::new(&gpu).unwrap();
    // 128×64: a GGX lobe at r ≤ 0.5 still reads a disk and rings.
    let im = Image::from_fn(128, 64, |_, _| [0.25, 1.0, 4.0]);
    let filter = Filter::new(&im, Quality::Default.params());
    let radius = RoughnessRadius { kind: RoughnessRadiusKind::Log, r_min: 0.05, rho_min: 0.15 };
    for (lobe, levels) in [(IblLobe::Ggx, 5), (IblLobe::Charlie, 5), (IblLobe::Lambertian, 1)] {
        let volume = (lobe == IblLobe::Ggx).then_some((10, radius));
        let g = baker.bake_ibl(&im, filter.params, filter.energy_dropped, lobe, Some((16, RoughnessMapping::Filament, levels)), volume).unwrap();
        let mut maps: Vec<&[[f32; 3]]> = g.chain.as_ref().unwrap().levels.iter().map(|l| l.as_slice()).collect();
        let vol = g.volume.as_ref().map(|v| v.data.iter().copied().filter(|p| p[1] > 0.0).collect::<Vec<_>>());
        maps.extend(vol.as_deref());
        for (k, level) in maps.iter().enumerate() {
            let worst = level.iter().flat_map(|p| [(p[0] / 0.25 - 1.0).abs(), (p[1] - 1.0).abs(), (p[2] / 4.0 - 1.0).abs()]).fold(0.0f32, f32::max);
            assert!(worst <= 2e-5, "{} map {k}: a constant sky comes back off by {worst:e}", lobe.name());
        }
    }
}

/// The kernel parts `bake.wgsl` computes (levels, caps, window ramps) are
/// the ones `Filter::kernel_parts` gives, for GGX at α over [10⁻⁴, 1] and
/// for Charlie and Lambert, on sources of several sizes.
#[test]
fn gpu_kernel_parts_match_the_filter() {
    let Some(gpu) = gpu() else { return };
    let baker = msenv_gpu::bake::GpuBaker::new(&gpu).unwrap();
    let alphas: Vec<f32> = (0..400).map(|i| (1e-4f64.ln() * (1.0 - i as f64 / 399.0)).exp() as f32).collect();
    for (w, h, quality) in [(1024, 512, Quality::Default), (256, 128, Quality::High), (4096, 2048, Quality::Draft), (64, 32, Quality::Default)] {
        let filter = Filter::new(&Image::from_fn(w, h, |_, _| [1.0; 3]), quality.params());
        for code in [msenv_core::filter::Kernel::CODE_GGX, msenv_core::filter::Kernel::CODE_CHARLIE, msenv_core::filter::Kernel::CODE_LAMBERT] {
            let x_min = if code == msenv_core::filter::Kernel::CODE_GGX { 0.0 } else { 0.05 };
            let got = baker.probe_kernel_parts(w, h, filter.params, code, x_min, &alphas).unwrap();
            for (&a, parts) in alphas.iter().zip(&got) {
                let alpha = msenv_core::microfacet::Alpha(a as f64);
                let kernel = match code {
                    msenv_core::filter::Kernel::CODE_GGX => msenv_core::filter::Kernel::ggx(alpha).unwrap(),
                    msenv_core::filter::Kernel::CODE_CHARLIE => msenv_core::filter::Kernel::charlie(alpha).unwrap(),
                    _ => msenv_core::filter::Kernel::Lambert,
                };
                let want = filter.kernel_parts(&kernel, x_min);
                let what = format!("{w}×{h} {} kernel {code} α = {a}", quality.name());
                assert_eq!(parts.len(), want.len(), "{what}: {parts:?} vs {want:?}");
                for (p, (level, window)) in parts.iter().zip(&want) {
                    assert_eq!(p.level, *level, "{what}");
                    let cut = window.x_min(x_min);
                    assert!((p.cut as f64 - cut).abs() <= 1e-5, "{what}: cut {} vs {cut}", p.cut);
                    let [(rs, ro), (fs, fo)] = window.ramps_f64();
                    for (g, r) in p.ramps.iter().zip([rs, ro, fs, fo]) {
                        assert!((*g as f64 - r).abs() <= 1e-4 * r.abs().max(1.0), "{what}: ramps {:?} vs {:?}", p.ramps, [rs, ro, fs, fo]);
                    }
                }
            }
        }
    }
}

/// A device lost mid-work (wgpu's `Device::destroy`, what a driver reset or
/// an unplugged GPU gives): the next frame and the next bake fail with an
/// error naming the GPU, never a panic or a hang.
#[test]
fn a_lost_device_is_an_error_not_a_panic() {
    let Some(gpu) = gpu() else { return };
    let im = sky(64, 32);
    let f = Filter::new(&im, Quality::Draft.params());
    let vol = Volume::bake(&f, 8, RadiusMap { kind: RadiusKind::Log, s_max: 64.0, rho_min: 0.15 }, Evaluation::TexelCentres, &NoProgress);
    let sc = scene(32, 24);
    let r = Renderer::new(&gpu, &sc, MapRef::Volume(&vol), BackgroundRef::LatLong(&im), 1, FastModel::Prefiltered).unwrap();
    assert!(r.render().is_ok());
    gpu.device.destroy();
    let t = std::time::Instant::now();
    let got = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| r.render().map(|_| ())));
    eprintln!("render after loss: {:?} in {:?}", got.as_ref().map(|r| r.as_ref().map_err(|e| e.to_string())), t.elapsed());
    assert!(matches!(&got, Ok(Err(GpuError::Lost(m))) if m.contains("lost") || m.contains("invalid")), "a lost device must give an error naming it: {got:?}");
    assert!(gpu.check().is_err());
    // The bake on the same device, where it has compute: the same error.
    if gpu.cannot_bake().is_none() {
        let got = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let b = msenv_gpu::bake::GpuBaker::new(&gpu)?;
            b.bake(&im, Quality::Draft.params(), 1e-3, None, Some((8, RadiusMap { kind: RadiusKind::Log, s_max: 64.0, rho_min: 0.15 }))).map(|_| ())
        }));
        assert!(matches!(got, Ok(Err(_))), "a bake on a lost device must give an error: {:?}", got.map(|r| r.map_err(|e| e.to_string())));
    }
    assert!(t.elapsed() < std::time::Duration::from_secs(30));
}

/// A render made with the prefilterable model (no horizon table uploaded)
/// switched to the table models later (the viewer's M key) draws what a
/// render made with them draws.
#[test]
fn switching_to_a_table_model_uploads_the_table() {
    let Some(gpu) = gpu() else { return };
    let im = sky(128, 64);
    let f = Filter::new(&im, Quality::Draft.params());
    let vol = Volume::bake(&f, 16, RadiusMap { kind: RadiusKind::Log, s_max: 256.0, rho_min: 0.15 }, Evaluation::TexelCentres, &NoProgress);
    let sc = scene(48, 36);
    let mut r = Renderer::new(&gpu, &sc, MapRef::Volume(&vol), BackgroundRef::LatLong(&im), 1, FastModel::Prefiltered).unwrap();
    let plain = r.render().unwrap();
    for model in [FastModel::Phong, FastModel::Modified] {
        r.set_model(model).unwrap();
        let switched = r.render().unwrap();
        let fresh = Renderer::new(&gpu, &sc, MapRef::Volume(&vol), BackgroundRef::LatLong(&im), 1, model).unwrap().render().unwrap();
        assert_eq!(switched.data, fresh.data, "{model:?}");
        assert_ne!(switched.data, plain.data, "{model:?} should change the image");
    }
}

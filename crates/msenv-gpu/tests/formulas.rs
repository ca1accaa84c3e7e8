//! The drift test (issue 10): every function of `maps.wgsl` — the one WGSL
//! copy of each mapping the shaders use — run on the GPU over ≥ 10⁴ inputs
//! (poles, the lat-long seam, cube face edges and corners, cube level
//! boundaries, the ends of every range included) against the Rust definition
//! it mirrors, evaluated in f64 on the same f32 inputs. A change to either
//! side — a constant, a sign in the face table, a clamp — fails here.
//! Runs on any wgpu adapter (lavapipe or llvmpipe's GL in CI); without one it
//! says SKIPPED, unless MSENV_REQUIRE_GPU=1.

use msenv_core::dir;
use msenv_core::filter::Kernel;
use msenv_core::ibl::{RoughnessMapping, RoughnessRadius, RoughnessRadiusKind};
use msenv_core::layout::{LevelMap, RadiusKind, RadiusMap};
use msenv_core::render::horizon::HorizonTable;
use msenv_core::render::split_sum::CODE_SPLIT_SUM;
use msenv_core::lobe;
use msenv_core::render::material::{ShininessSource, exponential_shininess};
use msenv_core::render::shade::FastModel;
use msenv_core::rng::SplitMix64;
use msenv_core::shininess::PerceptualRoughness;
use msenv_core::DVec3;
use msenv_gpu::Gpu;
use msenv_gpu::wgpu;
use wgpu::util::DeviceExt;

const N: usize = 12_000;

fn gpu() -> Option<Gpu> {
    match Gpu::new() {
        Ok(g) => Some(g),
        Err(e) => {
            assert!(!std::env::var("MSENV_REQUIRE_GPU").is_ok_and(|v| v == "1"), "MSENV_REQUIRE_GPU=1 but {e}");
            eprintln!("SKIPPED: no GPU adapter ({e})");
            None
        }
    }
}

/// Runs probe `mode` of formulas.wgsl on every input.
fn run(gpu: &Gpu, mode: u32, inputs: &[[f32; 4]]) -> Vec<[f32; 4]> {
    let dev = &gpu.device;
    let module = msenv_gpu::shader::module(dev, "test: formulas.wgsl", include_str!("formulas.wgsl"));
    let pipeline = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("test: formulas"),
        layout: None,
        module: &module,
        entry_point: Some("run"),
        compilation_options: Default::default(),
        cache: None,
    });
    let input = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("test: inputs"), contents: bytemuck::cast_slice(inputs), usage: wgpu::BufferUsages::STORAGE });
    let size = (inputs.len() * 16) as u64;
    let output = dev.create_buffer(&wgpu::BufferDescriptor { label: Some("test: outputs"), size, usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC, mapped_at_creation: false });
    let read = dev.create_buffer(&wgpu::BufferDescriptor { label: Some("test: read-back"), size, usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST, mapped_at_creation: false });
    let probe = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("test: probe"),
        contents: bytemuck::cast_slice(&[mode, inputs.len() as u32, 0, 0]),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("test: formulas"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: input.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: output.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 2, resource: probe.as_entire_binding() },
        ],
    });
    let mut enc = dev.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(inputs.len().div_ceil(64) as u32, 1, 1);
    }
    enc.copy_buffer_to_buffer(&output, 0, &read, 0, size);
    gpu.queue.submit([enc.finish()]);
    let slice = read.slice(..);
    slice.map_async(wgpu::MapMode::Read, |r| r.unwrap());
    dev.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let view = slice.get_mapped_range().unwrap();
    let out: Vec<[f32; 4]> = bytemuck::cast_slice(&view).to_vec();
    drop(view);
    out
}

/// Compares GPU outputs with the Rust values, component by component:
/// |gpu − rust| ≤ abs + rel·|rust|. Reports the worst input.
fn check(name: &str, inputs: &[[f32; 4]], gpu: &[[f32; 4]], rust: impl Fn([f64; 4]) -> Vec<f64>, abs: f64, rel: f64) {
    assert!(inputs.len() >= 10_000 || name.starts_with("constants"), "{name}: only {} inputs", inputs.len());
    let mut worst = (0.0f64, 0usize);
    for (i, (x, g)) in inputs.iter().zip(gpu).enumerate() {
        let want = rust(x.map(|v| v as f64));
        for (c, w) in want.iter().enumerate() {
            let diff = (g[c] as f64 - w).abs();
            let err = if diff == 0.0 { 0.0 } else { diff / (abs + rel * w.abs()) };
            if err.is_nan() || err > 1.0 {
                panic!("{name}: input {x:?}: GPU {g:?}, Rust {want:?} (component {c}, {:.2}× the tolerance)", err);
            }
            if err > worst.0 {
                worst = (err, i);
            }
        }
    }
    eprintln!("{name}: {} inputs, worst at {:.2} of the tolerance (input {:?})", inputs.len(), worst.0, inputs[worst.1]);
}

fn rng() -> SplitMix64 {
    SplitMix64(0x5eed_1234)
}

/// Unit directions: random ones, the poles, the lat-long seam (φ = ±π, x → ±0
/// with z > 0), the cube's face edges and corners, the axes.
fn directions() -> Vec<DVec3> {
    let mut r = rng();
    let mut v: Vec<DVec3> = (0..N).map(|_| r.unit_vector()).collect();
    for y in [1.0, -1.0, 0.999_999, -0.999_999, 0.0] {
        v.push(DVec3::new(0.0, y, (1.0f64 - y * y).max(0.0).sqrt()));
        v.push(DVec3::new(1e-7, y, -(1.0f64 - y * y).max(0.0).sqrt()));
    }
    for k in 0..200 {
        let y = -1.0 + 2.0 * (k as f64 + 0.5) / 200.0;
        let rxz = (1.0 - y * y).sqrt();
        for x in [1e-6, -1e-6, 0.0] {
            v.push(DVec3::new(x * rxz, y, rxz).normalize());
        }
        // Cube edges |x| = |z| and corners |x| = |y| = |z|.
        v.push(DVec3::new(1.0, y, 1.0).normalize());
        v.push(DVec3::new(-1.0, y, 1.0).normalize());
    }
    for s in [[1.0, 1.0, 1.0], [-1.0, 1.0, -1.0], [1.0, -1.0, 1.0], [-1.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]] {
        v.push(DVec3::from_array(s).normalize());
    }
    v
}

#[test]
fn every_shared_wgsl_mapping_matches_its_rust_definition() {
    let Some(g) = gpu() else { return };
    eprintln!("GPU: {}", g.describe());
    let mut r = rng();

    // The level's σ(s), s from 0 through 10⁶ (log-uniform), the floor and
    // both sides of the cap (s = 1/LEVEL_SIGMA_MAX² ≈ 44.4).
    let mut x: Vec<[f32; 4]> = (0..N).map(|_| [r.log_uniform(1e-12, 1e6) as f32, 0.0, 0.0, 0.0]).collect();
    x.extend([[0.0; 4], [1.0, 0.0, 0.0, 0.0], [1e-9, 0.0, 0.0, 0.0], [44.0, 0.0, 0.0, 0.0], [45.0, 0.0, 0.0, 0.0]]);
    check("level_sigma", &x, &run(&g, 0, &x), |x| vec![lobe::level_sigma(x[0])], 1e-7, 1e-6);

    // ε^{1/(s+1)}: s in [0, 10⁴], ε in [1e-12, 1e-1].
    let x: Vec<[f32; 4]> = (0..N).map(|_| [r.log_uniform(1e-3, 1e4) as f32 - 1e-3, r.log_uniform(1e-12, 0.1) as f32, 0.0, 0.0]).collect();
    check("truncation_cos", &x, &run(&g, 1, &x), |x| vec![lobe::truncation_cos(x[0], x[1])], 1e-7, 1e-5);

    // ln(1 − q) for q in [0, 0.1] (the f32 Rust series is the definition).
    let mut x: Vec<[f32; 4]> = (0..N).map(|i| [0.1 * i as f32 / (N - 1) as f32, 0.0, 0.0, 0.0]).collect();
    x.push([0.0; 4]);
    check("ln_one_minus", &x, &run(&g, 2, &x), |x| vec![lobe::ln_one_minus(x[0] as f32) as f64], 1e-12, 1e-6);

    // The width blend between two shininess values, s around and outside them.
    let x: Vec<[f32; 4]> = (0..N)
        .map(|i| {
            let a = r.log_uniform(0.01, 1e4);
            let b = if i % 50 == 0 { a } else { a / r.log_uniform(1.01, 100.0) };
            let s = match i % 4 {
                0 => a,
                1 => b,
                _ => r.log_uniform(b / 2.0, a * 2.0),
            };
            [a as f32, b as f32, s as f32, 0.0]
        })
        .collect();
    check("width_blend", &x, &run(&g, 3, &x), |x| vec![lobe::width_blend(x[0], x[1], x[2])], 4e-6, 1e-6);

    // ρ(s) and its inverse, both radius kinds, s_max ≤ 1 included.
    let kinds = [RadiusKind::Sqrt, RadiusKind::Log];
    let x: Vec<[f32; 4]> = (0..N)
        .map(|i| {
            let s_max = if i % 97 == 0 { 1.0 } else { r.log_uniform(2.0, 8192.0) };
            let s = match i % 5 {
                0 => 1.0,
                1 => s_max,
                2 => r.log_uniform(0.01, 1.0),
                _ => r.log_uniform(1.0, s_max * 2.0),
            };
            [s as f32, s_max as f32, r.next_f64() as f32 * 0.4, kinds[i % 2].code() as f32]
        })
        .collect();
    let kind = |c: f64| kinds.into_iter().find(|k| k.code() as f64 == c).unwrap();
    check("rho", &x, &run(&g, 4, &x), |x| vec![RadiusMap { kind: kind(x[3]), s_max: x[1], rho_min: x[2] }.rho(x[0])], 1e-6, 1e-6);
    let x: Vec<[f32; 4]> = (0..N)
        .map(|i| {
            let rho_min = r.next_f64() * 0.4;
            let rho = match i % 5 {
                0 => rho_min,
                1 => 1.0,
                2 => r.next_f64() * rho_min,
                _ => rho_min + r.next_f64() * (1.05 - rho_min),
            };
            [rho as f32, r.log_uniform(2.0, 8192.0) as f32, rho_min as f32, kinds[i % 2].code() as f32]
        })
        .collect();
    check("radius_shininess", &x, &run(&g, 5, &x), |x| vec![RadiusMap { kind: kind(x[3]), s_max: x[1], rho_min: x[2] }.shininess(x[0])], 1e-6, 2e-5);

    // The cube lod: s at every level's own shininess (the boundaries), between
    // levels, beyond both ends.
    let x: Vec<[f32; 4]> = (0..N)
        .map(|i| {
            let levels = 2 + i % 11;
            let s_max = r.log_uniform(16.0, 8192.0);
            let q = r.log_uniform(1.5, 8.0);
            let m = LevelMap { s_max, ratio: q, levels };
            let s = match i % 4 {
                0 => m.shininess(i / 4 % levels),
                1 => m.shininess(levels - 1) / 3.0,
                2 => s_max * 2.0,
                _ => r.log_uniform(m.shininess(levels - 1), s_max),
            };
            [s as f32, s_max as f32, q as f32, levels as f32]
        })
        .collect();
    check("cube_lod", &x, &run(&g, 6, &x), |x| vec![LevelMap { s_max: x[1], ratio: x[2], levels: x[3] as usize }.lod(x[0])], 2e-5, 0.0);

    // Lat-long coordinates of unit directions; u compared across the seam
    // (u = 0 ≡ 1), v everywhere, the poles included.
    let dirs = directions();
    let x: Vec<[f32; 4]> = dirs.iter().map(|d| [d.x as f32, d.y as f32, d.z as f32, 0.0]).collect();
    let out = run(&g, 7, &x);
    let unwrapped: Vec<[f32; 4]> = x
        .iter()
        .zip(&out)
        .map(|(xi, o)| {
            let (u, _) = dir::latlong_uv(DVec3::new(xi[0] as f64, xi[1] as f64, xi[2] as f64));
            // The GPU's u, moved by a whole turn where it is on the other side of the seam.
            let du = o[0] as f64 - u;
            [o[0] - du.round() as f32, o[1], 0.0, 0.0]
        })
        .collect();
    let uv = |x: [f64; 4]| dir::latlong_uv(DVec3::new(x[0], x[1], x[2]));
    // u of the poles themselves (x = z = 0) is any u: atan2(0, 0) is undefined.
    let (xu, u_only): (Vec<[f32; 4]>, Vec<[f32; 4]>) = x.iter().zip(&unwrapped).filter(|(xi, _)| xi[0] != 0.0 || xi[2] != 0.0).map(|(xi, o)| (*xi, [o[0], 0.0, 0.0, 0.0])).unzip();
    check("latlong_uv: u", &xu, &u_only, |x| vec![uv(x).0], 2e-6, 0.0);
    let v_only: Vec<[f32; 4]> = unwrapped.iter().map(|o| [o[1], 0.0, 0.0, 0.0]).collect();
    // WGSL lets acos be as inexact as atan2(√(1−x²), x) (thousands of ulps):
    // llvmpipe's is within 5e-5 of v here (1.6e-4 rad). The tolerance is 2×
    // that, far below any change of convention (a flip moves v by ≥ 1e-2).
    check("latlong_uv: v", &x, &v_only, |x| vec![uv(x).1], 1e-4, 0.0);

    // The face table: every face, coordinates inside, on the edges, at the corners.
    let mut x: Vec<[f32; 4]> = (0..N).map(|i| [(i % 6) as f32, (r.next_f64() * 2.0 - 1.0) as f32, (r.next_f64() * 2.0 - 1.0) as f32, 0.0]).collect();
    for f in 0..6 {
        for a in [-1.0, 0.0, 1.0] {
            for b in [-1.0, 0.0, 1.0] {
                x.push([f as f32, a, b, 0.0]);
            }
        }
    }
    check(
        "cube_point",
        &x,
        &run(&g, 8, &x),
        |x| {
            let p = dir::cube_point(x[0] as usize, x[1], x[2]);
            vec![p.x, p.y, p.z]
        },
        0.0,
        1e-7,
    );

    // Roughness → shininess, r in [0, 1] (the α floor at r → 0).
    let mut x: Vec<[f32; 4]> = (0..N).map(|i| [i as f32 / (N - 1) as f32, 0.0, 0.0, 0.0]).collect();
    x.extend([[0.0; 4], [0.005, 0.0, 0.0, 0.0], [0.01, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]]);
    check("roughness_to_s", &x, &run(&g, 9, &x), |x| vec![PerceptualRoughness(x[0]).shininess().0], 1e-5, 2e-6);

    // The exponential shininess map, g beyond [0, 1] clamped.
    let x: Vec<[f32; 4]> = (0..N)
        .map(|_| {
            let lo = r.log_uniform(0.1, 10.0);
            [(r.next_f64() * 1.4 - 0.2) as f32, lo as f32, (lo * r.log_uniform(1.0, 1e4)) as f32, 0.0]
        })
        .collect();
    check("exponential_shininess", &x, &run(&g, 10, &x), |x| vec![exponential_shininess(x[0], x[1], x[2])], 1e-6, 1e-5);

    // The horizon table's coordinates: s in [0, 10⁵], N·V in [−1, 1].
    let x: Vec<[f32; 4]> = (0..N).map(|_| [r.log_uniform(1e-3, 1e5) as f32 - 1e-3, (r.next_f64() * 2.0 - 1.0) as f32, 0.0, 0.0]).collect();
    check("horizon_coords", &x, &run(&g, 11, &x), |x| {
        let (c, q) = HorizonTable::coords(x[0], x[1]);
        vec![c, q]
    }, 1e-7, 1e-6);

    // Luminance of colours over six decades; the sRGB curve over [0, 1]
    // (the linear toe and the knee at 0.0031308 included).
    let x: Vec<[f32; 4]> = (0..N).map(|_| [r.log_uniform(1e-3, 1e3) as f32, r.log_uniform(1e-3, 1e3) as f32, r.log_uniform(1e-3, 1e3) as f32, 0.0]).collect();
    check("luminance", &x, &run(&g, 12, &x), |x| vec![msenv_core::image::luminance([x[0] as f32, x[1] as f32, x[2] as f32]) as f64], 1e-9, 1e-6);
    let mut x: Vec<[f32; 4]> = (0..N).map(|i| [(i as f32 / (N - 1) as f32).powi(2), 0.0, 0.0, 0.0]).collect();
    x.extend([[0.003_130_8, 0.0, 0.0, 0.0], [0.003_130_9, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]]);
    check("srgb_oetf", &x, &run(&g, 13, &x), |x| vec![msenv_core::metrics::srgb_oetf(x[0])], 2e-7, 1e-6);

    // Shininess → roughness (the inverse), s over [0, 10⁸].
    let mut x: Vec<[f32; 4]> = (0..N).map(|_| [r.log_uniform(1e-3, 1e8) as f32, 0.0, 0.0, 0.0]).collect();
    x.extend([[0.0; 4], [1.0, 0.0, 0.0, 0.0], [7.5, 0.0, 0.0, 0.0]]);
    check("shininess_to_roughness", &x, &run(&g, 18, &x), |x| vec![msenv_core::shininess::Shininess(x[0]).perceptual().0], 1e-6, 1e-6);

    // The GGX volume's radius: r beyond [r_min, 1] clamped, both kinds.
    let ggx_kind = |k: f64| if k == 0.0 { RoughnessRadiusKind::Linear } else { RoughnessRadiusKind::Log };
    let mut x: Vec<[f32; 4]> = (0..N)
        .map(|i| {
            let r_min = r.log_uniform(0.01, 0.6);
            [(r.next_f64() * 1.2 - 0.1) as f32, r_min as f32, (r.next_f64() * 0.5) as f32, (i % 2) as f32]
        })
        .collect();
    x.extend([[0.18, 0.18, 0.15, 0.0], [1.0, 0.18, 0.15, 1.0], [0.18, 0.18, 0.15, 1.0]]);
    check(
        "ggx_rho",
        &x,
        &run(&g, 19, &x),
        |x| vec![RoughnessRadius { kind: ggx_kind(x[3]), r_min: x[1], rho_min: x[2] }.rho(x[0])],
        2e-6,
        1e-6,
    );

    // Its inverse, the roughness at radius ρ (ρ beyond [ρ_min, 1] clamped).
    let mut x: Vec<[f32; 4]> = (0..N)
        .map(|i| {
            let r_min = r.log_uniform(0.01, 0.6);
            [(r.next_f64() * 1.2 - 0.1) as f32, r_min as f32, (r.next_f64() * 0.5) as f32, (i % 2) as f32]
        })
        .collect();
    x.extend([[0.15, 0.18, 0.15, 0.0], [1.0, 0.18, 0.15, 1.0], [0.15, 0.18, 0.15, 1.0], [0.0, 0.18, 0.15, 1.0]]);
    check(
        "ggx_roughness",
        &x,
        &run(&g, 25, &x),
        |x| vec![RoughnessRadius { kind: ggx_kind(x[3]), r_min: x[1], rho_min: x[2] }.roughness(x[0])],
        2e-6,
        2e-6,
    );

    // The split sum's mirror blend below r_min, r over [−0.1, 1.1], r_min over (0, 0.6] and 0.
    let mut x: Vec<[f32; 4]> = (0..N).map(|_| [(r.next_f64() * 1.2 - 0.1) as f32, r.log_uniform(0.01, 0.6) as f32, 0.0, 0.0]).collect();
    x.extend([[0.0, 0.18, 0.0, 0.0], [0.18, 0.18, 0.0, 0.0], [0.1, 0.0, 0.0, 0.0], [0.5, 0.18, 0.0, 0.0]]);
    check("sharp_blend", &x, &run(&g, 28, &x), |x| vec![msenv_core::render::split_sum::sharp_blend(x[0], x[1])], 1e-6, 1e-6);
    // The sharp ladder's blend (r in [−0.05, 0.3], r_a in [0, 0.15], r_b
    // above it, and equal ends) and its layer (r over [0, 0.3], 2 to 16
    // rungs, the default schedule among them, each rung and its neighbours).
    let mut x: Vec<[f32; 4]> = (0..N).map(|_| {
        let a = r.next_f64() * 0.15;
        [(r.next_f64() * 0.35 - 0.05) as f32, a as f32, (a + 0.001 + r.next_f64() * 0.2) as f32, 0.0]
    }).collect();
    x.extend([[0.1, 0.0, 0.1, 0.0], [0.05, 0.1, 0.1, 0.0], [0.0, 0.0, 0.035, 0.0]]);
    check("sharp_blend4", &x, &run(&g, 29, &x), |x| vec![msenv_core::sharp::blend(x[0], x[1], x[2])], 2e-6, 1e-6);
    let d = msenv_core::sharp::RungSchedule::DEFAULT;
    let mut x: Vec<[f32; 4]> = (0..N).map(|i| {
        let first = 0.01 + r.next_f64() * 0.1;
        [(r.next_f64() * 0.3) as f32, first as f32, (first + 0.02 + r.next_f64() * 0.3) as f32, (2 + i % 15) as f32]
    }).collect();
    for k in 0..d.count {
        for dr in [-1e-3, 0.0, 1e-3] {
            x.push([(d.roughness(k) + dr) as f32, d.r_first as f32, d.r_top as f32, d.count as f32]);
        }
    }
    let layer = |x: [f64; 4]| {
        let s = msenv_core::sharp::RungSchedule { count: x[3] as usize, r_first: x[1], r_top: x[2] };
        vec![s.layer(x[0])]
    };
    check("sharp_layer", &x, &run(&g, 30, &x), layer, 2e-5, 2e-5);

    // The GGX chain's lod for both mappings, 1 to 12 levels.
    let x: Vec<[f32; 4]> = (0..N).map(|i| [(r.next_f64() * 1.2 - 0.1) as f32, (1 + i % 12) as f32, (i / 12 % 2) as f32, 0.0]).collect();
    let mapping = |k: f64| if k == 0.0 { RoughnessMapping::Gltf } else { RoughnessMapping::Filament };
    check("ggx_lod", &x, &run(&g, 20, &x), |x| vec![mapping(x[2]).lod(x[0], x[1] as usize)], 2e-6, 1e-6);
    let c = run(&g, 21, &[[0.0f32; 4]])[0];
    let codes = [CODE_SPLIT_SUM, RoughnessMapping::Gltf.code(), RoughnessMapping::Filament.code(), RoughnessRadiusKind::Log.code()];
    assert_eq!(c, codes.map(|m| m as f32), "MODEL_SPLIT_SUM, MAPPING_*, GGX_RADIUS_LOG");
    assert_eq!(run(&g, 22, &[[0.0f32; 4]])[0][0], FastModel::Phong.code() as f32, "MODEL_PHONG");
    // The spread's shininess from q, q in (0, 1].
    let x: Vec<[f32; 4]> = (0..N).map(|i| [((i + 1) as f64 / N as f64) as f32, 0.0, 0.0, 0.0]).collect();
    check("s_of_q", &x, &run(&g, 24, &x), |x| vec![msenv_core::render::horizon::s_of_q(x[0])], 1e-5, 2e-6);
    // The bend towards N: R and N from the inputs (as the probe builds them
    // in f32), angles in [0, 1.6] rad.
    let mut x: Vec<[f32; 4]> = (0..N).map(|_| [(r.next_f64() * 2.0 - 1.0) as f32, (r.next_f64() * 2.0 - 1.0) as f32, (r.next_f64() * 2.0 - 1.0) as f32, (r.next_f64() * 1.6) as f32]).collect();
    x.push([0.0, 0.3, 0.0, 0.5]);
    check("bend", &x, &run(&g, 23, &x), |x| {
        let f = |v: DVec3| v.as_vec3().normalize().as_dvec3();
        let (rr, nn) = (f(DVec3::new(x[0], x[1], 0.0)), f(DVec3::new(x[2], 0.3, 1.0)));
        let d = msenv_core::render::horizon::bend(rr, nn, x[3]);
        vec![d.x, d.y, d.z]
    }, 2e-6, 0.0);
    let codes = [FastModel::Prefiltered.code(), FastModel::Modified.code(), FastModel::Phong.code(), CODE_SPLIT_SUM];
    assert!((1..codes.len()).all(|i| !codes[..i].contains(&codes[i])), "the model codes are distinct: {codes:?}");

    // The generated constants, read back from the shader.
    let one = [[0.0f32; 4]];
    let c = run(&g, 14, &one)[0];
    assert_eq!(c, [std::f32::consts::PI, msenv_core::shininess::ALPHA_FLOOR as f32, lobe::SIGMA_S_FLOOR as f32, 1.0], "PI, ALPHA_FLOOR, SIGMA_S_FLOOR, NO_CEN");
    let c = run(&g, 26, &one)[0];
    let kernels = [Kernel::CODE_PHONG, Kernel::CODE_GGX, Kernel::CODE_CHARLIE, Kernel::CODE_LAMBERT];
    assert_eq!(c, kernels.map(|k| k as f32), "KERNEL_*");
    assert!((1..4).all(|i| !kernels[..i].contains(&kernels[i])), "the kernel codes are distinct: {kernels:?}");
    let c = run(&g, 27, &one)[0];
    let ring = [msenv_core::filter::BROAD_SIGMA as f32, msenv_core::filter::RING_TEXELS_PER_K as f32, msenv_gpu::shader::MAX_KERNEL_PARTS as f32, 0.0];
    assert_eq!(c, ring, "BROAD_SIGMA, RING_TEXELS_PER_K, MAX_KERNEL_PARTS");
    let c = run(&g, 15, &one)[0];
    assert_eq!(c, [RadiusKind::Sqrt.code() as f32, RadiusKind::Log.code() as f32, 0.0, 1.0], "RADIUS_*, LAYOUT_*");
    let c = run(&g, 16, &one)[0];
    let modes = [ShininessSource::MODE_CONST, ShininessSource::MODE_EXPONENTIAL, ShininessSource::MODE_DIRECT, ShininessSource::MODE_ROUGHNESS];
    assert_eq!(c, modes.map(|m| m as f32), "SHININESS_*");
    let c = run(&g, 17, &one)[0];
    assert_eq!(c, [FastModel::Prefiltered.code() as f32, FastModel::Modified.code() as f32, 0.0, 1.0], "MODEL_*, BACKGROUND_*");
}

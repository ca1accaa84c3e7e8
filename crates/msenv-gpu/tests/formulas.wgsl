// The drift test's probe (tests/formulas.rs): runs one maps.wgsl function,
// chosen by `probe.mode`, on every input. Composed after the prelude and
// maps.wgsl exactly as the real shaders are.

struct Probe {
    mode: u32,
    count: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<storage, read> inputs: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> outputs: array<vec4<f32>>;
@group(0) @binding(2) var<uniform> probe: Probe;

fn eval(m: u32, x: vec4<f32>) -> vec4<f32> {
    switch m {
        case 0u: { return vec4<f32>(msenv_level_sigma(x.x), 0.0, 0.0, 0.0); }
        case 1u: { return vec4<f32>(msenv_truncation_cos(x.x, x.y), 0.0, 0.0, 0.0); }
        case 2u: { return vec4<f32>(msenv_ln_one_minus(x.x), 0.0, 0.0, 0.0); }
        case 3u: { return vec4<f32>(msenv_width_blend(x.x, x.y, x.z), 0.0, 0.0, 0.0); }
        case 4u: { return vec4<f32>(msenv_rho(x.x, x.y, x.z, u32(x.w)), 0.0, 0.0, 0.0); }
        case 5u: { return vec4<f32>(msenv_radius_shininess(x.x, x.y, x.z, u32(x.w)), 0.0, 0.0, 0.0); }
        case 6u: { return vec4<f32>(msenv_cube_lod(x.x, x.y, x.z, x.w), 0.0, 0.0, 0.0); }
        case 7u: { return vec4<f32>(msenv_latlong_uv(x.xyz), 0.0, 0.0); }
        case 8u: { return vec4<f32>(msenv_cube_point(u32(x.x), x.y, x.z), 0.0); }
        case 9u: { return vec4<f32>(msenv_roughness_to_s(x.x), 0.0, 0.0, 0.0); }
        case 10u: { return vec4<f32>(msenv_exponential_shininess(x.x, x.y, x.z), 0.0, 0.0, 0.0); }
        case 11u: { return vec4<f32>(msenv_horizon_coords(x.x, x.y), 0.0, 0.0); }
        case 12u: { return vec4<f32>(msenv_luminance(x.xyz), 0.0, 0.0, 0.0); }
        case 13u: { return vec4<f32>(msenv_srgb_oetf(x.x), 0.0, 0.0, 0.0); }
        case 18u: { return vec4<f32>(msenv_shininess_to_roughness(x.x), 0.0, 0.0, 0.0); }
        case 19u: { return vec4<f32>(msenv_ggx_rho(x.x, x.y, x.z, u32(x.w)), 0.0, 0.0, 0.0); }
        case 20u: { return vec4<f32>(msenv_ggx_lod(x.x, x.y, u32(x.z)), 0.0, 0.0, 0.0); }
        case 21u: { return vec4<f32>(f32(MODEL_SPLIT_SUM), f32(MAPPING_GLTF), f32(MAPPING_FILAMENT), f32(GGX_RADIUS_LOG)); }
        case 22u: { return vec4<f32>(f32(MODEL_PHONG), 0.0, 0.0, 0.0); }
        case 24u: { return vec4<f32>(msenv_s_of_q(x.x), 0.0, 0.0, 0.0); }
        case 23u: { return vec4<f32>(msenv_bend(normalize(vec3<f32>(x.x, x.y, 0.0)), normalize(vec3<f32>(x.z, 0.3, 1.0)), x.w), 0.0); }
        case 28u: { return vec4<f32>(msenv_sharp_blend(x.x, x.y), 0.0, 0.0, 0.0); }
        case 29u: { return vec4<f32>(msenv_sharp_blend4(x.x, x.y, x.z), 0.0, 0.0, 0.0); }
        case 30u: { return vec4<f32>(msenv_sharp_layer(x.x, x.y, x.z, x.w), 0.0, 0.0, 0.0); }
        case 25u: { return vec4<f32>(msenv_ggx_roughness(x.x, x.y, x.z, u32(x.w)), 0.0, 0.0, 0.0); }
        case 26u: { return vec4<f32>(f32(KERNEL_PHONG), f32(KERNEL_GGX), f32(KERNEL_CHARLIE), f32(KERNEL_LAMBERT)); }
        case 27u: { return vec4<f32>(BROAD_SIGMA, RING_TEXELS_PER_K, f32(MAX_KERNEL_PARTS), 0.0); }
        // The generated constants, as the shaders see them.
        case 14u: { return vec4<f32>(PI, ALPHA_FLOOR, SIGMA_S_FLOOR, f32(NO_CEN == 0xffffffffu)); }
        case 15u: { return vec4<f32>(f32(RADIUS_SQRT), f32(RADIUS_LOG), f32(LAYOUT_VOLUME), f32(LAYOUT_CUBE)); }
        case 16u: { return vec4<f32>(f32(SHININESS_CONST), f32(SHININESS_EXPONENTIAL), f32(SHININESS_DIRECT), f32(SHININESS_ROUGHNESS)); }
        case 17u: { return vec4<f32>(f32(MODEL_PREFILTERED), f32(MODEL_MODIFIED), f32(BACKGROUND_LATLONG), f32(BACKGROUND_MAP)); }
        default: { return vec4<f32>(-1.0); }
    }
}

@compute @workgroup_size(64)
fn run(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= probe.count {
        return;
    }
    outputs[i] = eval(probe.mode, inputs[i]);
}

// Linear radiance → 8-bit display values: exposure, clamp, the sRGB curve
// (msenv_core::metrics::to_8bit; the curve is maps.wgsl's), written to an
// Rgba8Unorm target.

@group(0) @binding(0) var src: texture_2d<f32>;

struct U {
    // x: exposure
    p: vec4<f32>,
}
@group(0) @binding(1) var<uniform> u: U;

@vertex
fn vs(@builtin(vertex_index) k: u32) -> @builtin(position) vec4<f32> {
    return msenv_fullscreen(k, 0.0);
}

@fragment
fn fs(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let c = clamp(textureLoad(src, vec2<i32>(p.xy), 0).rgb * u.p.x, vec3<f32>(0.0), vec3<f32>(1.0));
    return vec4<f32>(msenv_srgb_oetf(c.x), msenv_srgb_oetf(c.y), msenv_srgb_oetf(c.z), 1.0);
}

// The mappings every msenv shader shares: each function is the f32 twin of
// one Rust definition, named above it, and nothing else in WGSL re-derives
// it. `shader::compose` puts this module (after the constants it generates
// from Rust: PI, the kind codes, LUMA, ALPHA_FLOOR, …) ahead of render.wgsl,
// bake.wgsl and display.wgsl. `tests/formulas.rs` runs every function here on
// the GPU over ≥ 10⁴ inputs (poles, seams, face edges, level boundaries
// included) against its Rust original, so a drift on either side fails.

// lobe::level_sigma: the width that picks the pyramid level read for s,
// min(1/√s, LEVEL_SIGMA_MAX) rad.
fn msenv_level_sigma(s: f32) -> f32 {
    return min(1.0 / sqrt(max(s, SIGMA_S_FLOOR)), LEVEL_SIGMA_MAX);
}

// lobe::truncation_cos: the cap d·ω ≥ x_min drops ε of the lobe's energy
// when x_min = ε^{1/(s+1)}.
fn msenv_truncation_cos(s: f32, eps: f32) -> f32 {
    return exp(log(eps) / (s + 1.0));
}

// lobe::ln_one_minus: ln(1 − q) for 0 ≤ q ≤ 0.1, no cancellation.
fn msenv_ln_one_minus(q: f32) -> f32 {
    return -q * (1.0 + q * (0.5 + q * (1.0 / 3.0 + q * (0.25 + q * 0.2))));
}

// lobe::width_blend: the weight of b in a blend between shininess a and b
// that is linear in the lobe width 1/√s.
fn msenv_width_blend(a: f32, b: f32, s: f32) -> f32 {
    let ia = inverseSqrt(a);
    let ib = inverseSqrt(b);
    let is = inverseSqrt(max(s, 1e-12));
    if ia == ib {
        return 0.0;
    }
    return clamp((ia - is) / (ia - ib), 0.0, 1.0);
}

// layout::RadiusMap::rho: ρ = ρ_min + (1 − ρ_min)·g(s), g(1) = 0, g(s_max) = 1;
// g = (√s − 1)/(√s_max − 1) (RADIUS_SQRT) or ln s / ln s_max (RADIUS_LOG).
fn msenv_rho(s: f32, s_max: f32, rho_min: f32, kind: u32) -> f32 {
    if s_max <= 1.0 {
        return 1.0;
    }
    let sc = clamp(s, 1.0, s_max);
    var gg: f32;
    if kind == RADIUS_SQRT {
        gg = (sqrt(sc) - 1.0) / (sqrt(s_max) - 1.0);
    } else {
        gg = log(sc) / log(s_max);
    }
    return rho_min + (1.0 - rho_min) * gg;
}

// layout::RadiusMap::shininess: the inverse of msenv_rho (clamped).
fn msenv_radius_shininess(rho: f32, s_max: f32, rho_min: f32, kind: u32) -> f32 {
    let g = clamp((rho - rho_min) / (1.0 - rho_min), 0.0, 1.0);
    if kind == RADIUS_SQRT {
        let r = 1.0 + g * (sqrt(s_max) - 1.0);
        return r * r;
    }
    return exp(g * log(s_max));
}

// layout::LevelMap::lod: s_k = s_max·q^(−k); the whole level from the
// schedule, the fraction by msenv_width_blend between s_k and s_{k+1}.
fn msenv_cube_lod(s: f32, s_max: f32, q: f32, levels: f32) -> f32 {
    let last = levels - 1.0;
    let x = log(s_max / max(s, 1e-12)) / log(q);
    if x <= 0.0 {
        return 0.0;
    }
    if x >= last {
        return last;
    }
    let k = floor(x);
    let sk = s_max / pow(q, k);
    let t = msenv_width_blend(sk, sk / q, s);
    return min(k + t, last);
}

// dir::latlong_uv: u = ½ + atan2(x, −z)/2π ∈ (0, 1] (the seam at u = 0 ≡ 1),
// v = acos(y)/π; d unit.
fn msenv_latlong_uv(d: vec3<f32>) -> vec2<f32> {
    let u = 0.5 + atan2(d.x, -d.z) / (2.0 * PI);
    let v = acos(clamp(d.y, -1.0, 1.0)) / PI;
    return vec2<f32>(u, v);
}

// dir::cube_point: the point N + a·T + b·B of face f's plane (Vulkan / KTX2
// face order and orientation, dir::face_frame), not normalised.
fn msenv_cube_point(f: u32, a: f32, b: f32) -> vec3<f32> {
    switch f {
        case 0u: { return vec3<f32>(1.0, -b, -a); }
        case 1u: { return vec3<f32>(-1.0, -b, a); }
        case 2u: { return vec3<f32>(a, 1.0, b); }
        case 3u: { return vec3<f32>(a, -1.0, -b); }
        case 4u: { return vec3<f32>(a, -b, 1.0); }
        default: { return vec3<f32>(-a, -b, -1.0); }
    }
}

// shininess::PerceptualRoughness::shininess: α = r² (floored at ALPHA_FLOOR),
// s = (2/α² − 2)/4.
fn msenv_roughness_to_s(r: f32) -> f32 {
    let a = max(r * r, ALPHA_FLOOR);
    return max((2.0 / (a * a) - 2.0) / 4.0, 0.0);
}

// shininess::Shininess::perceptual: the inverse of msenv_roughness_to_s,
// α = √(2/(4s + 2)), r = √α.
fn msenv_shininess_to_roughness(s: f32) -> f32 {
    return sqrt(sqrt(2.0 / (4.0 * max(s, 0.0) + 2.0)));
}

// ibl::RoughnessRadius::rho: the GGX volume's radius for roughness r,
// ρ = ρ_min + (1 − ρ_min)·g(r), r clamped to [r_min, 1];
// g = (1 − r)/(1 − r_min) (GGX_RADIUS_LINEAR) or ln r / ln r_min (GGX_RADIUS_LOG).
fn msenv_ggx_rho(r: f32, r_min: f32, rho_min: f32, kind: u32) -> f32 {
    let rc = clamp(r, r_min, 1.0);
    var gg: f32;
    if kind == GGX_RADIUS_LOG {
        gg = log(rc) / log(r_min);
    } else {
        gg = (1.0 - rc) / (1.0 - r_min);
    }
    return rho_min + (1.0 - rho_min) * gg;
}

// ibl::RoughnessRadius::roughness: the inverse of msenv_ggx_rho, the
// roughness the GGX volume holds at radius ρ, g = (ρ − ρ_min)/(1 − ρ_min)
// clamped to [0, 1]; r = 1 − g·(1 − r_min) (GGX_RADIUS_LINEAR) or r_min^g
// (GGX_RADIUS_LOG).
fn msenv_ggx_roughness(rho: f32, r_min: f32, rho_min: f32, kind: u32) -> f32 {
    let g = clamp((rho - rho_min) / (1.0 - rho_min), 0.0, 1.0);
    if kind == GGX_RADIUS_LOG {
        return exp(g * log(r_min));
    }
    return 1.0 - g * (1.0 - r_min);
}

// render::split_sum::sharp_blend: below the GGX volume's r_min, the weight
// of its r_min lobe against the mirror (the panorama), linear in α = r²:
// clamp(r²/r_min², 0, 1).
fn msenv_sharp_blend(r: f32, r_min: f32) -> f32 {
    if r_min <= 0.0 {
        return 1.0;
    }
    return clamp(r * r / (r_min * r_min), 0.0, 1.0);
}

// sharp::blend: the weight of the rougher of two lobes r_a < r_b at r,
// linear in α² = r⁴, clamped to [0, 1] (1 where r_b ≤ r_a).
fn msenv_sharp_blend4(r: f32, r_a: f32, r_b: f32) -> f32 {
    let a = r_a * r_a * r_a * r_a;
    let b = r_b * r_b * r_b * r_b;
    if b <= a {
        return 1.0;
    }
    return clamp((r * r * r * r - a) / (b - a), 0.0, 1.0);
}

// sharp::RungSchedule::layer: the fractional layer of the sharp ladder
// (`count` rungs geometric from r_first to r_top) a read at r takes, r
// clamped to [r_first, r_top]: the rung k below r, plus msenv_sharp_blend4
// between rungs k and k + 1.
fn msenv_sharp_rung(k: f32, r_first: f32, r_top: f32, count: f32) -> f32 {
    if k >= count - 1.0 {
        return r_top;
    }
    return r_first * pow(r_top / r_first, k / (count - 1.0));
}

fn msenv_sharp_layer(r: f32, r_first: f32, r_top: f32, count: f32) -> f32 {
    let rc = clamp(r, r_first, r_top);
    let last = count - 1.0;
    let x = clamp(log(rc / r_first) / log(r_top / r_first) * last, 0.0, last);
    let k = min(floor(x), count - 2.0);
    return k + msenv_sharp_blend4(rc, msenv_sharp_rung(k, r_first, r_top, count), msenv_sharp_rung(k + 1.0, r_first, r_top, count));
}

// ibl::RoughnessMapping::lod: the level a GGX chain of `levels` levels is
// read at for roughness r (clamped to [0, 1]), m = levels − 1:
// r·m (MAPPING_GLTF) or m·r·(2 − r) (MAPPING_FILAMENT).
fn msenv_ggx_lod(r: f32, levels: f32, mapping: u32) -> f32 {
    let m = max(levels - 1.0, 0.0);
    let rc = clamp(r, 0.0, 1.0);
    if mapping == MAPPING_FILAMENT {
        return m * rc * (2.0 - rc);
    }
    return rc * m;
}

// render::material::exponential_shininess: g ∈ [0, 1] → s = min·(max/min)^g.
fn msenv_exponential_shininess(g: f32, s_min: f32, s_max: f32) -> f32 {
    return s_min * pow(s_max / s_min, clamp(g, 0.0, 1.0));
}

// render::horizon::bend: R turned towards N by `angle`, in their plane; R
// itself where N ∥ R.
fn msenv_bend(r: vec3<f32>, n: vec3<f32>, angle: f32) -> vec3<f32> {
    let t = n - dot(n, r) * r;
    let len = length(t);
    if len < 1e-9 || angle == 0.0 {
        return r;
    }
    return cos(angle) * r + sin(angle) * (t / len);
}

// render::horizon::HorizonTable::coords: the horizon table's coordinates of
// shininess s and c = N·V, (c clamped to [0, 1], q = 1/√(s+1)).
fn msenv_horizon_coords(s: f32, c: f32) -> vec2<f32> {
    return vec2<f32>(clamp(c, 0.0, 1.0), 1.0 / sqrt(max(s, 0.0) + 1.0));
}

// render::horizon::s_of_q: s = 1/q² − 1 (the largest f32 at q = 0).
fn msenv_s_of_q(q: f32) -> f32 {
    if q <= 0.0 {
        return 3.4e38;
    }
    return max(1.0 / (q * q) - 1.0, 0.0);
}

// image::luminance: Rec. 709 / sRGB weights.
fn msenv_luminance(c: vec3<f32>) -> f32 {
    return LUMA_R * c.x + LUMA_G * c.y + LUMA_B * c.z;
}

// metrics::srgb_oetf: linear → sRGB-encoded, for x in [0, 1].
fn msenv_srgb_oetf(x: f32) -> f32 {
    if x <= 0.0031308 {
        return 12.92 * x;
    }
    return 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

// The clip-space corner k (0, 1, 2) of one triangle that covers the whole
// viewport, at depth z: the full-screen passes (background, display) draw it.
fn msenv_fullscreen(k: u32, z: f32) -> vec4<f32> {
    let x = f32((k << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(k & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, z, 1.0);
}

// The fast path on the GPU: L_o = kd·S(N,1) + ks·S(R,s), S read from the
// volume (t = 0.5 + 0.5·ρ(s)·d, one trilinear fetch: the paper's 3-D texture
// lookup) or the cube chain (textureSampleLevel at lod(s)). Mirrors
// msenv-core's render::shade and layout samplers. With MODEL_SPLIT_SUM
// (glTF metallic-roughness, render::split_sum): L_o = kd·I(N) +
// P(R, r)·(ks·A + B), P from the GGX volume or chain indexed by roughness,
// I the irradiance cube, (A, B) the DFG table at (N·V, r). MODEL_PHONG and
// MODEL_MODIFIED scale the specular term by the horizon table's H or M at
// (s, N·V) (render::horizon). The mappings are maps.wgsl's
// (composed ahead of this file with the generated constants, shader.rs); their
// parameters come from the Rust definitions (layout.rs) through the uniforms.

struct Globals {
    view_proj: mat4x4<f32>,
    // World → environment frame (rotation about +Y), upper-left 3×3.
    env_rot: mat4x4<f32>,
    // xyz: eye position; w: 1 for an orthographic camera.
    eye: vec4<f32>,
    forward: vec4<f32>,
    // Perspective: right·tan(fov/2)·aspect and up·tan(fov/2).
    ray_right: vec4<f32>,
    ray_up: vec4<f32>,
    // x, y: viewport size in pixels.
    viewport: vec4<f32>,
    // x: layout (LAYOUT_*); y: radius kind (RADIUS_*);
    // z: model (MODEL_*); w: background (BACKGROUND_*).
    mode: vec4<u32>,
    // Volume: (s_max, rho_min, -, s_bg). Cube: (s_max, ratio, levels, s_bg);
    // s_bg: the shininess at which the background reads the map.
    // Split sum: GGX volume (r_min, rho_min, -, -), mode.y its radius kind
    // (GGX_RADIUS_*); GGX cube (levels, -, -, -), mode.y its mapping (MAPPING_*).
    map: vec4<f32>,
    // The GGX volume's sharp ladder (sharp::SharpLadder, binding 8):
    // (r_first, r_top, layers, -); r_top = 0 where there is none.
    sharp: vec4<f32>,
};

struct MaterialU {
    kd: vec4<f32>,
    ks: vec4<f32>,
    // x: constant s; y: min; z: max (exponential maps).
    shin: vec4<f32>,
    // x: kd textured; y: ks textured; z: shininess mode (SHININESS_*).
    flags: vec4<u32>,
};

@group(0) @binding(0) var<uniform> g: Globals;
@group(0) @binding(1) var volume_tex: texture_3d<f32>;
@group(0) @binding(2) var cube_tex: texture_cube<f32>;
@group(0) @binding(3) var map_sampler: sampler;
@group(0) @binding(4) var latlong_tex: texture_2d<f32>;
@group(0) @binding(5) var irradiance_tex: texture_cube<f32>;
@group(0) @binding(6) var model_tex: texture_2d<f32>;
@group(0) @binding(7) var model_tex2: texture_2d<f32>;
@group(0) @binding(8) var sharp_tex: texture_2d_array<f32>;

@group(1) @binding(0) var<uniform> mat: MaterialU;
@group(1) @binding(1) var kd_tex: texture_2d<f32>;
@group(1) @binding(2) var ks_tex: texture_2d<f32>;
@group(1) @binding(3) var s_tex: texture_2d<f32>;

// The four texels and two weights of a bilinear fetch on a `size` grid,
// texel centres at (i+½)/W, wrapping in u; in v wrapping (materials) or
// clamping (lat-long).
struct Taps {
    xs: vec2<i32>,
    ys: vec2<i32>,
    f: vec2<f32>,
};

fn bilinear_taps(size: vec2<i32>, uv: vec2<f32>, clamp_v: bool) -> Taps {
    let p = uv * vec2<f32>(size) - vec2<f32>(0.5);
    let p0 = floor(p);
    let i0 = vec2<i32>(p0);
    let xs = vec2<i32>(((i0.x % size.x) + size.x) % size.x, (((i0.x + 1) % size.x) + size.x) % size.x);
    var ys: vec2<i32>;
    if clamp_v {
        ys = vec2<i32>(clamp(i0.y, 0, size.y - 1), clamp(i0.y + 1, 0, size.y - 1));
    } else {
        ys = vec2<i32>(((i0.y % size.y) + size.y) % size.y, (((i0.y + 1) % size.y) + size.y) % size.y);
    }
    return Taps(xs, ys, p - p0);
}

// The blend of a fetch's four texels a (x0, y0), b (x1, y0), c (x0, y1), d (x1, y1).
fn bilinear_blend(t: Taps, a: vec3<f32>, b: vec3<f32>, c: vec3<f32>, d: vec3<f32>) -> vec3<f32> {
    let top = a + t.f.x * (b - a);
    let bot = c + t.f.x * (d - c);
    return top + t.f.y * (bot - top);
}

// Bilinear fetch (bilinear_taps), by hand with textureLoad so that f32
// textures need no filtering feature and the CPU's Texture::sample and
// sample_latlong_bilinear are reproduced exactly.
fn bilinear(t: texture_2d<f32>, uv: vec2<f32>, clamp_v: bool) -> vec3<f32> {
    let k = bilinear_taps(vec2<i32>(textureDimensions(t)), uv, clamp_v);
    let a = textureLoad(t, vec2<i32>(k.xs.x, k.ys.x), 0).rgb;
    let b = textureLoad(t, vec2<i32>(k.xs.y, k.ys.x), 0).rgb;
    let c = textureLoad(t, vec2<i32>(k.xs.x, k.ys.y), 0).rgb;
    let d = textureLoad(t, vec2<i32>(k.xs.y, k.ys.y), 0).rgb;
    return bilinear_blend(k, a, b, c, d);
}

// The map in world direction d at shininess s: layout::Volume::sample or
// layout::CubeChain::sample, one fetch.
fn lookup(d: vec3<f32>, s: f32) -> vec3<f32> {
    let de = normalize((g.env_rot * vec4<f32>(d, 0.0)).xyz);
    if g.mode.x == LAYOUT_VOLUME {
        let t = vec3<f32>(0.5) + 0.5 * msenv_rho(s, g.map.x, g.map.y, g.mode.y) * de;
        return textureSampleLevel(volume_tex, map_sampler, t, 0.0).rgb;
    }
    return textureSampleLevel(cube_tex, map_sampler, de, msenv_cube_lod(s, g.map.x, g.map.y, g.map.z)).rgb;
}

// One lat-long layer of the sharp ladder read bilinearly by hand, as
// `bilinear` reads the panorama (u wraps, v clamps): sample_latlong_bilinear.
fn sharp_layer_bilinear(uv: vec2<f32>, layer: i32) -> vec3<f32> {
    let k = bilinear_taps(vec2<i32>(textureDimensions(sharp_tex)), uv, true);
    let a = textureLoad(sharp_tex, vec2<i32>(k.xs.x, k.ys.x), layer, 0).rgb;
    let b = textureLoad(sharp_tex, vec2<i32>(k.xs.y, k.ys.x), layer, 0).rgb;
    let c = textureLoad(sharp_tex, vec2<i32>(k.xs.x, k.ys.y), layer, 0).rgb;
    let d = textureLoad(sharp_tex, vec2<i32>(k.xs.y, k.ys.y), layer, 0).rgb;
    return bilinear_blend(k, a, b, c, d);
}

// sharp::SharpLadder::sample: the two layers around msenv_sharp_layer(r),
// each bilinear, linear between them (environment-frame direction de).
fn lookup_sharp(de: vec3<f32>, r: f32) -> vec3<f32> {
    let n = i32(g.sharp.z);
    let z = msenv_sharp_layer(r, g.sharp.x, g.sharp.y, g.sharp.z);
    let k = min(i32(floor(z)), n - 1);
    let t = z - f32(k);
    let uv0 = msenv_latlong_uv(de);
    let uv = vec2<f32>(uv0.x - floor(uv0.x), uv0.y);
    let a = sharp_layer_bilinear(uv, k);
    if t <= 0.0 || k + 1 >= n {
        return a;
    }
    return a + t * (sharp_layer_bilinear(uv, k + 1) - a);
}

// The GGX map in world direction d at perceptual roughness r:
// ibl::IblVolume::sample or ibl::IblChain::sample, one fetch; below the
// sharp ladder's r_top (g.sharp.y) the ladder; without a ladder, below the
// volume's r_min (g.map.x) the panorama (the mirror, read as the background
// is) blended into the r_min shell, render::split_sum::specular.
fn lookup_rough(d: vec3<f32>, r: f32) -> vec3<f32> {
    let de = normalize((g.env_rot * vec4<f32>(d, 0.0)).xyz);
    if g.mode.x == LAYOUT_VOLUME {
        // Below the sharp ladder's r_top, the ladder; below its first rung,
        // the mirror blended into that rung; between r_top and a rougher
        // r_min, the two blended (render::split_sum::specular).
        if g.sharp.y > 0.0 && r >= g.sharp.y && r < g.map.x {
            let t = vec3<f32>(0.5) + 0.5 * msenv_ggx_rho(g.map.x, g.map.x, g.map.y, g.mode.y) * de;
            let p = textureSampleLevel(volume_tex, map_sampler, t, 0.0).rgb;
            let a = lookup_sharp(de, g.sharp.y);
            return a + msenv_sharp_blend4(r, g.sharp.y, g.map.x) * (p - a);
        }
        if r < g.sharp.y {
            if r >= g.sharp.x {
                return lookup_sharp(de, r);
            }
            let p = lookup_sharp(de, g.sharp.x);
            let uv = msenv_latlong_uv(de);
            let m = bilinear(latlong_tex, vec2<f32>(uv.x - floor(uv.x), uv.y), true);
            return m + msenv_sharp_blend4(r, 0.0, g.sharp.x) * (p - m);
        }
        let t = vec3<f32>(0.5) + 0.5 * msenv_ggx_rho(r, g.map.x, g.map.y, g.mode.y) * de;
        let p = textureSampleLevel(volume_tex, map_sampler, t, 0.0).rgb;
        if r < g.map.x {
            let uv = msenv_latlong_uv(de);
            let m = bilinear(latlong_tex, vec2<f32>(uv.x - floor(uv.x), uv.y), true);
            return m + msenv_sharp_blend(r, g.map.x) * (p - m);
        }
        return p;
    }
    return textureSampleLevel(cube_tex, map_sampler, de, msenv_ggx_lod(r, g.map.x, g.mode.y)).rgb;
}

// render::split_sum::grid_bilinear: a 2-D table read bilinearly at (x, y)
// on its end-point grid (grid point i at i/(n−1)), clamped (by hand: f32
// textures need no filtering feature). The model's tables: binding 6 the
// DFG table (split sum) or the horizon table's factors and bends (Phong
// models), binding 7 the horizon table's spreads.
fn grid_bilinear(t: texture_2d<f32>, xy: vec2<f32>) -> vec4<f32> {
    let n = i32(textureDimensions(t).x);
    let x = clamp(xy.x, 0.0, 1.0) * f32(n - 1);
    let y = clamp(xy.y, 0.0, 1.0) * f32(n - 1);
    let x0 = floor(x);
    let y0 = floor(y);
    let fx = x - x0;
    let fy = y - y0;
    let xs = vec2<i32>(clamp(i32(x0), 0, n - 1), clamp(i32(x0) + 1, 0, n - 1));
    let ys = vec2<i32>(clamp(i32(y0), 0, n - 1), clamp(i32(y0) + 1, 0, n - 1));
    let a = textureLoad(t, vec2<i32>(xs.x, ys.x), 0);
    let b = textureLoad(t, vec2<i32>(xs.y, ys.x), 0);
    let c = textureLoad(t, vec2<i32>(xs.x, ys.y), 0);
    let d = textureLoad(t, vec2<i32>(xs.y, ys.y), 0);
    let top = a + fx * (b - a);
    let bot = c + fx * (d - c);
    return top + fy * (bot - top);
}

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) pos: vec3<f32>,
    @location(1) nrm: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

@vertex
fn vs_object(@location(0) pos: vec3<f32>, @location(1) nrm: vec3<f32>, @location(2) uv: vec2<f32>) -> VsOut {
    var o: VsOut;
    o.clip = g.view_proj * vec4<f32>(pos, 1.0);
    o.pos = pos;
    o.nrm = nrm;
    o.uv = uv;
    return o;
}

@fragment
fn fs_object(i: VsOut) -> @location(0) vec4<f32> {
    var v: vec3<f32>;
    if g.eye.w > 0.5 {
        v = -g.forward.xyz;
    } else {
        v = normalize(g.eye.xyz - i.pos);
    }
    var n = normalize(i.nrm);
    if dot(n, v) < 0.0 {
        n = -n;
    }
    var kd = mat.kd.rgb;
    if mat.flags.x != 0u {
        kd = bilinear(kd_tex, i.uv, false);
    }
    var ks = mat.ks.rgb;
    if mat.flags.y != 0u {
        ks = bilinear(ks_tex, i.uv, false);
    }
    // render::material::ShininessSource::both_at: s, and the roughness
    // through the one conversion (a roughness texture gives it directly).
    var s = mat.shin.x;
    var rough = -1.0;
    if mat.flags.z == SHININESS_EXPONENTIAL {
        s = msenv_exponential_shininess(bilinear(s_tex, i.uv, false).r, mat.shin.y, mat.shin.z);
    } else if mat.flags.z == SHININESS_DIRECT {
        s = max(bilinear(s_tex, i.uv, false).r, 0.0);
    } else if mat.flags.z == SHININESS_ROUGHNESS {
        rough = clamp(bilinear(s_tex, i.uv, false).r, 0.0, 1.0);
        s = msenv_roughness_to_s(rough);
    }
    let ndv = dot(n, v);
    let r = 2.0 * ndv * n - v;
    if g.mode.z == MODEL_SPLIT_SUM {
        if rough < 0.0 {
            rough = clamp(msenv_shininess_to_roughness(s), 0.0, 1.0);
        }
        let nv = clamp(ndv, MIN_N_DOT_V, 1.0);
        let irradiance = textureSampleLevel(irradiance_tex, map_sampler, normalize((g.env_rot * vec4<f32>(n, 0.0)).xyz), 0.0).rgb;
        let ab = grid_bilinear(model_tex, vec2<f32>(nv, rough));
        return vec4<f32>(kd * irradiance + lookup_rough(r, rough) * (ks * ab.x + ab.y), 1.0);
    }
    let diffuse = lookup(n, 1.0);
    // render::horizon::HorizonTable::fix: the factor, the bend and the
    // spread (as q = 1/√(s'+1)) of the phong or modified lobe.
    var f = 1.0;
    var dir = r;
    var s_read = s;
    if g.mode.z == MODEL_PHONG || g.mode.z == MODEL_MODIFIED {
        let at = msenv_horizon_coords(s, ndv);
        let t = grid_bilinear(model_tex, at);
        let u = grid_bilinear(model_tex2, at);
        if g.mode.z == MODEL_PHONG {
            f = t.x;
            dir = msenv_bend(r, n, t.z);
            s_read = msenv_s_of_q(u.x);
        } else {
            f = t.y;
            dir = msenv_bend(r, n, t.w);
            s_read = msenv_s_of_q(u.y);
        }
    }
    let spec = lookup(dir, s_read);
    return vec4<f32>(kd * diffuse + ks * f * spec, 1.0);
}

@vertex
fn vs_background(@builtin(vertex_index) k: u32) -> @builtin(position) vec4<f32> {
    return msenv_fullscreen(k, 1.0);
}

@fragment
fn fs_background(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    // render::scene::Camera::ray_dir at the pixel centre p.xy.
    var d: vec3<f32>;
    if g.eye.w > 0.5 {
        d = g.forward.xyz;
    } else {
        let nx = 2.0 * p.x / g.viewport.x - 1.0;
        let ny = 1.0 - 2.0 * p.y / g.viewport.y;
        d = normalize(g.forward.xyz + g.ray_right.xyz * nx + g.ray_up.xyz * ny);
    }
    if g.mode.w == BACKGROUND_MAP {
        return vec4<f32>(lookup(d, g.map.w), 1.0);
    }
    let de = normalize((g.env_rot * vec4<f32>(d, 0.0)).xyz);
    let uv = msenv_latlong_uv(de);
    return vec4<f32>(bilinear(latlong_tex, vec2<f32>(uv.x - floor(uv.x), uv.y), true), 1.0);
}

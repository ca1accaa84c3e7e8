// The bake's filter on the GPU (after maps.wgsl, composed by shader.rs): the pyramid (solid-angle-weighted 2×2
// means, power centroids) and S(d, s) over the truncated lobe evaluated at
// every cube texel / volume voxel centre — msenv_core::filter::eval_level
// and pyramid::Level::downsample, line for line, in f32.
//
// All pyramid levels live in one buffer `tex`; `levels[k]` says where.
// Per level: planes r, g, b (n = w·h each) at `rgb`, centroid planes x, y, z
// at `cen` (none at level 0: NO_CEN), and per-row (cos θ, sin θ, ΔΩ) at
// `rows` in `rowtab`, per-column (cos φ, sin φ) at `cols` in `coltab`.


struct LevelInfo {
    width: u32,
    height: u32,
    rgb: u32,
    cen: u32,
    rows: u32,
    cols: u32,
    _pad0: u32,
    _pad1: u32,
}

struct Params {
    // 0: cube level, 1: volume, 2: downsample, 3: microfacet cube level,
    // 4: microfacet (GGX) volume, 5: the kernel-parts probe
    mode: u32,
    // cube: face size n; volume: side N; downsample: target level
    size: u32,
    // cube: the pyramid level read; volume, microfacet: number of pyramid levels
    level: u32,
    // volume: the radius kind (RADIUS_*; GGX_RADIUS_* for the microfacet volume)
    radius_kind: u32,
    // cube: s; volume: s_max
    s: f32,
    // cube, microfacet cube: x_min; volume: ε (energy dropped)
    x_min: f32,
    // volume: ρ_min
    rho_min: f32,
    // volume: texels per σ
    texels_per_sigma: f32,
    // volume: voxels farther than this from the centre stay 0
    reach: f32,
    // threads per row of the dispatch grid (2-D dispatch for big volumes)
    row_threads: u32,
    // microfacet passes: the kernel (KERNEL_*)
    kernel: u32,
    // microfacet cube level: the kernel's α (GGX, Charlie)
    alpha: f32,
    // microfacet volume: the smallest roughness r_min (its outer shell)
    r_min: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<storage, read_write> tex: array<f32>;
@group(0) @binding(1) var<storage, read> levels: array<LevelInfo>;
@group(0) @binding(2) var<storage, read> rowtab: array<f32>;
@group(0) @binding(3) var<storage, read> coltab: array<f32>;
@group(0) @binding(4) var<storage, read_write> out: array<vec4<f32>>;
@group(0) @binding(5) var<uniform> P: Params;

fn texel_dir(l: LevelInfo, x: u32, y: u32) -> vec3<f32> {
    let ct = rowtab[l.rows + 3u * y];
    let st = rowtab[l.rows + 3u * y + 1u];
    let cp = coltab[l.cols + 2u * x];
    let sp = coltab[l.cols + 2u * x + 1u];
    return vec3<f32>(st * sp, ct, -st * cp);
}

fn weigh_dir(l: LevelInfo, x: u32, y: u32) -> vec3<f32> {
    if (l.cen == NO_CEN) {
        return texel_dir(l, x, y);
    }
    let n = l.width * l.height;
    let i = y * l.width + x;
    return vec3<f32>(tex[l.cen + i], tex[l.cen + n + i], tex[l.cen + 2u * n + i]);
}

fn texel(l: LevelInfo, i: u32) -> vec3<f32> {
    let n = l.width * l.height;
    return vec3<f32>(tex[l.rgb + i], tex[l.rgb + n + i], tex[l.rgb + 2u * n + i]);
}

fn rem_euclid(a: i32, w: i32) -> i32 {
    let r = a % w;
    return select(r, r + w, r < 0);
}

// filter::Kernel's weight w(q), q = 1 − d·ω, constant factors dropped:
// Phong x^s (ln x from its series where `near`), GGX x/τ², τ = q + a(2 − q),
// Charlie x·q^m, Lambert x; `p` is Kernel::weight_param (s, a = α², m).
fn kernel_weight(kind: u32, p: f32, q: f32, near: bool) -> f32 {
    switch kind {
        case KERNEL_GGX: {
            let qq = max(q, 0.0);
            let t = qq + p * (2.0 - qq);
            return (1.0 - qq) / (t * t);
        }
        case KERNEL_CHARLIE: {
            let qq = max(q, 1e-30);
            return (1.0 - qq) * exp(p * log(qq));
        }
        case KERNEL_LAMBERT: {
            return 1.0 - q;
        }
        default: {
            var ln: f32;
            if (near) {
                ln = msenv_ln_one_minus(q);
            } else {
                ln = log(1.0 - q);
            }
            return exp(p * ln);
        }
    }
}

// Σ w·L·ΔΩ (rgb) and Σ w·ΔΩ (w) over the texels of level `li` in the cap
// d·ω ≥ x_min, each weight times the window's ramps (filter::level_sums):
// `ramps` = (rise slope, rise offset, fall slope, fall offset), each share
// clamp(q·slope + offset, 0, 1); (0, 1, 0, 1) is the whole kernel.
fn level_sums(li: u32, d: vec3<f32>, kind: u32, p: f32, x_min: f32, ramps: vec4<f32>) -> vec4<f32> {
    let l = levels[li];
    let w = l.width;
    let h = l.height;
    let ct = clamp(d.y, -1.0, 1.0);
    let st = sqrt(max(1.0 - ct * ct, 0.0));
    var cpd = 1.0;
    var spd = 0.0;
    if (st > 1e-7) {
        cpd = -d.z / st;
        spd = d.x / st;
    }
    let phi_d = atan2(spd, cpd);
    let theta_d = acos(ct);
    let theta_c = acos(clamp(x_min, -1.0, 1.0));
    // cap_rows
    let hf = f32(h);
    let r0 = u32(max(i32(ceil((theta_d - theta_c) * hf / PI - 0.5)) - 1, 0));
    let r1 = u32(min(max(i32(floor((theta_d + theta_c) * hf / PI - 0.5)) + 1, 0), i32(h) - 1));
    let centroid = l.cen != NO_CEN;
    let q_max = 1.0 - x_min;
    let near = q_max <= 0.1;
    let n = w * h;
    var acc = vec4<f32>(0.0);
    for (var row = r0; row <= r1; row = row + 1u) {
        let a = ct * rowtab[l.rows + 3u * row];
        let b = st * rowtab[l.rows + 3u * row + 1u];
        var lo = 0;
        var hi = i32(w) - 1;
        if (b <= 1e-7) {
            if (a < x_min) {
                continue;
            }
        } else {
            let t = (x_min - a) / b;
            if (t > 1.0) {
                continue;
            }
            if (t > -1.0) {
                let dphi = acos(t);
                let wf = f32(w);
                let c_lo = i32(ceil(((phi_d - dphi) / (2.0 * PI) + 0.5) * wf - 0.5)) - 1;
                let c_hi = i32(floor(((phi_d + dphi) / (2.0 * PI) + 0.5) * wf - 0.5)) + 1;
                if (c_hi - c_lo + 1 < i32(w)) {
                    lo = c_lo;
                    hi = c_hi;
                }
            }
        }
        let one_a = 1.0 - a;
        let bc = b * cpd;
        let bs = b * spd;
        let base = row * w;
        var racc = vec4<f32>(0.0);
        for (var k = lo; k <= hi; k = k + 1) {
            let col = u32(rem_euclid(k, i32(w)));
            let i = base + col;
            var q: f32;
            if (centroid) {
                q = 1.0 - (d.x * tex[l.cen + i] + d.y * tex[l.cen + n + i] + d.z * tex[l.cen + 2u * n + i]);
            } else {
                q = one_a - bc * coltab[l.cols + 2u * col] - bs * coltab[l.cols + 2u * col + 1u];
            }
            if (q < q_max) {
                let share = clamp(q * ramps.x + ramps.y, 0.0, 1.0) * clamp(q * ramps.z + ramps.w, 0.0, 1.0);
                let wt = kernel_weight(kind, p, q, near) * share;
                racc = racc + wt * vec4<f32>(tex[l.rgb + i], tex[l.rgb + n + i], tex[l.rgb + 2u * n + i], 1.0);
            }
        }
        acc = acc + racc * rowtab[l.rows + 3u * row + 2u];
    }
    return acc;
}

// The normalised value from level_sums; where the cap held no texel centre
// (a lobe far sharper than level `li`), its nearest texel (filter::normalise).
fn normalise(li: u32, d: vec3<f32>, acc: vec4<f32>) -> vec3<f32> {
    let l = levels[li];
    let w = l.width;
    let h = l.height;
    if (acc.w <= 0.0) {
        // No texel centre in the cap: the nearest texel.
        let uv = msenv_latlong_uv(d);
        let u = uv.x;
        let v = uv.y;
        let x = min(u32(max(u * f32(w), 0.0)), w - 1u);
        let y = min(u32(max(v * f32(h), 0.0)), h - 1u);
        return texel(l, y * w + x);
    }
    return acc.xyz / acc.w;
}

// S(d, s) from level `li` over the cap d·ω ≥ x_min (filter::eval_level).
fn eval_level(li: u32, d: vec3<f32>, s: f32, x_min: f32) -> vec3<f32> {
    return normalise(li, d, level_sums(li, d, KERNEL_PHONG, s, x_min, WHOLE));
}

// The window of the whole kernel: both ramps 1 everywhere.
const WHOLE: vec4<f32> = vec4<f32>(0.0, 1.0, 0.0, 1.0);

// filter::level_for_sigma: the coarsest of the `count` pyramid levels whose
// row spacing π/H is at most σ/k.
fn level_for_sigma(sigma: f32, count: u32) -> u32 {
    let h_max = sigma / P.texels_per_sigma;
    var best = 0u;
    for (var i = 0u; i < count; i = i + 1u) {
        if (PI / f32(levels[i].height) <= h_max) {
            best = i;
        }
    }
    return best;
}

// The pyramid levels a microfacet kernel is read from, finest first, each
// with its share (window ramps) and its cap: Filter::kernel_parts, with
// Kernel::sigma (GGX min(α, BROAD_SIGMA), Charlie min(2α, BROAD_SIGMA/2),
// Lambert BROAD_SIGMA) and Kernel::ring_texels (GGX only). The probe
// `probe_parts` runs it against the Rust on the same inputs (msenv-gpu's
// tests), so the two cannot drift.
struct Parts {
    count: u32,
    level: array<u32, MAX_KERNEL_PARTS>,
    cut: array<f32, MAX_KERNEL_PARTS>,
    ramps: array<vec4<f32>, MAX_KERNEL_PARTS>,
}

// q = 1 − cos θ at a ring's edge, as 2 sin²(θ/2): no cancellation in f32
// for the small angles of a sharp lobe's rings (the Rust computes 1 − cos θ
// in f64).
fn ring_q(theta: f32) -> f32 {
    let h = sin(0.5 * min(theta, PI));
    return 2.0 * h * h;
}

fn kernel_parts(kind: u32, alpha: f32, x_min: f32, count: u32) -> Parts {
    var parts: Parts;
    var sigma = BROAD_SIGMA;
    if (kind == KERNEL_GGX) {
        sigma = min(alpha, BROAD_SIGMA);
    } else if (kind == KERNEL_CHARLIE) {
        sigma = min(2.0 * alpha, 0.5 * BROAD_SIGMA);
    }
    let l0 = level_for_sigma(sigma, count);
    if (kind != KERNEL_GGX) {
        parts.count = 1u;
        parts.level[0] = l0;
        parts.cut[0] = x_min;
        parts.ramps[0] = WHOLE;
        return parts;
    }
    // Level l reads out to T_l = reach·π/H_l; its share falls to 0 over
    // [T_l/2, T_l], where the next (twice coarser) level's rises to 1.
    let reach = RING_TEXELS_PER_K * P.texels_per_sigma;
    let theta_c = acos(clamp(x_min, -1.0, 1.0));
    let broad_h = BROAD_SIGMA / P.texels_per_sigma;
    var rise = vec2<f32>(0.0, 1.0);
    var n = 0u;
    for (var l = l0; l < count && n < MAX_KERNEL_PARTS; l = l + 1u) {
        let t = reach * PI / f32(levels[l].height);
        let coarsest = l + 1u == count || PI / f32(levels[min(l + 1u, count - 1u)].height) > broad_h;
        let last = coarsest || 0.5 * t >= theta_c || n + 1u == MAX_KERNEL_PARTS;
        var fall = vec2<f32>(0.0, 1.0);
        var cut = x_min;
        var next_rise = rise;
        if (!last) {
            let qa = ring_q(0.5 * t);
            let qb = ring_q(t);
            let k = 1.0 / (qb - qa);
            fall = vec2<f32>(-k, qb * k);
            next_rise = vec2<f32>(k, -qa * k);
            cut = max(x_min, 1.0 - qb);
        }
        parts.level[n] = l;
        parts.cut[n] = cut;
        parts.ramps[n] = vec4<f32>(rise, fall);
        n = n + 1u;
        if (last) {
            break;
        }
        rise = next_rise;
    }
    parts.count = n;
    return parts;
}

// P(d) = ∫ L K(d·ω) dω for a microfacet kernel (Filter::eval_kernel_cut):
// the parts' sums added before the one normalisation, so a constant
// environment comes back exactly.
fn eval_kernel(d: vec3<f32>, kind: u32, alpha: f32, x_min: f32) -> vec3<f32> {
    var p = 0.0;
    if (kind == KERNEL_GGX) {
        p = alpha * alpha;
    } else if (kind == KERNEL_CHARLIE) {
        p = 0.5 / alpha;
    }
    let parts = kernel_parts(kind, alpha, x_min, P.level);
    var acc = vec4<f32>(0.0);
    for (var i = 0u; i < parts.count; i = i + 1u) {
        acc = acc + level_sums(parts.level[i], d, kind, p, parts.cut[i], parts.ramps[i]);
    }
    return normalise(parts.level[0], d, acc);
}

// dir::cube_texel_dir: the centre of texel (i, j) of face f, n×n texels.
fn cube_dir(f: u32, i: u32, j: u32, n: u32) -> vec3<f32> {
    let a = 2.0 * (f32(i) + 0.5) / f32(n) - 1.0;
    let b = 2.0 * (f32(j) + 0.5) / f32(n) - 1.0;
    return normalize(msenv_cube_point(f, a, b));
}

// The centre of texel `idx` of six n×n faces, face after face, rows of
// columns (the layout of a cube level's output): cube_dir of (f, i, j).
fn cube_texel_dir(idx: u32, n: u32) -> vec3<f32> {
    let f = idx / (n * n);
    let j = (idx / n) % n;
    let i = idx % n;
    return cube_dir(f, i, j, n);
}

fn thread_index(gid: vec3<u32>) -> u32 {
    return gid.x + gid.y * P.row_threads;
}

@compute @workgroup_size(64)
fn bake_cube(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = thread_index(gid);
    let n = P.size;
    if (idx >= 6u * n * n) {
        return;
    }
    out[idx] = vec4<f32>(eval_level(P.level, cube_texel_dir(idx, n), P.s, P.x_min), 1.0);
}

// Voxel `idx` of an n³ volume (x fastest): its centre's direction (xyz; +y
// at the centre itself) and radius |p| (w) in the [−1, 1]³ cube, as
// layout::Volume::bake and ibl::IblVolume::bake place voxels.
fn voxel(idx: u32, n: u32) -> vec4<f32> {
    let i = idx % n;
    let j = (idx / n) % n;
    let k = idx / (n * n);
    let c = 2.0 * (vec3<f32>(f32(i), f32(j), f32(k)) + 0.5) / f32(n) - 1.0;
    let r = length(c);
    var d = vec3<f32>(0.0, 1.0, 0.0);
    if (r > 1e-7) {
        d = c / r;
    }
    return vec4<f32>(d, r);
}

// filter::level_for: the coarsest level with π/H ≤ level_sigma(s)/k.
fn level_for(s: f32) -> u32 {
    return level_for_sigma(msenv_level_sigma(s), P.level);
}

@compute @workgroup_size(64)
fn bake_volume(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = thread_index(gid);
    let n = P.size;
    if (idx >= n * n * n) {
        return;
    }
    let v = voxel(idx, n);
    if (v.w > P.reach) {
        out[idx] = vec4<f32>(0.0);
        return;
    }
    let d = v.xyz;
    let s = msenv_radius_shininess(v.w, P.s, P.rho_min, P.radius_kind);
    let x_min = msenv_truncation_cos(s, P.x_min);
    out[idx] = vec4<f32>(eval_level(level_for(s), d, s, x_min), 1.0);
}

// Pyramid::downsample into level P.size from level P.size − 1.
@compute @workgroup_size(64)
fn downsample(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = thread_index(gid);
    let dst = levels[P.size];
    let src = levels[P.size - 1u];
    let n2 = dst.width * dst.height;
    if (idx >= n2) {
        return;
    }
    let x = idx % dst.width;
    let y = idx / dst.width;
    let w = src.width;
    let wa = rowtab[src.rows + 3u * (2u * y) + 2u];
    let wb = rowtab[src.rows + 3u * (2u * y + 1u) + 2u];
    let na = wa / (2.0 * (wa + wb));
    let nb = wb / (2.0 * (wa + wb));
    let i00 = (2u * y) * w + 2u * x;
    let i10 = (2u * y + 1u) * w + 2u * x;
    let c00 = texel(src, i00);
    let c01 = texel(src, i00 + 1u);
    let c10 = texel(src, i10);
    let c11 = texel(src, i10 + 1u);
    let c = na * (c00 + c01) + nb * (c10 + c11);
    tex[dst.rgb + idx] = c.x;
    tex[dst.rgb + n2 + idx] = c.y;
    tex[dst.rgb + 2u * n2 + idx] = c.z;
    var m = msenv_luminance(c00) * wa * weigh_dir(src, 2u * x, 2u * y)
        + msenv_luminance(c01) * wa * weigh_dir(src, 2u * x + 1u, 2u * y)
        + msenv_luminance(c10) * wb * weigh_dir(src, 2u * x, 2u * y + 1u)
        + msenv_luminance(c11) * wb * weigh_dir(src, 2u * x + 1u, 2u * y + 1u);
    var dir = texel_dir(dst, x, y);
    if (dot(m, m) > 0.0) {
        dir = normalize(m);
    }
    tex[dst.cen + idx] = dir.x;
    tex[dst.cen + n2 + idx] = dir.y;
    tex[dst.cen + 2u * n2 + idx] = dir.z;
}

// A microfacet cube level (IblChain::bake at texel centres): the kernel
// P.kernel at α = P.alpha over the cap d·ω ≥ P.x_min, at every texel centre.
@compute @workgroup_size(64)
fn bake_ibl_cube(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = thread_index(gid);
    let n = P.size;
    if (idx >= 6u * n * n) {
        return;
    }
    out[idx] = vec4<f32>(eval_kernel(cube_texel_dir(idx, n), P.kernel, P.alpha, P.x_min), 1.0);
}

// The GGX volume indexed by roughness (IblVolume::bake_field at voxel
// centres, out to Volume::field_reach; sharpened on the CPU after read-back):
// the voxel at p holds P(p/|p|, r(|p|)), α = r², read whole (x_min = 0).
@compute @workgroup_size(64)
fn bake_ibl_volume(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = thread_index(gid);
    let n = P.size;
    if (idx >= n * n * n) {
        return;
    }
    let v = voxel(idx, n);
    if (v.w > P.reach) {
        out[idx] = vec4<f32>(0.0);
        return;
    }
    let rough = msenv_ggx_roughness(v.w, P.r_min, P.rho_min, P.radius_kind);
    out[idx] = vec4<f32>(eval_kernel(v.xyz, KERNEL_GGX, rough * rough, 0.0), 1.0);
}

// The kernel-parts probe (msenv-gpu's tests): thread i reads α = tex[i] and
// writes the parts of kernel P.kernel at α over the cap x ≥ P.x_min as
// 1 + 2·MAX_KERNEL_PARTS vec4s: (count, 0, 0, 0), then per part
// (level, cut, 0, 0) and its ramps.
@compute @workgroup_size(64)
fn probe_parts(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = thread_index(gid);
    if (idx >= P.size) {
        return;
    }
    let parts = kernel_parts(P.kernel, tex[idx], P.x_min, P.level);
    let base = idx * (1u + 2u * MAX_KERNEL_PARTS);
    out[base] = vec4<f32>(f32(parts.count), 0.0, 0.0, 0.0);
    for (var i = 0u; i < MAX_KERNEL_PARTS; i = i + 1u) {
        out[base + 1u + 2u * i] = vec4<f32>(f32(parts.level[i]), parts.cut[i], 0.0, 0.0);
        out[base + 2u + 2u * i] = parts.ramps[i];
    }
}

//! The texture fetches a GPU makes, reproduced on the CPU: seamless bilinear
//! cube filtering (Vulkan's edge and corner rules) and the bicubic lat-long
//! resampling the layouts are filled with. The layouts' own samplers
//! (`CubeChain::sample`, `Volume::sample`) are built on these.

use crate::dir::{self, cube_face_ab, face_frame};
use glam::DVec3;

/// Bicubic (Catmull-Rom) sample of a lat-long image in direction d: wraps in
/// azimuth; across a pole the row beyond is the same row half a turn away.
/// Used to resample the fast path's lat-long maps into the layouts; cubic
/// rather than bilinear because the resampled field is sampled once more by
/// the GPU, and errors would add.
pub fn sample_latlong(im: &crate::image::Image, d: DVec3) -> [f32; 3] {
    let (w, h) = (im.width as i64, im.height as i64);
    let (u, v) = dir::latlong_uv(d);
    let x = u * w as f64 - 0.5;
    let y = v * h as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let cr = |t: f32| {
        // Catmull-Rom weights for taps at −1, 0, 1, 2.
        let t2 = t * t;
        let t3 = t2 * t;
        [
            0.5 * (-t3 + 2.0 * t2 - t),
            0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
            0.5 * (-3.0 * t3 + 4.0 * t2 + t),
            0.5 * (t3 - t2),
        ]
    };
    let (wx, wy) = (cr(fx), cr(fy));
    let texel = |xi: i64, yi: i64| {
        let (mut xi, mut yi) = (xi, yi);
        if yi < 0 {
            yi = -1 - yi;
            xi += w / 2;
        } else if yi >= h {
            yi = 2 * h - 1 - yi;
            xi += w / 2;
        }
        im.data[(yi.clamp(0, h - 1) * w + xi.rem_euclid(w)) as usize]
    };
    let mut out = [0.0f32; 3];
    for (dy, wyv) in wy.iter().enumerate() {
        let mut row = [0.0f32; 3];
        for (dx, wxv) in wx.iter().enumerate() {
            let t = texel(x0 + dx as i64 - 1, y0 + dy as i64 - 1);
            for c in 0..3 {
                row[c] += wxv * t[c];
            }
        }
        for c in 0..3 {
            out[c] += wyv * row[c];
        }
    }
    // Catmull-Rom can undershoot next to a bright source; radiance is ≥ 0.
    out.map(|v| v.max(0.0))
}

/// Texel (i, j) of face f of an n×n cube, where i or j may be one texel past
/// an edge: the texel is then found on the neighbouring face by unfolding the
/// cube about the shared edge, as seamless cube filtering does (Vulkan spec,
/// "Cube Map Edge Handling"). `None` for a corner (both out of range).
#[inline]
fn cube_texel(data: &[[f32; 3]], n: usize, f: usize, i: i64, j: i64) -> Option<[f32; 3]> {
    let inside = |k: i64| k >= 0 && k < n as i64;
    match (inside(i), inside(j)) {
        (true, true) => Some(data[(f * n + j as usize) * n + i as usize]),
        (false, false) => None,
        _ => {
            let a = 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
            let b = 2.0 * (j as f64 + 0.5) / n as f64 - 1.0;
            let (ac, bc) = (a.clamp(-1.0, 1.0), b.clamp(-1.0, 1.0));
            let beyond = (a - ac).abs() + (b - bc).abs();
            let (nrm, t, bt) = face_frame(f);
            // The point `beyond` past the edge, folded onto the neighbour face.
            let q = nrm * (1.0 - beyond) + t * ac + bt * bc;
            let (f2, a2, b2) = cube_face_ab(q);
            let i2 = (((a2 + 1.0) * 0.5 * n as f64) as usize).min(n - 1);
            let j2 = (((b2 + 1.0) * 0.5 * n as f64) as usize).min(n - 1);
            Some(data[(f2 * n + j2) * n + i2])
        }
    }
}

/// Seamless bilinear sample of one cube level (6·n² texels) in direction d.
/// At a face corner the missing fourth texel is the mean of the other three.
pub fn sample_cube_level(data: &[[f32; 3]], n: usize, d: DVec3) -> [f32; 3] {
    let (f, a, b) = cube_face_ab(d);
    let u = (a + 1.0) * 0.5 * n as f64 - 0.5;
    let v = (b + 1.0) * 0.5 * n as f64 - 0.5;
    let (i0, j0) = (u.floor(), v.floor());
    let (fu, fv) = ((u - i0) as f32, (v - j0) as f32);
    let (i0, j0) = (i0 as i64, j0 as i64);
    let mut t = [
        cube_texel(data, n, f, i0, j0),
        cube_texel(data, n, f, i0 + 1, j0),
        cube_texel(data, n, f, i0, j0 + 1),
        cube_texel(data, n, f, i0 + 1, j0 + 1),
    ];
    if let Some(missing) = t.iter().position(Option::is_none) {
        let mut sum = [0.0f32; 3];
        for x in t.iter().flatten() {
            for c in 0..3 {
                sum[c] += x[c] / 3.0;
            }
        }
        t[missing] = Some(sum);
    }
    let [t00, t10, t01, t11] = t.map(Option::unwrap);
    let mut out = [0.0f32; 3];
    for c in 0..3 {
        let top = t00[c] + fu * (t10[c] - t00[c]);
        let bot = t01[c] + fu * (t11[c] - t01[c]);
        out[c] = top + fv * (bot - top);
    }
    out
}

//! The CPU rasteriser: the same triangles, matrix, sample positions and
//! interpolation as the GPU pipeline, so that the CPU path predicts the GPU
//! image. Triangles are clipped against the near plane (clip z ≥ 0, wgpu's
//! depth range), projected, and each sample takes the nearest triangle
//! whose edge functions all cover it. Attributes are interpolated
//! perspective-correctly at the pixel centre, as a GPU does for MSAA
//! without per-sample shading.

use super::material::SurfaceParams;
use super::scene::Scene;
use glam::{DVec3, Vec2, Vec3, Vec4};
use rayon::prelude::*;

/// Vulkan's standard sample positions (within a pixel, y down) for 1 and 4
/// samples (Vulkan spec, "Standard sample locations").
pub fn sample_positions(samples: u32) -> &'static [[f32; 2]] {
    match samples {
        4 => &[[0.375, 0.125], [0.875, 0.375], [0.125, 0.625], [0.625, 0.875]],
        _ => &[[0.5, 0.5]],
    }
}

/// One vertex after the model transform: what the vertex shader outputs.
#[derive(Clone, Copy, Debug)]
struct Vert {
    clip: Vec4,
    pos: Vec3,
    nrm: Vec3,
    uv: Vec2,
}

impl Vert {
    fn lerp(a: &Vert, b: &Vert, t: f32) -> Vert {
        Vert { clip: a.clip.lerp(b.clip, t), pos: a.pos.lerp(b.pos, t), nrm: a.nrm.lerp(b.nrm, t), uv: a.uv.lerp(b.uv, t) }
    }
}

/// A triangle in screen space: pixel x, y (y down), NDC depth, 1/w.
#[derive(Clone, Copy, Debug)]
struct ScreenTri {
    object: u32,
    v: [Vert; 3],
    xy: [Vec2; 3],
    z: [f32; 3],
    inv_w: [f32; 3],
    /// 1 / (twice the signed area).
    inv_area: f32,
}

impl ScreenTri {
    /// Screen-space barycentrics of point p (may be outside the triangle).
    #[inline]
    fn bary(&self, p: Vec2) -> [f32; 3] {
        let e = |a: Vec2, b: Vec2| (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
        let [a, b, c] = self.xy;
        [e(b, c) * self.inv_area, e(c, a) * self.inv_area, e(a, b) * self.inv_area]
    }
}

/// Which triangle covers each sample.
pub struct Coverage {
    pub width: usize,
    pub height: usize,
    pub samples: &'static [[f32; 2]],
    tris: Vec<ScreenTri>,
    /// Per pixel, per sample: index into `tris` or `u32::MAX`.
    ids: Vec<u32>,
}

/// A surface point as the fragment shader sees it.
#[derive(Clone, Copy, Debug)]
pub struct Fragment {
    pub object: u32,
    pub pos: Vec3,
    /// Unit shading normal, turned to face the viewer (two-sided).
    pub n: Vec3,
    /// Unit vector towards the eye.
    pub v: Vec3,
    pub uv: Vec2,
}

fn clip_near(tri: [Vert; 3]) -> Vec<Vert> {
    // Sutherland–Hodgman against z ≥ 0 (and w > 0, implied for z ≥ 0 with
    // our projections' near plane in front of the eye).
    let mut out = Vec::with_capacity(4);
    for i in 0..3 {
        let (a, b) = (&tri[i], &tri[(i + 1) % 3]);
        let (da, db) = (a.clip.z, b.clip.z);
        if da >= 0.0 {
            out.push(*a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            out.push(Vert::lerp(a, b, da / (da - db)));
        }
    }
    out
}

pub fn rasterize(scene: &Scene, samples: u32) -> Coverage {
    let cam = &scene.camera;
    let (w, h) = (cam.width, cam.height);
    let vp = scene.view_proj();
    let mut tris = Vec::new();
    for (oi, o) in scene.objects.iter().enumerate() {
        let m = &o.mesh;
        let verts: Vec<Vert> = (0..m.positions.len())
            .map(|i| Vert {
                clip: vp * m.positions[i].extend(1.0),
                pos: m.positions[i],
                nrm: m.normals.get(i).copied().unwrap_or(Vec3::Y),
                uv: m.uvs.get(i).copied().unwrap_or(Vec2::ZERO),
            })
            .collect();
        for t in &m.indices {
            let tri = t.map(|i| verts[i as usize]);
            if tri.iter().all(|v| v.clip.z >= 0.0) {
                push_screen(&mut tris, oi as u32, tri, w, h);
            } else {
                let poly = clip_near(tri);
                for k in 1..poly.len().saturating_sub(1) {
                    push_screen(&mut tris, oi as u32, [poly[0], poly[k], poly[k + 1]], w, h);
                }
            }
        }
    }
    let positions = sample_positions(samples);
    let ns = positions.len();
    let mut ids = vec![u32::MAX; w * h * ns];
    let mut depth = vec![f32::INFINITY; w * h * ns];
    for (ti, t) in tris.iter().enumerate() {
        let lo = t.xy[0].min(t.xy[1]).min(t.xy[2]);
        let hi = t.xy[0].max(t.xy[1]).max(t.xy[2]);
        let x0 = (lo.x.floor().max(0.0) as usize).min(w);
        let y0 = (lo.y.floor().max(0.0) as usize).min(h);
        let x1 = (hi.x.ceil().max(0.0) as usize).min(w);
        let y1 = (hi.y.ceil().max(0.0) as usize).min(h);
        for py in y0..y1 {
            for px in x0..x1 {
                for (k, sp) in positions.iter().enumerate() {
                    let p = Vec2::new(px as f32 + sp[0], py as f32 + sp[1]);
                    let b = t.bary(p);
                    if b[0] < 0.0 || b[1] < 0.0 || b[2] < 0.0 {
                        continue;
                    }
                    let z = b[0] * t.z[0] + b[1] * t.z[1] + b[2] * t.z[2];
                    if !(0.0..=1.0).contains(&z) {
                        continue;
                    }
                    let idx = (py * w + px) * ns + k;
                    if z < depth[idx] {
                        depth[idx] = z;
                        ids[idx] = ti as u32;
                    }
                }
            }
        }
    }
    Coverage { width: w, height: h, samples: positions, tris, ids }
}

fn push_screen(out: &mut Vec<ScreenTri>, object: u32, v: [Vert; 3], w: usize, h: usize) {
    let inv_w = v.map(|q| 1.0 / q.clip.w);
    let xy: [Vec2; 3] = std::array::from_fn(|i| {
        let ndc = v[i].clip.truncate() * inv_w[i];
        Vec2::new((0.5 * ndc.x + 0.5) * w as f32, (0.5 - 0.5 * ndc.y) * h as f32)
    });
    let z = std::array::from_fn(|i| v[i].clip.z * inv_w[i]);
    let area = (xy[1].x - xy[0].x) * (xy[2].y - xy[0].y) - (xy[1].y - xy[0].y) * (xy[2].x - xy[0].x);
    if area.abs() < 1e-12 || !area.is_finite() {
        return;
    }
    out.push(ScreenTri { object, v, xy, z, inv_w, inv_area: 1.0 / area });
}

impl Coverage {
    /// Triangle ids of pixel (x, y)'s samples.
    pub fn pixel_ids(&self, x: usize, y: usize) -> &[u32] {
        let ns = self.samples.len();
        let i = (y * self.width + x) * ns;
        &self.ids[i..i + ns]
    }

    /// The fragment of triangle `id` at the centre of pixel (x, y).
    pub fn fragment(&self, id: u32, x: usize, y: usize, scene: &Scene) -> Fragment {
        let t = &self.tris[id as usize];
        let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
        let l = t.bary(p);
        // Perspective-correct weights: λᵢ/wᵢ renormalised.
        let q = [l[0] * t.inv_w[0], l[1] * t.inv_w[1], l[2] * t.inv_w[2]];
        let sum = q[0] + q[1] + q[2];
        let b = q.map(|v| v / sum);
        let pos = t.v[0].pos * b[0] + t.v[1].pos * b[1] + t.v[2].pos * b[2];
        let nrm = t.v[0].nrm * b[0] + t.v[1].nrm * b[1] + t.v[2].nrm * b[2];
        let uv = t.v[0].uv * b[0] + t.v[1].uv * b[1] + t.v[2].uv * b[2];
        let cam = &scene.camera;
        let v = if cam.is_orthographic() { -cam.basis().2 } else { (cam.position - pos).normalize_or(Vec3::Z) };
        let mut n = nrm.normalize_or(v);
        if n.dot(v) < 0.0 {
            n = -n;
        }
        Fragment { object: t.object, pos, n, v, uv }
    }
}

/// The G-buffer: per pixel centre, what the fast path shades.
#[derive(Clone, Debug)]
pub struct GBuffer {
    pub width: usize,
    pub height: usize,
    /// World normal (unit, facing the viewer).
    pub n: Vec<[f32; 3]>,
    /// Unit vector towards the eye.
    pub v: Vec<[f32; 3]>,
    pub kd: Vec<[f32; 3]>,
    pub ks: Vec<[f32; 3]>,
    pub s: Vec<f32>,
    /// Perceptual roughness (`SurfaceParams::r`).
    pub r: Vec<f32>,
    /// 1 where an object covers the pixel centre.
    pub mask: Vec<f32>,
    /// Direction of the camera ray through the pixel centre (background).
    pub ray: Vec<[f32; 3]>,
}

impl GBuffer {
    pub fn new(scene: &Scene) -> GBuffer {
        let cov = rasterize(scene, 1);
        let (w, h) = (cov.width, cov.height);
        let mut g = GBuffer {
            width: w,
            height: h,
            n: vec![[0.0; 3]; w * h],
            v: vec![[0.0; 3]; w * h],
            kd: vec![[0.0; 3]; w * h],
            ks: vec![[0.0; 3]; w * h],
            s: vec![0.0; w * h],
            r: vec![0.0; w * h],
            mask: vec![0.0; w * h],
            ray: vec![[0.0; 3]; w * h],
        };
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                g.ray[i] = scene.camera.ray_dir(x as f32 + 0.5, y as f32 + 0.5).to_array();
                let id = cov.pixel_ids(x, y)[0];
                if id == u32::MAX {
                    continue;
                }
                let f = cov.fragment(id, x, y, scene);
                let p = scene.objects[f.object as usize].material.at(f.uv);
                g.n[i] = f.n.to_array();
                g.v[i] = f.v.to_array();
                g.kd[i] = p.kd;
                g.ks[i] = p.ks;
                g.s[i] = p.s as f32;
                g.r[i] = p.r as f32;
                g.mask[i] = 1.0;
            }
        }
        g
    }

    pub fn covered(&self) -> usize {
        self.mask.iter().filter(|&&m| m > 0.5).count()
    }

    /// (N, V, params) of pixel i, in f64.
    pub fn point(&self, i: usize) -> (DVec3, DVec3, SurfaceParams) {
        let d = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        (d(self.n[i]), d(self.v[i]), SurfaceParams { kd: self.kd[i], ks: self.ks[i], s: self.s[i] as f64, r: self.r[i] as f64 })
    }
}

/// Shades every pixel: `shade(fragment, params)` for each distinct triangle
/// covering a sample, `background(ray)` for uncovered samples, averaged
/// over samples (the MSAA resolve).
pub fn resolve(
    scene: &Scene,
    cov: &Coverage,
    shade: &(dyn Fn(&Fragment, &SurfaceParams) -> [f32; 3] + Sync),
    background: &(dyn Fn(DVec3) -> [f32; 3] + Sync),
) -> Vec<[f32; 3]> {
    let (w, h) = (cov.width, cov.height);
    let ns = cov.samples.len() as f32;
    let mut out = vec![[0.0f32; 3]; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            let ids = cov.pixel_ids(x, y);
            let mut acc = [0.0f32; 3];
            let mut done: [u32; 4] = [u32::MAX; 4];
            for (k, &id) in ids.iter().enumerate() {
                if done[..k].contains(&id) {
                    continue;
                }
                done[k] = id;
                let count = ids.iter().filter(|&&j| j == id).count() as f32;
                let c = if id == u32::MAX {
                    let r = scene.camera.ray_dir(x as f32 + 0.5, y as f32 + 0.5);
                    background(DVec3::new(r.x as f64, r.y as f64, r.z as f64))
                } else {
                    let f = cov.fragment(id, x, y, scene);
                    let p = scene.objects[f.object as usize].material.at(f.uv);
                    shade(&f, &p)
                };
                for c2 in 0..3 {
                    acc[c2] += count * c[c2];
                }
            }
            *px = acc.map(|v| v / ns);
        }
    });
    out
}

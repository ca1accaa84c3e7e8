//! Brute-force references per G-buffer pixel, over every environment texel
//! (DESIGN §2), accumulated in f64:
//!
//! ```text
//! diffuse   D = (1/π) Σⱼ Lⱼ ΔΩⱼ max(0, N·ωⱼ)                  (all models: = S(N,1))
//! exact     P = (s+1)/(2π) Σⱼ Lⱼ ΔΩⱼ max(0, R·ωⱼ)^s            (= S(R,s))
//! phong     P = (s+1)/(2π) Σ_{N·ωⱼ>0} Lⱼ ΔΩⱼ max(0, R·ωⱼ)^s    (horizon-clipped)
//! modified  P = (s+2)/(2π) Σⱼ Lⱼ ΔΩⱼ max(0, R·ωⱼ)^s max(0, N·ωⱼ)
//! L_o = kd·D + ks·P
//! ```
//!
//! **What is skipped, and why that is still exact.** Texels are grouped in
//! runs of up to 64 neighbours with a bounding cone. A run is skipped when
//! no texel in it can be above the relevant horizon (its terms are exactly
//! 0), or when the cone bounds every lobe factor `(R·ω)^s` below
//! `ε = 2⁻⁶⁰ ≈ 8.7·10⁻¹⁹`. The skipped terms then total at most
//! `ε·(s+2)/(2π)·Σⱼ Lⱼ ΔΩⱼ`, which `Reference::skipped_bound` reports; it is
//! below f32 resolution of any pixel the lobe's peak texels light, and the
//! test suite checks the sum against the unskipped one.

use super::raster::GBuffer;
use super::scene::{Scene, reflect};
use crate::env::Environment;
use crate::progress::Progress;
use glam::DVec3;
use rayon::prelude::*;

/// Which integral the specular term is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    Exact,
    Phong,
    Modified,
}

impl Model {
    pub fn name(self) -> &'static str {
        match self {
            Model::Exact => "exact",
            Model::Phong => "phong",
            Model::Modified => "modified",
        }
    }
    pub fn from_name(s: &str) -> Option<Model> {
        match s {
            "exact" => Some(Model::Exact),
            "phong" => Some(Model::Phong),
            "modified" => Some(Model::Modified),
            _ => None,
        }
    }
}

/// `2⁻⁶⁰`: lobe factors below this are skipped (see the module notes).
pub const SKIP_EPSILON: f64 = 8.673617379884035e-19;
const RUN: usize = 64;

struct Run {
    axis: DVec3,
    cos_half: f64,
    sin_half: f64,
    start: usize,
    end: usize,
}

impl Run {
    /// Upper bound of `d·ω` over the run's cone: cos(max(0, ∠(d, axis) − half)).
    #[inline]
    fn max_dot(&self, d: DVec3) -> f64 {
        let c = d.dot(self.axis);
        if c >= self.cos_half {
            return 1.0;
        }
        let s = (1.0 - c * c).max(0.0).sqrt();
        c * self.cos_half + s * self.sin_half
    }
}

/// The environment as texel runs, structure of arrays, f64.
pub struct Reference {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// `Lⱼ ΔΩⱼ` per channel.
    r: Vec<f64>,
    g: Vec<f64>,
    b: Vec<f64>,
    runs: Vec<Run>,
    total: f64,
    /// Skip nothing (for the test of the skipping).
    pub no_skip: bool,
}

impl Reference {
    pub fn new(env: &Environment) -> Self {
        let n = env.texel_count();
        let mut me = Reference {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            z: Vec::with_capacity(n),
            r: Vec::with_capacity(n),
            g: Vec::with_capacity(n),
            b: Vec::with_capacity(n),
            runs: vec![],
            total: 0.0,
            no_skip: false,
        };
        // Runs never straddle a row (lat-long) or a face row (cube): both
        // layouts emit texels row by row, so a row's width bounds a run.
        let row = env.width_height().0;
        env.for_each_texel(|w, da, l| {
            me.x.push(w.x);
            me.y.push(w.y);
            me.z.push(w.z);
            me.r.push(l[0] as f64 * da);
            me.g.push(l[1] as f64 * da);
            me.b.push(l[2] as f64 * da);
        });
        me.total = (0..n).map(|j| me.r[j].max(me.g[j]).max(me.b[j])).sum();
        let mut start = 0;
        while start < n {
            let end = (start + RUN).min(n).min((start / row + 1) * row);
            let dir = |j: usize| DVec3::new(me.x[j], me.y[j], me.z[j]);
            let axis = (start..end).map(dir).sum::<DVec3>().normalize_or(dir(start));
            let cos_half = (start..end).map(|j| axis.dot(dir(j))).fold(1.0f64, f64::min);
            // Widen by a hair against rounding in the dot products.
            let half = (cos_half.clamp(-1.0, 1.0).acos() + 1e-9).min(std::f64::consts::PI);
            me.runs.push(Run { axis, cos_half: half.cos(), sin_half: half.sin(), start, end });
            start = end;
        }
        me
    }

    /// Upper bound of what skipping can drop from a specular term at s.
    pub fn skipped_bound(&self, s: f64) -> f64 {
        SKIP_EPSILON * (s + 2.0) / (2.0 * std::f64::consts::PI) * self.total
    }

    /// `D` (the diffuse integral, = S(N,1)) at unit normal n.
    pub fn diffuse(&self, n: DVec3) -> [f64; 3] {
        let mut acc = [0.0f64; 3];
        for run in &self.runs {
            if !self.no_skip && run.max_dot(n) <= 0.0 {
                continue;
            }
            for j in run.start..run.end {
                let c = (n.x * self.x[j] + n.y * self.y[j] + n.z * self.z[j]).max(0.0);
                acc[0] += c * self.r[j];
                acc[1] += c * self.g[j];
                acc[2] += c * self.b[j];
            }
        }
        acc.map(|v| v / std::f64::consts::PI)
    }

    /// The specular integral `P` of `model` at unit normal n, unit
    /// reflection r, shininess s.
    pub fn specular(&self, model: Model, n: DVec3, r: DVec3, s: f64) -> [f64; 3] {
        let mut acc = [0.0f64; 3];
        let ln_eps = SKIP_EPSILON.ln();
        let horizon = model != Model::Exact;
        for run in &self.runs {
            if !self.no_skip {
                let m = run.max_dot(r);
                if m <= 0.0 || s * m.ln() < ln_eps {
                    continue;
                }
                if horizon && run.max_dot(n) <= 0.0 {
                    continue;
                }
            }
            for j in run.start..run.end {
                let cr = r.x * self.x[j] + r.y * self.y[j] + r.z * self.z[j];
                if cr <= 0.0 {
                    continue;
                }
                let mut w = if s == 0.0 { 1.0 } else { (s * cr.ln()).exp() };
                if horizon {
                    let cn = n.x * self.x[j] + n.y * self.y[j] + n.z * self.z[j];
                    if cn <= 0.0 {
                        continue;
                    }
                    if model == Model::Modified {
                        w *= cn;
                    }
                }
                acc[0] += w * self.r[j];
                acc[1] += w * self.g[j];
                acc[2] += w * self.b[j];
            }
        }
        let k = match model {
            Model::Modified => (s + 2.0) / (2.0 * std::f64::consts::PI),
            _ => (s + 1.0) / (2.0 * std::f64::consts::PI),
        };
        acc.map(|v| v * k)
    }

    /// `(D, P)` at one surface point; n, v unit, environment frame.
    pub fn point(&self, model: Model, n: DVec3, v: DVec3, s: f64) -> ([f64; 3], [f64; 3]) {
        let r = reflect(n, v).normalize();
        (self.diffuse(n), self.specular(model, n, r, s))
    }
}

/// Renders the reference image from a G-buffer: `kd·D + ks·P` inside the
/// mask, `background` elsewhere. All cores; `progress` counts rows.
pub fn render_reference(
    scene: &Scene,
    g: &GBuffer,
    reference: &Reference,
    model: Model,
    background: &(dyn Fn(DVec3) -> [f32; 3] + Sync),
    progress: &dyn Progress,
) -> crate::image::Image {
    let rot = scene.env_from_world();
    let mut data = vec![[0.0f32; 3]; g.width * g.height];
    data.par_chunks_mut(g.width).enumerate().for_each(|(y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            let i = y * g.width + x;
            *px = if g.mask[i] > 0.5 {
                let (n, v, p) = g.point(i);
                let (d, sp) = reference.point(model, rot * n, rot * v, p.s);
                std::array::from_fn(|c| (p.kd[c] as f64 * d[c] + p.ks[c] as f64 * sp[c]) as f32)
            } else {
                let r = g.ray[i];
                background(rot * DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64))
            };
        }
        progress.inc(1);
    });
    crate::image::Image { width: g.width, height: g.height, data }
}

//! The exact reference (DESIGN §2): for every source texel j, at its centre
//! direction ωⱼ with its exact solid angle ΔΩⱼ,
//!
//! ```text
//! S(d, s) = (s+1)/(2π) Σⱼ Lⱼ ΔΩⱼ max(0, d·ωⱼ)^s
//! ```
//!
//! accumulated in f64, nothing truncated, no pyramid — and the same sum for
//! any other kernel (`eval_kernel`: GGX, Charlie, Lambert). Rows whose every texel
//! has `d·ω ≤ 0` contribute exactly zero and are skipped; nothing else is.
//!
//! A GGX lobe narrower than the texels (`α < 3h`, `h` the texel pitch) is
//! not resolved by texel centres: `eval_kernel` integrates its near field
//! over the environment's bilinear reconstruction instead (`near_field`),
//! handed over smoothly to the texel sum around it. Phong keeps the texel
//! sum of DESIGN §2: its sharpest default lobe (s = 2048, σ = 0.022 rad)
//! spans 3.6 texels of a 1024×512 panorama.

use crate::dir;
use crate::env::Environment;
use crate::filter::Kernel;
use crate::lobe;
use crate::progress::Progress;
use glam::DVec3;
use rayon::prelude::*;

pub struct ExactReference<'a> {
    env: &'a Environment,
    grid: crate::near_field::Grid,
    inner: Inner<'a>,
}

enum Inner<'a> {
    LatLong { env: &'a crate::image::Image, rows: Vec<(f64, f64, f64)>, cols: Vec<(f64, f64)> },
    Texels(Vec<(DVec3, [f64; 3])>),
}

impl<'a> ExactReference<'a> {
    pub fn new(env: &'a Environment) -> Self {
        let inner = match env {
            Environment::LatLong(im) => {
                let (w, h) = (im.width, im.height);
                let rows = (0..h)
                    .map(|y| {
                        let (s, c) = dir::latlong_row_theta(y, h).sin_cos();
                        (c, s, dir::latlong_texel_solid_angle(y, w, h))
                    })
                    .collect();
                let cols = (0..w).map(|x| dir::latlong_col_phi(x, w).sin_cos()).map(|(s, c)| (c, s)).collect();
                Inner::LatLong { env: im, rows, cols }
            }
            Environment::Cube(_) | Environment::Projected(_) => {
                let mut t = Vec::with_capacity(env.texel_count());
                env.for_each_texel(|w, da, l| t.push((w, l.map(|v| v as f64 * da))));
                Inner::Texels(t)
            }
        };
        Self { env, grid: crate::near_field::Grid::of(env), inner }
    }

    /// `S(d, s)`, exactly; `d` need not be unit.
    pub fn eval(&self, d: DVec3, s: f64) -> [f64; 3] {
        let k = lobe::normalization(s);
        self.sum(d, |x| x.powf(s)).map(|v| v * k)
    }

    /// `P(d) = Σⱼ Lⱼ ΔΩⱼ K(d·ωⱼ)` for any kernel (its normalised
    /// `Kernel::kernel`, every texel above the horizon, nothing truncated).
    /// A narrow GGX lobe's near field over the bilinear reconstruction
    /// (module notes), the texels outside it by their centres.
    pub fn eval_kernel(&self, d: DVec3, kernel: &Kernel) -> [f64; 3] {
        match crate::near_field::NearField::for_kernel(kernel, self.grid) {
            None => self.point_sum_kernel(d, kernel),
            Some(near) => {
                let d = d.normalize();
                let far = self.sum(d, |x| (1.0 - near.share(x)) * kernel.kernel(x));
                let inner = near.kernel_sum(d, kernel, |w| self.env.radiance_bilinear(w));
                [0, 1, 2].map(|c| far[c] + inner[c])
            }
        }
    }

    /// `Σⱼ Lⱼ ΔΩⱼ K(d·ωⱼ)` over every texel centre, however narrow the
    /// lobe: what `eval_kernel` does for wide lobes (and, for narrow ones,
    /// what it mends).
    pub fn point_sum_kernel(&self, d: DVec3, kernel: &Kernel) -> [f64; 3] {
        self.sum(d, |x| kernel.kernel(x))
    }

    /// `Σⱼ Lⱼ ΔΩⱼ w(d·ωⱼ)` over the texels with `d·ωⱼ > 0`.
    fn sum(&self, d: DVec3, weight: impl Fn(f64) -> f64) -> [f64; 3] {
        let d = d.normalize();
        let mut acc = [0.0f64; 3];
        match &self.inner {
            Inner::LatLong { env, rows, cols } => {
                let ct = d.y.clamp(-1.0, 1.0);
                let st = (1.0 - ct * ct).max(0.0).sqrt();
                let (cpd, spd) = if st > 0.0 { (-d.z / st, d.x / st) } else { (1.0, 0.0) };
                for (y, &(cr, sr, da)) in rows.iter().enumerate() {
                    let a = ct * cr;
                    let b = st * sr;
                    if a + b <= 0.0 {
                        continue; // every texel of the row has d·ω ≤ 0
                    }
                    let (bc, bs) = (b * cpd, b * spd);
                    let row = &env.data[y * env.width..(y + 1) * env.width];
                    let mut racc = [0.0f64; 3];
                    for (l, &(cp, sp)) in row.iter().zip(cols) {
                        let x = a + bc * cp + bs * sp;
                        if x > 0.0 {
                            let w = weight(x);
                            racc[0] += w * l[0] as f64;
                            racc[1] += w * l[1] as f64;
                            racc[2] += w * l[2] as f64;
                        }
                    }
                    for c in 0..3 {
                        acc[c] += racc[c] * da;
                    }
                }
            }
            Inner::Texels(t) => {
                for (w, l) in t {
                    let x = d.dot(*w);
                    if x > 0.0 {
                        let p = weight(x);
                        for c in 0..3 {
                            acc[c] += p * l[c];
                        }
                    }
                }
            }
        }
        acc
    }

    /// Many queries `(d, s)`, all cores.
    pub fn eval_many(&self, queries: &[(DVec3, f64)], progress: &dyn Progress) -> Vec<[f64; 3]> {
        queries
            .par_iter()
            .map(|&(d, s)| {
                let v = self.eval(d, s);
                progress.inc(1);
                v
            })
            .collect()
    }
}

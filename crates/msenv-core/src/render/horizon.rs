//! The horizon and the cosine of the Phong models, from tables (issue 14,
//! "beyond the paper"): what the prefilterable lobe leaves out, exactly for
//! a uniform environment, applied in the fast path as a factor.
//!
//! The multi-scale map holds `S(R, s) = ∫ L(ω) K_s(R·ω) dω` with the
//! normalised lobe `K_s(x) = (s+1)/(2π) max(0, x)^s` (DESIGN §1). The two
//! reflection models the references integrate (`brute::Model`) differ from
//! it by what depends on the surface:
//!
//! ```text
//! phong     P = ∫_{N·ω>0} L K_s(R·ω) dω                       (the paper's: the horizon clips the lobe)
//! modified  P = (s+2)/(s+1) ∫ L K_s(R·ω) max(0, N·ω) dω      (energy-normalised: the cosine inside)
//! ```
//!
//! For a uniform environment `L ≡ 1` both are functions of `s` and
//! `c = N·R` alone (`N·R = N·V` for a mirror reflection), and `S = 1`:
//!
//! ```text
//! H(s, c) = ∫_{N·ω>0} K_s(R·ω) dω,     M(s, c) = (s+2)/(s+1) ∫ K_s(R·ω) max(0, N·ω) dω
//! ```
//!
//! so the fast path shades `ks·T(s, N·V)·S(R, s)` (T = H or M), exact under
//! a uniform sky and a first-order correction elsewhere — the split sum's
//! idea applied to the Phong lobe. Limits: a lobe wholly above the surface
//! (`c ≥ sin θ` for all its support) has `H = 1` and `M = c` (the cosine's
//! mean over the lobe is `c·(s+1)/(s+2)`, the normalisation cancels it);
//! the free correction `(s+2)/(s+1)·c` (`FastModel` before the table)
//! overshoots that by `1/(s+1)`, 50 % at s = 1. At `s = 0` (a uniform
//! hemisphere about R) `H = 1 − acos(c)/π` (the lune two hemispheres
//! share) and `M = (1 + c)/2`.
//!
//! **Evaluation.** With R as the pole, `x = R·ω`, azimuth φ, and N in the
//! x–z plane, `N·ω = a + b cos φ`, `a = c·x`, `b = √(1−c²)·√(1−x²)`. The
//! azimuthal integrals are closed forms:
//!
//! ```text
//! I₀ = ∫ [a + b cos φ > 0] dφ = 2 acos(−a/b)           (2π when a ≥ b)
//! I₁ = ∫ max(0, a + b cos φ) dφ = 2(a acos(−a/b) + √(b² − a²))   (2πa when a ≥ b)
//! ```
//!
//! and with `u = x^{s+1}` (`du = (s+1) x^s dx`) the lobe's weight becomes
//! uniform: `H = ∫₀¹ I₀/2π du`, `M = (s+2)/(s+1) ∫₀¹ I₁/2π du`. The
//! integrand has one kink, where the lobe's ring touches the horizon
//! (`a = b`, `x = √(1−c²)`); Gauss–Legendre on each side, with the square-root
//! behaviour at the kink removed by `u = u_k(1 − t²)`.
//!
//! **The table** ([`HorizonTable`]): `[H, M, 0]` on an end-point grid,
//! column i at `c = i/(n−1)`, row j at `q = j/(n−1)` with `q = 1/√(s+1)`
//! (q = 1 is s = 0; q = 0 the mirror limit H = 1, M = c), read bilinearly
//! ([`HorizonTable::sample`]; render.wgsl's `horizon`). Its error against
//! the integrals: the test `table_matches_the_integrals`.

use crate::microfacet::quad::gauss_legendre_01;
use std::f64::consts::PI;
use std::sync::OnceLock;

/// `[I₀, I₁, J₀, J₁]` of the module notes: the azimuthal integrals of the
/// horizon's indicator and of the clipped cosine, and of each times cos φ
/// (for the lobe's centroid).
fn azimuthal(a: f64, b: f64) -> [f64; 4] {
    if a >= b {
        return [2.0 * PI, 2.0 * PI * a, 0.0, PI * b];
    }
    if a <= -b {
        return [0.0; 4];
    }
    let t = (-a / b).clamp(-1.0, 1.0).acos();
    let (st, ct) = t.sin_cos();
    [2.0 * t, 2.0 * (a * t + b * st), 2.0 * st, 2.0 * a * st + b * (t + st * ct)]
}

/// Nodes per side of the kink (tested against four times as many).
const NODES: usize = 48;

fn rule() -> &'static (Vec<f64>, Vec<f64>) {
    static R: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    R.get_or_init(|| gauss_legendre_01(NODES))
}

/// What the table holds at one `(s, c)`: the factors and the bends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Horizon {
    /// The lobe's share above the surface (phong).
    pub h: f64,
    /// The cosine-weighted lobe's integral (modified).
    pub m: f64,
    /// The angle from R towards N of the clipped lobe's centroid (phong).
    pub bend_h: f64,
    /// The angle from R towards N of the cosine-weighted lobe's centroid (modified).
    pub bend_m: f64,
    /// The shininess of the Phong lobe with the clipped lobe's spread (its
    /// mean cosine to its centroid: a Phong lobe's is `(s+1)/(s+2)`).
    pub s_h: f64,
    /// The same for the cosine-weighted lobe.
    pub s_m: f64,
}

/// The shininess whose lobe has mean cosine `mu` to its axis:
/// `(s+1)/(s+2) = μ` ⇔ `s = (2μ − 1)/(1 − μ)` (0 below μ = ½, the
/// hemisphere's).
pub fn shininess_of_mean_cos(mu: f64) -> f64 {
    if mu.is_nan() || mu <= 0.5 {
        return 0.0;
    }
    if mu >= 1.0 {
        return f64::INFINITY;
    }
    (2.0 * mu - 1.0) / (1.0 - mu)
}

/// [`Horizon`] at `(s, c)` by quadrature (module notes); `s ≥ 0` (∞: the
/// mirror limit), `c = N·R` clamped to [0, 1].
pub fn horizon_integrals(s: f64, c: f64) -> Horizon {
    horizon_integrals_with(s, c, rule())
}

fn horizon_integrals_with(s: f64, c: f64, (xs, ws): &(Vec<f64>, Vec<f64>)) -> Horizon {
    let c = c.clamp(0.0, 1.0);
    if s == f64::INFINITY {
        // The mirror limit: a delta at R, above the surface unless R lies
        // on it; nothing bends or spreads.
        return Horizon { h: if c > 0.0 { 1.0 } else { 0.5 }, m: c, bend_h: 0.0, bend_m: 0.0, s_h: f64::INFINITY, s_m: f64::INFINITY };
    }
    let s = if s.is_finite() { s.max(0.0) } else { 0.0 };
    let sc = (1.0 - c * c).max(0.0).sqrt();
    // [H, M, m_z(H), m_⊥(H), m_z(M), m_⊥(M)] integrands at u.
    let at_u = |u: f64| {
        let x = u.powf(1.0 / (s + 1.0));
        let sx = (1.0 - x * x).max(0.0).sqrt();
        let [i0, i1, j0, j1] = azimuthal(c * x, sc * sx);
        [i0, i1, x * i0, sx * j0, x * i1, sx * j1]
    };
    // The kink in u, where the lobe's ring x = √(1−c²) touches the horizon.
    let uk = sc.powf(s + 1.0);
    let mut acc = [0.0f64; 6];
    for (&t, &w) in xs.iter().zip(ws) {
        // [0, u_k]: u = u_k(1 − t²), du = 2 u_k t dt.
        let f = at_u(uk * (1.0 - t * t));
        // [u_k, 1]: the ring is wholly above the surface — smooth in u,
        // plain Gauss–Legendre.
        let g = at_u(uk + (1.0 - uk) * t);
        for k in 0..6 {
            acc[k] += w * (2.0 * uk * t * f[k] + (1.0 - uk) * g[k]);
        }
    }
    let mean_cos = |w: f64, mz: f64, mp: f64| if w > 0.0 { mz.hypot(mp) / w } else { 0.5 };
    Horizon {
        h: acc[0] / (2.0 * PI),
        m: (s + 2.0) / (s + 1.0) * acc[1] / (2.0 * PI),
        bend_h: acc[3].atan2(acc[2]),
        bend_m: acc[5].atan2(acc[4]),
        s_h: shininess_of_mean_cos(mean_cos(acc[0], acc[2], acc[3])),
        s_m: shininess_of_mean_cos(mean_cos(acc[1], acc[4], acc[5])),
    }
}

/// R turned towards N by `angle` (in the plane of the two): the direction
/// the fast path reads a Phong model's lobe at (`FastModel::Phong`,
/// `Modified`; render.wgsl's `msenv_bend`). R itself where N ∥ R.
pub fn bend(r: glam::DVec3, n: glam::DVec3, angle: f64) -> glam::DVec3 {
    let t = n - n.dot(r) * r;
    let len = t.length();
    if len < 1e-9 || angle == 0.0 {
        return r;
    }
    let (s, c) = angle.sin_cos();
    c * r + s * (t / len)
}

/// [`Horizon`] on the end-point grid of the module notes, eight channels
/// per point: `[H, M, bend_H, bend_M, q_H, q_M, 0, 0]`, the effective
/// shininess stored as `q = 1/√(s+1)` (the rows' own coordinate, so an
/// unclipped lobe, `s' = s`, interpolates exactly).
#[derive(Clone, Debug, PartialEq)]
pub struct HorizonTable {
    pub size: usize,
    pub data: Vec<[f32; 8]>,
}

/// The table's side (see the test `table_matches_the_integrals` for its error).
pub const HORIZON_SIZE: usize = 256;

/// What the fast path reads for one pixel of a Phong model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LobeFix {
    /// The factor T (H or M).
    pub factor: f64,
    /// The angle from R towards N to read the map at.
    pub bend: f64,
    /// The shininess to read it at.
    pub s: f64,
}

impl HorizonTable {
    /// The grid's coordinates of `(s, c)`: `(c, q = 1/√(s+1))`, each in [0, 1].
    pub fn coords(s: f64, c: f64) -> (f64, f64) {
        (c.clamp(0.0, 1.0), q_of(s))
    }

    /// The table on all cores (of the current rayon pool).
    pub fn new(size: usize) -> Self {
        use rayon::prelude::*;
        let size = size.max(2);
        Self { size, data: (0..size * size).into_par_iter().map(|k| Self::point(k, size)).collect() }
    }

    /// Grid point k: column `c = (k mod n)/(n−1)`, row `q = (k div n)/(n−1)`.
    fn point(k: usize, size: usize) -> [f32; 8] {
        let t = |k: usize| k as f64 / (size - 1) as f64;
        let (c, q) = (t(k % size), t(k / size));
        let h = horizon_integrals(s_of_q(q), c);
        [h.h, h.m, h.bend_h, h.bend_m, q_of(h.s_h), q_of(h.s_m), 0.0, 0.0].map(|v| v as f32)
    }

    /// The table every renderer shares, computed once per process
    /// (`shared::get_or_build`: safe from inside rayon work).
    pub fn standard() -> &'static Self {
        static T: OnceLock<HorizonTable> = OnceLock::new();
        crate::shared::get_or_build(&T, || HorizonTable::new(HORIZON_SIZE), || HorizonTable::new_serial(HORIZON_SIZE))
    }

    /// [`HorizonTable::new`] on the calling thread alone.
    pub fn new_serial(size: usize) -> Self {
        let size = size.max(2);
        Self { size, data: (0..size * size).map(|k| Self::point(k, size)).collect() }
    }

    /// The eight channels at shininess s and `c = N·V`, read bilinearly.
    pub fn sample(&self, s: f64, c: f64) -> [f32; 8] {
        let (x, y) = Self::coords(s, c);
        super::split_sum::grid_bilinear(&self.data, self.size, x, y)
    }

    /// What the fast path reads for the phong (`modified = false`) or the
    /// modified model.
    pub fn fix(&self, s: f64, c: f64, modified: bool) -> LobeFix {
        let v = self.sample(s, c);
        let k = modified as usize;
        LobeFix { factor: v[k] as f64, bend: v[2 + k] as f64, s: s_of_q(v[4 + k] as f64) }
    }
}

/// `q = 1/√(s+1)`: the table's row coordinate (0 at s = ∞).
pub fn q_of(s: f64) -> f64 {
    1.0 / (s.max(0.0) + 1.0).sqrt()
}

/// The inverse of [`q_of`]: `s = 1/q² − 1` (∞ at q = 0).
pub fn s_of_q(q: f64) -> f64 {
    if q <= 0.0 { f64::INFINITY } else { (1.0 / (q * q) - 1.0).max(0.0) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed forms at s = 0 and the lobe wholly above the surface.
    #[test]
    fn integrals_hit_the_closed_forms() {
        for c in [0.0, 0.3, 0.7, 1.0] {
            let Horizon { h, m, .. } = horizon_integrals(0.0, c);
            assert!((h - (1.0 - c.acos() / PI)).abs() < 1e-9, "H(0, {c}) = {h}");
            assert!((m - (1.0 + c) / 2.0).abs() < 1e-9, "M(0, {c}) = {m}");
        }
        // s = 2000, c = 0.5: the lobe (σ ≈ 0.02 rad) is 0.52 rad above the horizon.
        let Horizon { h, m, bend_h, bend_m, s_h, s_m } = horizon_integrals(2000.0, 0.5);
        // An unclipped lobe keeps its spread (to 3e-4: s' from the mean
        // cosine is ill-conditioned as μ → 1, δs'/s' ≈ (s+2)·δμ); the cosine
        // narrows it a little.
        assert!((s_h / 2000.0 - 1.0).abs() < 1e-3 && s_m > s_h && s_m < 2010.0, "{s_h} {s_m}");
        // s = 0 at c = 1: the cosine-weighted hemisphere is the s = 1 lobe.
        let one = horizon_integrals(0.0, 1.0);
        assert!((one.s_m - 1.0).abs() < 1e-6 && one.s_h.abs() < 1e-6, "{one:?}");
        assert!((h - 1.0).abs() < 1e-9 && (m - 0.5).abs() < 1e-6, "{h} {m}");
        // Unclipped, the lobe's centroid is R; the cosine moves it by
        // σ²-order only (the cosine's slope across the lobe).
        assert!(bend_h.abs() < 1e-9 && bend_m > 0.0 && bend_m < 1e-3, "{bend_h} {bend_m}");
        // s = 0 at c = 0 (R on the horizon, N up): the kept quarter sphere's
        // centroid is 45° up; the cosine-weighted one's atan2(π/4·… ) > 45°.
        let z = horizon_integrals(0.0, 0.0);
        assert!((z.bend_h - PI / 4.0).abs() < 1e-6 && z.bend_m > z.bend_h, "{z:?}");
        // At c = 0 (grazing) half of any lobe is below the surface.
        for s in [1.0, 10.0, 500.0] {
            assert!((horizon_integrals(s, 0.0).h - 0.5).abs() < 1e-9);
        }
    }

    /// The pool the shared table is built on cannot deadlock the shading
    /// that asks for it first: every row of a parallel loop asks at once.
    #[test]
    fn standard_table_from_inside_a_parallel_loop() {
        use rayon::prelude::*;
        let v: Vec<f32> = (0..64).into_par_iter().map(|i| HorizonTable::standard().sample(i as f64, 0.5)[0]).collect();
        assert!(v.iter().all(|h| *h > 0.0 && *h <= 1.0));
        assert_eq!(HorizonTable::new_serial(8), HorizonTable::new(8));
        assert_eq!(horizon_integrals(f64::INFINITY, 0.3).m, 0.3);
    }

    /// Independent check: a direct sum over a fine (θ, φ) grid about R.
    #[test]
    fn integrals_match_a_direct_sum() {
        for &(s, c) in &[(1.0, 0.2), (8.0, 0.1), (40.0, 0.05), (3.0, 0.6)] {
            let (nt, np) = (4000, 720);
            let (mut h, mut m) = (0.0, 0.0);
            let (mut mh, mut mm) = ([0.0f64; 2], [0.0f64; 2]);
            let sc = (1.0f64 - c * c).sqrt();
            for i in 0..nt {
                let th = (i as f64 + 0.5) / nt as f64 * 0.5 * PI;
                let (st, ct) = th.sin_cos();
                let k = (s + 1.0) / (2.0 * PI) * ct.powf(s) * st * (0.5 * PI / nt as f64) * (2.0 * PI / np as f64);
                for j in 0..np {
                    let ph = (j as f64 + 0.5) / np as f64 * 2.0 * PI;
                    let n_w = c * ct + sc * st * ph.cos();
                    if n_w > 0.0 {
                        h += k;
                        m += k * n_w;
                        // The centroid's components along R and towards N.
                        let (z, perp) = (ct, st * ph.cos());
                        mh[0] += k * z;
                        mh[1] += k * perp;
                        mm[0] += k * n_w * z;
                        mm[1] += k * n_w * perp;
                    }
                }
            }
            m *= (s + 2.0) / (s + 1.0);
            let q = horizon_integrals(s, c);
            assert!((h - q.h).abs() < 2e-4 && (m - q.m).abs() < 2e-4, "s={s} c={c}: sum ({h}, {m}) quadrature {q:?}");
            let (bh, bm) = (mh[1].atan2(mh[0]), mm[1].atan2(mm[0]));
            assert!((bh - q.bend_h).abs() < 1e-3 && (bm - q.bend_m).abs() < 1e-3, "s={s} c={c}: sum bends ({bh}, {bm}) quadrature {q:?}");
        }
    }

    /// The rule has converged: four times the nodes move H and M by at most
    /// 1.05e-5, the bends by 5.5e-5 rad and the spreads' q by 1.2e-4 (worst
    /// near grazing, c < 0.2, where the `x = u^{1/(s+1)}` end converges
    /// slowly) — 0.3 % of an 8-bit step for the factors, and below the
    /// table's own interpolation error (`table_matches_the_integrals`).
    #[test]
    fn quadrature_has_converged() {
        let fine = gauss_legendre_01(4 * NODES);
        let mut worst = 0.0f64;
        for i in 0..=40 {
            for &s in &[0.0, 0.5, 2.0, 10.0, 100.0, 1000.0, 1e5] {
                let c = i as f64 / 40.0;
                let (a, b) = (horizon_integrals(s, c), horizon_integrals_with(s, c, &fine));
                for (x, y) in [(a.h, b.h), (a.m, b.m), (a.bend_h, b.bend_h), (a.bend_m, b.bend_m), (q_of(a.s_h), q_of(b.s_h)), (q_of(a.s_m), q_of(b.s_m))] {
                    worst = worst.max((x - y).abs());
                }
            }
        }
        assert!(worst < 2e-4, "{worst}");
    }

    /// The table read bilinearly against the integrals at random (s, c):
    /// the interpolation error the fast path carries.
    #[test]
    fn table_matches_the_integrals() {
        let t = HorizonTable::standard();
        let mut rng = crate::rng::SplitMix64(5);
        let n = 4000;
        // Per channel: mean and max |table − integral|, and where the max is.
        let (mut sum, mut worst, mut at) = ([0.0f64; 6], [0.0f64; 6], [(0.0, 0.0); 6]);
        for _ in 0..n {
            let s = rng.log_uniform(0.01, 4096.0);
            let c = rng.next_f64();
            let q = horizon_integrals(s, c);
            let v = t.sample(s, c);
            let want = [q.h, q.m, q.bend_h, q.bend_m, q_of(q.s_h), q_of(q.s_m)];
            for (k, (a, b)) in want.iter().zip(v).enumerate() {
                let e = (a - b as f64).abs();
                sum[k] += e;
                if e > worst[k] {
                    (worst[k], at[k]) = (e, (s, c));
                }
            }
        }
        for (k, name) in ["H", "M", "bend_H (rad)", "bend_M (rad)", "q_H", "q_M"].iter().enumerate() {
            eprintln!("horizon table {HORIZON_SIZE}², {name}: mean |error| {:.2e}, max {:.2e} at (s, N·V) = ({:.1}, {:.3})", sum[k] / n as f64, worst[k], at[k].0, at[k].1);
        }
        let mean = sum.map(|v| v / n as f64);
        assert!(mean[0] < 5e-5 && mean[1] < 5e-5 && worst[0] < 1e-2 && worst[1] < 1e-2, "H, M: mean {mean:?} max {worst:?}");
        assert!(mean[2] < 5e-4 && mean[3] < 5e-4 && worst[2] < 5e-2 && worst[3] < 5e-2, "bends: mean {mean:?} max {worst:?}");
        assert!(mean[4] < 5e-4 && mean[5] < 5e-4 && worst[4] < 5e-2 && worst[5] < 5e-2, "spreads: mean {mean:?} max {worst:?}");
    }
}

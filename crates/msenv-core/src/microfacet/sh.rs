//! Irradiance in 9 real spherical-harmonic coefficients (bands 0–2, RGB),
//! in EXT_lights_image_based's `irradianceCoefficients` convention.
//!
//! **Basis, ordering and signs.** Index `i = l(l+1) + m`: `(0,0)`, `(1,−1)`,
//! `(1,0)`, `(1,1)`, `(2,−2)`, `(2,−1)`, `(2,0)`, `(2,1)`, `(2,2)`; for a unit
//! direction `(x, y, z)`,
//!
//! ```text
//! Y₀ = ½√(1/π)                Y₄ =  ½√(15/π) xy
//! Y₁ = −½√(3/π) y              Y₅ = −½√(15/π) yz
//! Y₂ =  ½√(3/π) z              Y₆ =  ¼√(5/π) (3z² − 1)
//! Y₃ = −½√(3/π) x              Y₇ = −½√(15/π) xz
//!                              Y₈ =  ¼√(15/π) (x² − y²)
//! ```
//!
//! orthonormal over the sphere, with the Condon–Shortley phase `(−1)^m` on
//! odd `m` (the signs of `Y₁, Y₃, Y₅, Y₇`). The extension's text names only
//! "the first 3 SH bands (l=2)", a 9×3 array, and cites Ramamoorthi &
//! Hanrahan 2001; the ordering, signs and axes above are those of its
//! reference loader, Babylon.js (`SphericalHarmonics` / `FromArray` in
//! `Maths/sphericalPolynomial`, read 2026-12), which projects and evaluates
//! with this basis. Ramamoorthi & Hanrahan's paper writes the same functions
//! *without* the phase: its `L₁₋₁, L₁₁, L₂₋₁, L₂₁` are the negatives of these.
//! `(x, y, z)` are the components of the direction in the frame the cube map
//! is looked up in — for msenv, the world frame (+Y up, DESIGN §2), in which
//! msenv's cube faces follow the Vulkan / KTX2 (= OpenGL) face table, as
//! Babylon's cube-to-SH code does. (So the band-2 "zonal" axis is `z`, not
//! msenv's up axis `y`; that is the convention, not a choice.) *Caveat:*
//! Babylon renders right-handed glTF content in a left-handed world through
//! a root transform, and the extension asks for every cube image to be
//! flipped about its vertical axis; if a file's cube is therefore looked up
//! mirrored in `x`, its coefficients are this frame's mirrored in `x`
//! ([`Sh9Irradiance::mirrored_x`]: `E₃, E₄, E₇`, the terms odd in `x`,
//! change sign). Check one round trip through Babylon before promising
//! bit-compatibility; nothing in the extension's text settles it.
//!
//! Babylon's loader multiplies these coefficients by the light's
//! intensity and by 1/π, and its SH shading path then evaluates
//! `Σ h_lm Y_lm(n)` (`preScaleForRendering`): `E(n)/π`, the Lambertian
//! radiance — consistent with the coefficients being irradiance.
//!
//! **What the coefficients are.** The radiance coefficients
//! `L_lm = ∫ L(ω) Y_lm(ω) dω`; the extension stores the *irradiance*
//! coefficients `E_lm = Â_l L_lm` with the clamped-cosine kernel's band
//! constants `Â₀ = π, Â₁ = 2π/3, Â₂ = π/4` (Ramamoorthi & Hanrahan 2001,
//! "An Efficient Representation for Irradiance Environment Maps"), so that `E(n) = Σ E_lm Y_lm(n) ≈ ∫ L(ω) max(0, n·ω) dω`, the
//! irradiance (Babylon's loader scales them by the light's intensity and by
//! 1/π to get Lambertian radiance). `Â_l = 4π/(2l + 1) · a_l`, with
//! `a_l` the Legendre coefficients of `max(0, t)`: `a₀ = ¼, a₁ = ½, a₂ = 5/16`.
//!
//! **Discrete projection.** Over a lat-long image, `L_lm = Σⱼ Lⱼ Y_lm(ωⱼ) ΔΩⱼ`
//! with `ωⱼ` the texel centre and `ΔΩⱼ` its exact solid angle
//! (`dir::latlong_texel_solid_angle`) — the same point set the exact
//! reference sums over (DESIGN §2), so SH9's error against the exact
//! irradiance is the band-2 truncation alone. Accumulated in f64 per row in
//! parallel, rows summed in order: deterministic.

use crate::dir;
use crate::image::{CubeFaces, Image};
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Band of each of the 9 coefficients.
pub const BAND: [usize; 9] = [0, 1, 1, 1, 2, 2, 2, 2, 2];
/// `(l, m)` of each coefficient, in storage order.
pub const LM: [(i32, i32); 9] = [(0, 0), (1, -1), (1, 0), (1, 1), (2, -2), (2, -1), (2, 0), (2, 1), (2, 2)];
/// Ramamoorthi–Hanrahan's clamped-cosine convolution constants per band.
pub const LAMBERT_BAND: [f64; 3] = [PI, 2.0 * PI / 3.0, PI / 4.0];

/// The 9 basis functions at a unit direction, in storage order.
#[inline]
pub fn basis(d: DVec3) -> [f64; 9] {
    // ½√(1/π), ½√(3/π), ½√(15/π), ¼√(5/π), ¼√(15/π)
    let c0 = 0.5 * (1.0 / PI).sqrt();
    let c1 = 0.5 * (3.0 / PI).sqrt();
    let c2 = 0.5 * (15.0 / PI).sqrt();
    let c3 = 0.25 * (5.0 / PI).sqrt();
    let c4 = 0.25 * (15.0 / PI).sqrt();
    let (x, y, z) = (d.x, d.y, d.z);
    [
        c0,
        -c1 * y,
        c1 * z,
        -c1 * x,
        c2 * x * y,
        -c2 * y * z,
        c3 * (3.0 * z * z - 1.0),
        -c2 * x * z,
        c4 * (x * x - y * y),
    ]
}

/// Radiance coefficients `L_lm` (RGB), storage order [`LM`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sh9Radiance(pub [[f64; 3]; 9]);

/// Irradiance coefficients `E_lm = Â_l L_lm` (RGB): EXT_lights_image_based's
/// `irradianceCoefficients`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sh9Irradiance(pub [[f64; 3]; 9]);

fn add_weighted(acc: &mut [[f64; 3]; 9], y: &[f64; 9], c: [f32; 3], w: f64) {
    let c = [c[0] as f64 * w, c[1] as f64 * w, c[2] as f64 * w];
    for i in 0..9 {
        for ch in 0..3 {
            acc[i][ch] += y[i] * c[ch];
        }
    }
}

fn sum_rows(rows: Vec<[[f64; 3]; 9]>) -> [[f64; 3]; 9] {
    let mut total = [[0.0; 3]; 9];
    for r in rows {
        for i in 0..9 {
            for ch in 0..3 {
                total[i][ch] += r[i][ch];
            }
        }
    }
    total
}

impl Sh9Radiance {
    /// Projects a lat-long panorama (DESIGN §2 convention) at texel centres
    /// with exact solid angles.
    /// The projection of any environment: its texels for a lat-long or a
    /// cube, the lat-long resampling of a disk projection.
    pub fn project(env: &crate::env::Environment) -> Self {
        match env {
            crate::env::Environment::LatLong(im) => Self::project_latlong(im),
            crate::env::Environment::Cube(f) => Self::project_cube(f),
            crate::env::Environment::Projected(_) => Self::project_latlong(&env.to_latlong()),
        }
    }

    pub fn project_latlong(img: &Image) -> Self {
        let (w, h) = (img.width, img.height);
        let cols: Vec<(f64, f64)> = (0..w).map(|x| dir::latlong_col_phi(x, w).sin_cos()).collect();
        let rows: Vec<[[f64; 3]; 9]> = (0..h)
            .into_par_iter()
            .map(|y| {
                let (st, ct) = dir::latlong_row_theta(y, h).sin_cos();
                let d_omega = dir::latlong_texel_solid_angle(y, w, h);
                let mut acc = [[0.0; 3]; 9];
                for (x, &(sp, cp)) in cols.iter().enumerate() {
                    // ω = (sin θ sin φ, cos θ, −sin θ cos φ), as dir::latlong_dir.
                    let d = DVec3::new(st * sp, ct, -st * cp);
                    add_weighted(&mut acc, &basis(d), img.get(x, y), d_omega);
                }
                acc
            })
            .collect();
        Self(sum_rows(rows))
    }

    /// Projects six cube faces (Vulkan / KTX2 order and orientation) at
    /// texel centres with exact solid angles (`dir::cube_texel_solid_angle`).
    pub fn project_cube(faces: &CubeFaces) -> Self {
        let n = faces.size;
        let rows: Vec<[[f64; 3]; 9]> = (0..6 * n)
            .into_par_iter()
            .map(|fj| {
                let (f, j) = (fj / n, fj % n);
                let mut acc = [[0.0; 3]; 9];
                for i in 0..n {
                    let d = dir::cube_texel_dir(f, i, j, n);
                    add_weighted(&mut acc, &basis(d), faces.get(f, i, j), dir::cube_texel_solid_angle(i, j, n));
                }
                acc
            })
            .collect();
        Self(sum_rows(rows))
    }

    /// The band-limited radiance `Σ L_lm Y_lm(d)`.
    pub fn eval(&self, d: DVec3) -> [f64; 3] {
        eval(&self.0, d)
    }

    /// `Σ_m L_lm²` per band and channel: invariant under rotations of the
    /// environment (each band is an irreducible representation of SO(3)).
    pub fn band_energy(&self) -> [[f64; 3]; 3] {
        let mut e = [[0.0; 3]; 3];
        for (c, &band) in self.0.iter().zip(&BAND) {
            for (acc, v) in e[band].iter_mut().zip(c) {
                *acc += v * v;
            }
        }
        e
    }

    /// Convolution with the clamped cosine: `E_lm = Â_l L_lm`.
    pub fn irradiance(&self) -> Sh9Irradiance {
        let mut e = self.0;
        for (i, c) in e.iter_mut().enumerate() {
            for v in c.iter_mut() {
                *v *= LAMBERT_BAND[BAND[i]];
            }
        }
        Sh9Irradiance(e)
    }
}

impl Sh9Irradiance {
    /// `E(n) = Σ E_lm Y_lm(n)`, the SH9 irradiance at unit normal `n`
    /// (divide by π for the radiance of a white Lambertian surface).
    pub fn eval(&self, n: DVec3) -> [f64; 3] {
        eval(&self.0, n)
    }

    /// The 9×3 array for EXT_lights_image_based's `irradianceCoefficients`
    /// (rows in [`LM`] order, RGB columns).
    pub fn to_ext_lights_image_based(&self) -> [[f32; 3]; 9] {
        self.0.map(|c| c.map(|v| v as f32))
    }

    pub fn from_ext_lights_image_based(c: &[[f32; 3]; 9]) -> Self {
        Self(c.map(|c| c.map(|v| v as f64)))
    }

    /// The coefficients of the environment mirrored in `x`
    /// (`(x, y, z) → (−x, y, z)`): the three terms odd in `x`
    /// (`Y₃ ∝ x`, `Y₄ ∝ xy`, `Y₇ ∝ xz`) change sign.
    pub fn mirrored_x(&self) -> Self {
        let mut c = self.0;
        for i in [3, 4, 7] {
            c[i] = c[i].map(|v| -v);
        }
        Self(c)
    }
}

fn eval(c: &[[f64; 3]; 9], d: DVec3) -> [f64; 3] {
    let y = basis(d);
    let mut out = [0.0; 3];
    for i in 0..9 {
        for ch in 0..3 {
            out[ch] += c[i][ch] * y[i];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn grey(v: f64) -> [f32; 3] {
        [v as f32; 3]
    }

    #[test]
    fn basis_is_orthonormal() {
        // Gram matrix by the lat-long texel-centre rule at 1024×512 (error
        // O(1/H²) from the row midpoints, ~1e-5).
        let (w, h) = (1024, 512);
        let mut g = [[0.0f64; 9]; 9];
        for y in 0..h {
            let dw = dir::latlong_texel_solid_angle(y, w, h);
            for x in 0..w {
                let b = basis(dir::latlong_texel_dir(x, y, w, h));
                for (row, bi) in g.iter_mut().zip(&b) {
                    for (gij, bj) in row.iter_mut().zip(&b) {
                        *gij += bi * bj * dw;
                    }
                }
            }
        }
        for (i, row) in g.iter().enumerate() {
            for (j, gij) in row.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((gij - want).abs() < 2e-5, "<Y{i},Y{j}> = {gij}");
            }
        }
    }

    #[test]
    fn basis_signs_follow_babylon_and_condon_shortley() {
        let k = 0.5 * (3.0 / PI).sqrt();
        let b = basis(DVec3::X);
        assert!((b[3] + k).abs() < 1e-15 && b[1] == 0.0 && b[2] == 0.0);
        let b = basis(DVec3::Y);
        assert!((b[1] + k).abs() < 1e-15);
        let b = basis(DVec3::Z);
        assert!((b[2] - k).abs() < 1e-15 && (b[6] - 2.0 * 0.25 * (5.0 / PI).sqrt()).abs() < 1e-15);
        let d = DVec3::new(1.0, 1.0, 1.0).normalize();
        let b = basis(d);
        assert!(b[4] > 0.0 && b[5] < 0.0 && b[7] < 0.0 && b[8].abs() < 1e-15);
    }

    #[test]
    fn constant_environment_gives_pi_l() {
        let (w, h) = (256, 128);
        let l = [0.7f32, 1.3, 2.0];
        let sh = Sh9Radiance::project_latlong(&Image::filled(w, h, l)).irradiance();
        let mut rng = SplitMix64(3);
        for _ in 0..200 {
            let n = rng.unit_vector();
            let e = sh.eval(n);
            for ch in 0..3 {
                let want = PI * l[ch] as f64;
                // Bands 1 and 2 of a constant vanish up to the row-midpoint
                // error of the point set (the 3z²−1 and x²−y² rows), ~1e-5.
                assert!((e[ch] / want - 1.0).abs() < 1e-4, "n={n:?}: {} vs {want}", e[ch]);
            }
        }
        // Band 0 is exact: Σ ΔΩ = 4π.
        let e00 = sh.0[0][1];
        assert!((e00 - PI * 1.3f32 as f64 * 4.0 * PI * basis(DVec3::Y)[0]).abs() < 1e-10);
    }

    #[test]
    fn single_texel_matches_its_closed_form_to_the_sh9_truncation() {
        // One texel of radiance L0, solid angle ΔΩ at ω0: by the addition
        // theorem Σ_m Y_lm(ω0) Y_lm(n) = (2l+1)/(4π) P_l(n·ω0), so
        //   E_SH(n) = L0 ΔΩ (¼ + ½ t + 5/16 · (3t² − 1)/2),  t = n·ω0,
        // the l ≤ 2 Legendre truncation of the true L0 ΔΩ max(0, t).
        let (w, h) = (64, 32);
        let mut rng = SplitMix64(9);
        for (tx, ty) in [(0usize, 0usize), (17, 5), (40, 16), (63, 31)] {
            let mut img = Image::new(w, h);
            img.set(tx, ty, grey(5.0));
            let l0_dw = 5.0 * dir::latlong_texel_solid_angle(ty, w, h);
            let w0 = dir::latlong_texel_dir(tx, ty, w, h);
            let rad = Sh9Radiance::project_latlong(&img);
            let sh = rad.irradiance();
            let mut worst_trunc = 0.0f64;
            for _ in 0..100 {
                let n = rng.unit_vector();
                let t = n.dot(w0);
                let closed = l0_dw * (0.25 + 0.5 * t + 5.0 / 16.0 * 0.5 * (3.0 * t * t - 1.0));
                let got = sh.eval(n)[0];
                assert!((got - closed).abs() < 1e-12 * l0_dw.max(1e-3), "texel ({tx},{ty}) n={n:?}: {got} vs {closed}");
                worst_trunc = worst_trunc.max((got - l0_dw * t.max(0.0)).abs() / l0_dw);
            }
            // SH9's truncation error for a point light: the residual
            // 3/32 − |t|/2 + 15t²/32 peaks at 3/32 at t = 0 (the horizon),
            // is 1/16 at t = ±1 and −0.04 at |t| = 8/15.
            assert!(worst_trunc <= 3.0 / 32.0 + 1e-12 && worst_trunc > 0.03, "{worst_trunc}");
            // Band energies of a point: (L0 ΔΩ)² (2l+1)/(4π), wherever it is.
            for (l, be) in rad.band_energy().iter().enumerate() {
                let want = l0_dw * l0_dw * (2 * l + 1) as f64 / (4.0 * PI);
                assert!((be[0] / want - 1.0).abs() < 1e-12, "band {l}");
            }
        }
    }

    #[test]
    fn quadratic_environment_is_reproduced_exactly() {
        // L(ω) = c0 + c·ω + ωᵀMω lies in bands 0–2, so SH9 holds it exactly
        // and E(n) = π c0 + (2π/3) c·n + (π/4)(tr M + nᵀMn) (the moments of
        // the clamped cosine: ∫ ωᵢωⱼ max(0, n·ω) dω = (π/4)(δᵢⱼ + nᵢnⱼ)).
        let c0 = 2.0;
        let c = DVec3::new(0.3, -0.5, 0.2);
        let m = glam::DMat3::from_cols(
            DVec3::new(0.4, 0.1, -0.2),
            DVec3::new(0.1, -0.3, 0.05),
            DVec3::new(-0.2, 0.05, 0.6),
        );
        let l = |d: DVec3| c0 + c.dot(d) + d.dot(m * d);
        let (w, h) = (1024, 512);
        let img = Image::from_fn(w, h, |x, y| grey(l(dir::latlong_texel_dir(x, y, w, h))));
        let sh = Sh9Radiance::project_latlong(&img).irradiance();
        let tr = m.x_axis.x + m.y_axis.y + m.z_axis.z;
        let mut rng = SplitMix64(5);
        for _ in 0..200 {
            let n = rng.unit_vector();
            let want = PI * c0 + 2.0 * PI / 3.0 * c.dot(n) + PI / 4.0 * (tr + n.dot(m * n));
            let got = sh.eval(n)[0];
            // f32 texels (~6e-8) and the row-midpoint rule (~1e-5 relative).
            assert!((got - want).abs() < 1e-4 * want.abs().max(1.0), "n={n:?}: {got} vs {want}");
        }
    }

    #[test]
    fn band_energies_are_rotation_invariant() {
        // A smooth, non-symmetric environment and a rotated copy: same band
        // energies, coefficients different.
        let axis = DVec3::new(0.3, 0.8, -0.5).normalize();
        let f = |d: DVec3| (2.5 * d.dot(axis)).exp() + 0.5 * (d.x * d.y).abs() + 0.2 * d.z;
        let rot = glam::DQuat::from_axis_angle(DVec3::new(1.0, -2.0, 0.5).normalize(), 1.1);
        let (w, h) = (1024, 512);
        let a = Image::from_fn(w, h, |x, y| grey(f(dir::latlong_texel_dir(x, y, w, h))));
        let b = Image::from_fn(w, h, |x, y| grey(f(rot.inverse() * dir::latlong_texel_dir(x, y, w, h))));
        let (sa, sb) = (Sh9Radiance::project_latlong(&a), Sh9Radiance::project_latlong(&b));
        let (ea, eb) = (sa.band_energy(), sb.band_energy());
        for l in 0..3 {
            assert!((ea[l][0] / eb[l][0] - 1.0).abs() < 1e-4, "band {l}: {} vs {}", ea[l][0], eb[l][0]);
        }
        assert!((sa.0[2][0] - sb.0[2][0]).abs() > 1e-2, "the rotation should change the coefficients");
        // And the SH of the rotated environment, evaluated at R n, equals the
        // original's at n (irradiance rotates with the environment).
        let (ia, ib) = (sa.irradiance(), sb.irradiance());
        let mut rng = SplitMix64(8);
        for _ in 0..50 {
            let n = rng.unit_vector();
            let (ga, gb) = (ia.eval(n)[0], ib.eval(rot * n)[0]);
            assert!((ga - gb).abs() < 1e-4 * ga.abs(), "{ga} vs {gb}");
        }
    }

    #[test]
    fn cube_and_latlong_projections_agree() {
        let axis = DVec3::new(-0.2, 0.9, 0.4).normalize();
        let f = |d: DVec3| 1.0 + (3.0 * d.dot(axis)).exp();
        let (w, h) = (1024, 512);
        let ll = Image::from_fn(w, h, |x, y| grey(f(dir::latlong_texel_dir(x, y, w, h))));
        let n = 128;
        let mut cube = CubeFaces::new(n);
        for face in 0..6 {
            for j in 0..n {
                for i in 0..n {
                    cube.data[(face * n + j) * n + i] = grey(f(dir::cube_texel_dir(face, i, j, n)));
                }
            }
        }
        let (a, b) = (Sh9Radiance::project_latlong(&ll), Sh9Radiance::project_cube(&cube));
        let scale = a.0[0][0].abs();
        for i in 0..9 {
            assert!((a.0[i][0] - b.0[i][0]).abs() < 1e-4 * scale, "coefficient {i}: {} vs {}", a.0[i][0], b.0[i][0]);
        }
        // Mirroring the panorama in x (column x ↔ W−1−x, φ → −φ) mirrors
        // the coefficients.
        let flipped = Image::from_fn(w, h, |x, y| ll.get(w - 1 - x, y));
        let (m, want) = (Sh9Radiance::project_latlong(&flipped).irradiance(), a.irradiance().mirrored_x());
        for i in 0..9 {
            assert!((m.0[i][0] - want.0[i][0]).abs() < 1e-9 * scale, "mirrored coefficient {i}");
        }
        let ext = a.irradiance().to_ext_lights_image_based();
        let back = Sh9Irradiance::from_ext_lights_image_based(&ext);
        assert!((back.0[4][0] - a.irradiance().0[4][0]).abs() < 1e-6 * scale);
    }
}

//! Direction conventions: the one place where pixels become directions.
//!
//! **Lat-long** (DESIGN §2): pixel (x, y) of a W×H image, y = 0 at the top,
//! `u = (x+½)/W`, `v = (y+½)/H`, `θ = πv` (from +Y), `φ = 2π(u − ½)`,
//! `ω = (sin θ sin φ, cos θ, −sin θ cos φ)`. The image centre looks towards −Z
//! and its right half is +X.
//!
//! **Cube faces** are ordered and oriented as Vulkan and KTX2 define them
//! (+X, −X, +Y, −Y, +Z, −Z; Vulkan spec, "Cube Map Face Selection"): for a
//! direction with major axis `m`, the face coordinates are
//! `s = (sc/|ma| + 1)/2`, `t = (tc/|ma| + 1)/2`, with row 0 at `t = 0`.

use glam::DVec3;
use std::f64::consts::PI;

/// Direction of lat-long texture coordinate (u, v) in [0,1]².
#[inline]
pub fn latlong_dir(u: f64, v: f64) -> DVec3 {
    let theta = PI * v;
    let phi = 2.0 * PI * (u - 0.5);
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    DVec3::new(st * sp, ct, -st * cp)
}

/// Lat-long texture coordinate (u, v) of a direction (need not be unit).
/// u ∈ (0, 1], v ∈ [0, 1]; the seam (φ = ±π) is at u = 0 ≡ 1.
#[inline]
pub fn latlong_uv(d: DVec3) -> (f64, f64) {
    let d = d.normalize();
    let theta = d.y.clamp(-1.0, 1.0).acos();
    let phi = d.x.atan2(-d.z);
    (phi / (2.0 * PI) + 0.5, theta / PI)
}

/// [`latlong_dir`] in f32 arithmetic, for f32 geometry (the builtin sphere);
/// checked against the f64 one in the tests.
#[inline]
pub fn latlong_dir_f32(u: f32, v: f32) -> glam::Vec3 {
    use std::f32::consts::PI;
    let theta = PI * v;
    let phi = 2.0 * PI * (u - 0.5);
    glam::Vec3::new(theta.sin() * phi.sin(), theta.cos(), -theta.sin() * phi.cos())
}

/// [`latlong_uv`] in f32 arithmetic, for f32 geometry (mesh texture
/// coordinates); `d` unit. Checked against the f64 one in the tests.
#[inline]
pub fn latlong_uv_f32(d: glam::Vec3) -> glam::Vec2 {
    use std::f32::consts::PI;
    glam::Vec2::new(0.5 + d.x.atan2(-d.z) / (2.0 * PI), d.y.clamp(-1.0, 1.0).acos() / PI)
}

/// Centre direction of lat-long texel (x, y) in a W×H image.
#[inline]
pub fn latlong_texel_dir(x: usize, y: usize, w: usize, h: usize) -> DVec3 {
    latlong_dir((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64)
}

/// Polar angle of the centre of row y in an image of height h.
#[inline]
pub fn latlong_row_theta(y: usize, h: usize) -> f64 {
    PI * (y as f64 + 0.5) / h as f64
}

/// Azimuth of the centre of column x in an image of width w.
#[inline]
pub fn latlong_col_phi(x: usize, w: usize) -> f64 {
    2.0 * PI * ((x as f64 + 0.5) / w as f64 - 0.5)
}

/// Exact solid angle of one texel of row y in a W×H lat-long image:
/// `(2π/W)(cos θ₀ − cos θ₁)`, θ₀, θ₁ the row's edges. Sums to 4π exactly.
#[inline]
pub fn latlong_texel_solid_angle(y: usize, w: usize, h: usize) -> f64 {
    let t0 = PI * y as f64 / h as f64;
    let t1 = PI * (y + 1) as f64 / h as f64;
    2.0 * PI / w as f64 * (t0.cos() - t1.cos())
}

/// Cube faces in Vulkan / KTX2 order.
pub const FACE_NAMES: [&str; 6] = ["+X", "-X", "+Y", "-Y", "+Z", "-Z"];

/// The frame of face `f`: point `N + a·T + b·B` (a, b ∈ [-1,1]) is on the face,
/// where a grows with the texture coordinate s (columns) and b with t (rows).
#[inline]
pub fn face_frame(f: usize) -> (DVec3, DVec3, DVec3) {
    // Inverse of the Vulkan face-selection table:
    //  +X: sc=-z tc=-y | -X: sc=+z tc=-y | +Y: sc=+x tc=+z
    //  -Y: sc=+x tc=-z | +Z: sc=+x tc=-y | -Z: sc=-x tc=-y
    match f {
        0 => (DVec3::X, DVec3::NEG_Z, DVec3::NEG_Y),
        1 => (DVec3::NEG_X, DVec3::Z, DVec3::NEG_Y),
        2 => (DVec3::Y, DVec3::X, DVec3::Z),
        3 => (DVec3::NEG_Y, DVec3::X, DVec3::NEG_Z),
        4 => (DVec3::Z, DVec3::X, DVec3::NEG_Y),
        5 => (DVec3::NEG_Z, DVec3::NEG_X, DVec3::NEG_Y),
        _ => panic!("cube face index {f} out of range"),
    }
}

/// Point on face `f`'s plane at face coordinates (a, b) ∈ [-1,1]² (not normalised).
#[inline]
pub fn cube_point(f: usize, a: f64, b: f64) -> DVec3 {
    let (n, t, bt) = face_frame(f);
    n + a * t + b * bt
}

/// Face and face coordinates (a, b) ∈ [-1,1]² of a direction (need not be unit).
/// Ties go to X, then Y, as `|x| >= |y|, |z|` first.
#[inline]
pub fn cube_face_ab(d: DVec3) -> (usize, f64, f64) {
    let (ax, ay, az) = (d.x.abs(), d.y.abs(), d.z.abs());
    let (f, sc, tc, ma) = if ax >= ay && ax >= az {
        if d.x >= 0.0 { (0, -d.z, -d.y, ax) } else { (1, d.z, -d.y, ax) }
    } else if ay >= az {
        if d.y >= 0.0 { (2, d.x, d.z, ay) } else { (3, d.x, -d.z, ay) }
    } else if d.z >= 0.0 {
        (4, d.x, -d.y, az)
    } else {
        (5, -d.x, -d.y, az)
    };
    (f, sc / ma, tc / ma)
}

/// Centre direction (unit) of texel (i, j) (column, row) of face f, n×n texels.
#[inline]
pub fn cube_texel_dir(f: usize, i: usize, j: usize, n: usize) -> DVec3 {
    let a = 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
    let b = 2.0 * (j as f64 + 0.5) / n as f64 - 1.0;
    cube_point(f, a, b).normalize()
}

/// The lat-long texture coordinates (`latlong_uv`) of the texel centres of
/// an n² cube, found by the cube's symmetry with a third of the arc
/// functions: on the four side faces (±X, ±Z) the row is −Y, so v depends
/// on (a, b) alone, the same on all four, and u on a alone
/// (`offset − atan(a)/2π`); −Y's texel (i, j) has +Y's u at row n−1−j
/// and 1 − its v. Resampling a lat-long grid onto a cube calls `uv` once
/// per texel (a chain's source level and every lat-long or kernel map),
/// where a normalised direction and two arc functions per texel were
/// ~10 % of the CPU (perf): the 256² × 8 chains of courtyard filter in
/// 0.112 → 0.097 s (Phong) and 0.126 → 0.106 s (GGX), medians of 10
/// alternated bakes, the same KTX2 bytes. Within 1e-12 of `latlong_uv` of
/// `cube_texel_dir` (tested); u ∈ (0, 1].
pub struct CubeUv {
    n: usize,
    /// Side faces: `atan(a_i)/2π` per column, and v per (column, row).
    side_u: Vec<f64>,
    side_v: Vec<f64>,
    /// +Y: u and v per (column, row).
    top_u: Vec<f64>,
    top_v: Vec<f64>,
}

impl CubeUv {
    pub fn new(n: usize) -> Self {
        let coord = |k: usize| 2.0 * (k as f64 + 0.5) / n as f64 - 1.0;
        let side_u = (0..n).map(|i| coord(i).atan() / (2.0 * PI)).collect();
        let mut side_v = Vec::with_capacity(n * n);
        let mut top_u = Vec::with_capacity(n * n);
        let mut top_v = Vec::with_capacity(n * n);
        for j in 0..n {
            for i in 0..n {
                let (a, b) = (coord(i), coord(j));
                let r = (1.0 + a * a + b * b).sqrt();
                side_v.push((-b / r).clamp(-1.0, 1.0).acos() / PI);
                top_u.push(a.atan2(-b) / (2.0 * PI) + 0.5);
                top_v.push((1.0 / r).clamp(-1.0, 1.0).acos() / PI);
            }
        }
        CubeUv { n, side_u, side_v, top_u, top_v }
    }

    /// `latlong_uv(cube_texel_dir(f, i, j, n))`.
    #[inline]
    pub fn uv(&self, f: usize, i: usize, j: usize) -> (f64, f64) {
        let n = self.n;
        let side = |offset: f64| {
            let u = offset - self.side_u[i];
            (if u > 1.0 { u - 1.0 } else { u }, self.side_v[j * n + i])
        };
        match f {
            0 => side(0.75),
            1 => side(0.25),
            2 => (self.top_u[j * n + i], self.top_v[j * n + i]),
            3 => (self.top_u[(n - 1 - j) * n + i], 1.0 - self.top_v[j * n + i]),
            4 => side(1.0),
            5 => side(0.5),
            _ => panic!("cube face index {f} out of range"),
        }
    }
}

/// Exact solid angle of texel (i, j) of an n×n cube face.
///
/// The area element of the plane at distance 1 is `dA / (1 + a² + b²)^{3/2}`,
/// whose antiderivative is `F(a, b) = atan2(ab, √(a² + b² + 1))`, so a
/// rectangle's solid angle is `F(a₁,b₁) − F(a₀,b₁) − F(a₁,b₀) + F(a₀,b₀)`.
#[inline]
pub fn cube_texel_solid_angle(i: usize, j: usize, n: usize) -> f64 {
    let f = |a: f64, b: f64| (a * b).atan2((a * a + b * b + 1.0).sqrt());
    let a0 = 2.0 * i as f64 / n as f64 - 1.0;
    let a1 = 2.0 * (i + 1) as f64 / n as f64 - 1.0;
    let b0 = 2.0 * j as f64 / n as f64 - 1.0;
    let b1 = 2.0 * (j + 1) as f64 / n as f64 - 1.0;
    f(a1, b1) - f(a0, b1) - f(a1, b0) + f(a0, b0)
}

/// A right-handed orthonormal basis (t, b) around unit `n`, robust everywhere
/// including the poles (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").
#[inline]
pub fn orthonormal_basis(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn latlong_dir_f32_matches_f64() {
        for j in 0..=200 {
            for i in 0..=400 {
                let (u, v) = (i as f32 / 400.0, j as f32 / 200.0);
                let d = latlong_dir(u as f64, v as f64);
                assert!((latlong_dir_f32(u, v).as_dvec3() - d).length() < 1e-6, "({u}, {v})");
            }
        }
    }

    #[test]
    fn latlong_uv_f32_matches_f64() {
        let mut r = crate::rng::SplitMix64(7);
        for _ in 0..20_000 {
            let d = r.unit_vector();
            let (u, v) = latlong_uv(d);
            let uv = latlong_uv_f32(d.as_vec3());
            // u across the seam: 0 ≡ 1.
            let du = (uv.x as f64 - u) - (uv.x as f64 - u).round();
            assert!(du.abs() < 1e-6 && (uv.y as f64 - v).abs() < 1e-6, "{d:?}: {uv:?} vs ({u}, {v})");
        }
    }

    use super::*;

    #[test]
    fn latlong_solid_angles_sum_to_4pi() {
        for (w, h) in [(8, 4), (1024, 512), (1000, 300), (3, 7)] {
            let total: f64 = (0..h).map(|y| latlong_texel_solid_angle(y, w, h) * w as f64).sum();
            assert!((total - 4.0 * PI).abs() < 1e-12, "{w}x{h}: {total}");
        }
    }

    #[test]
    fn cube_solid_angles_sum_to_4pi() {
        for n in [1, 2, 7, 64] {
            let mut total = 0.0;
            for j in 0..n {
                for i in 0..n {
                    total += cube_texel_solid_angle(i, j, n);
                }
            }
            assert!((6.0 * total - 4.0 * PI).abs() < 1e-12, "n={n}: {}", 6.0 * total);
        }
        // One face is 4π/6; a centre texel of a fine face ≈ its projected area.
        let n = 512;
        let c = cube_texel_solid_angle(n / 2, n / 2, n);
        assert!((c / (2.0 / n as f64).powi(2) - 1.0).abs() < 1e-4);
    }

    #[test]
    fn latlong_conventions() {
        // Image centre looks at -Z, right quarter at +X, top row near +Y.
        assert!((latlong_dir(0.5, 0.5) - DVec3::NEG_Z).length() < 1e-12);
        assert!((latlong_dir(0.75, 0.5) - DVec3::X).length() < 1e-12);
        assert!((latlong_dir(0.25, 0.5) - DVec3::NEG_X).length() < 1e-12);
        assert!((latlong_dir(0.0, 0.5) - DVec3::Z).length() < 1e-12);
        assert!((latlong_dir(0.3, 0.0) - DVec3::Y).length() < 1e-12);
        assert!((latlong_dir(0.3, 1.0) - DVec3::NEG_Y).length() < 1e-12);
    }

    #[test]
    fn latlong_round_trip_including_poles_and_seam() {
        let (w, h) = (64, 32);
        for y in 0..h {
            for x in 0..w {
                let d = latlong_texel_dir(x, y, w, h);
                assert!((d.length() - 1.0).abs() < 1e-12);
                let (u, v) = latlong_uv(d);
                let (xu, yv) = (u * w as f64 - 0.5, v * h as f64 - 0.5);
                assert!((yv - y as f64).abs() < 1e-9);
                // Seam: x = w-1 may come back as -1 (u near 0) or w-1.
                let dx = (xu - x as f64).rem_euclid(w as f64);
                assert!(dx < 1e-9 || (w as f64 - dx) < 1e-9, "x={x} y={y} u={u}");
            }
        }
        // The poles themselves map to v = 0 and v = 1 whatever the azimuth.
        assert_eq!(latlong_uv(DVec3::Y).1, 0.0);
        assert_eq!(latlong_uv(DVec3::NEG_Y).1, 1.0);
        // Both sides of the seam (+Z, φ = ±π) land at u ≈ 0 or 1.
        let (u1, _) = latlong_uv(DVec3::new(1e-12, 0.0, 1.0));
        let (u2, _) = latlong_uv(DVec3::new(-1e-12, 0.0, 1.0));
        assert!((u1 - 1.0).abs() < 1e-9 && u2.abs() < 1e-9, "{u1} {u2}");
    }

    #[test]
    fn cube_faces_match_vulkan_table() {
        // Face centres look down their axes.
        let axes = [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z];
        for (f, axis) in axes.iter().enumerate() {
            assert_eq!(cube_point(f, 0.0, 0.0), *axis);
            let (g, a, b) = cube_face_ab(*axis);
            assert_eq!((g, a, b), (f, 0.0, 0.0));
        }
        // Spot checks straight from the Vulkan table: +X face, s grows towards -Z,
        // t grows towards -Y; +Y face, t grows towards +Z.
        assert_eq!(cube_face_ab(DVec3::new(1.0, 0.0, -0.5)), (0, 0.5, 0.0));
        assert_eq!(cube_face_ab(DVec3::new(1.0, -0.5, 0.0)), (0, 0.0, 0.5));
        assert_eq!(cube_face_ab(DVec3::new(0.0, 1.0, 0.5)), (2, 0.0, 0.5));
        assert_eq!(cube_face_ab(DVec3::new(0.5, 0.0, -1.0)), (5, -0.5, 0.0));
        // Frames are right-handed-consistent: T × B points *into* the cube
        // (towards -N) for every face, as a mirror-free unfolding requires.
        for f in 0..6 {
            let (n, t, b) = face_frame(f);
            assert!((t.cross(b) + n).length() < 1e-12, "face {f}");
        }
    }

    #[test]
    fn cube_round_trip_every_texel() {
        let n = 16;
        for f in 0..6 {
            for j in 0..n {
                for i in 0..n {
                    let d = cube_texel_dir(f, i, j, n);
                    let (g, a, b) = cube_face_ab(d);
                    assert_eq!(g, f);
                    let ii = ((a + 1.0) / 2.0 * n as f64).floor() as usize;
                    let jj = ((b + 1.0) / 2.0 * n as f64).floor() as usize;
                    assert_eq!((ii, jj), (i, j));
                }
            }
        }
    }

    #[test]
    fn basis_is_orthonormal_at_pathological_vectors() {
        // Vectors from the Pixar ONB paper's tests: poles and near-poles.
        let vs = [
            DVec3::Z,
            DVec3::NEG_Z,
            DVec3::new(0.0, 1e-9, -1.0).normalize(),
            DVec3::new(1e-17, 0.0, -1.0).normalize(),
            DVec3::new(0.00038527316, 0.00038460016, -0.99999988079).normalize(),
            DVec3::Y,
            DVec3::new(1.0, 1.0, 1.0).normalize(),
        ];
        for n in vs {
            let (t, b) = orthonormal_basis(n);
            assert!((t.length() - 1.0).abs() < 1e-9 && (b.length() - 1.0).abs() < 1e-9);
            assert!(t.dot(b).abs() < 1e-9 && t.dot(n).abs() < 1e-9 && b.dot(n).abs() < 1e-9);
            assert!((t.cross(b) - n).length() < 1e-9, "{n:?}");
        }
    }

    /// `CubeUv` is `latlong_uv` of `cube_texel_dir` on every face, u taken
    /// round the seam (≡ mod 1), faces of every size.
    #[test]
    fn cube_uv_is_latlong_uv_of_the_texel_centres() {
        for n in [1usize, 2, 3, 16, 255] {
            let table = CubeUv::new(n);
            for f in 0..6 {
                for j in 0..n {
                    for i in 0..n {
                        let (u, v) = table.uv(f, i, j);
                        let (u0, v0) = latlong_uv(cube_texel_dir(f, i, j, n));
                        let du = (u - u0).rem_euclid(1.0);
                        assert!(du.min(1.0 - du) < 1e-12 && (v - v0).abs() < 1e-12, "n {n} face {f} ({i}, {j}): ({u}, {v}) vs ({u0}, {v0})");
                        assert!(u > 0.0 && u <= 1.0, "u {u} outside (0, 1]");
                    }
                }
            }
        }
    }
}

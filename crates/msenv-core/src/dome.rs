//! Geodesic domes: icosahedral spheres, subdivided more for sharper lobes
//! (the paper's "multi-scale geodesic domes"), as an evaluation grid.
//!
//! Each of the 20 faces of an icosahedron is split into `f²` flat triangles
//! (class I subdivision: points `A + (i/f)(B−A) + (j/f)(C−A)`); the dome's
//! vertices are those points projected onto the sphere. A direction is
//! located by the face its ray crosses and the flat sub-triangle there, and a
//! value is interpolated with the flat (gnomonic) barycentric weights — the
//! sub-triangles project to spherical triangles with great-circle edges, so
//! the interpolation is continuous across every edge.

use glam::{DMat3, DVec3};

/// The 12 vertices and 20 faces of the unit icosahedron.
fn icosahedron() -> ([DVec3; 12], [[usize; 3]; 20]) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let v = [
        (-1.0, t, 0.0), (1.0, t, 0.0), (-1.0, -t, 0.0), (1.0, -t, 0.0),
        (0.0, -1.0, t), (0.0, 1.0, t), (0.0, -1.0, -t), (0.0, 1.0, -t),
        (t, 0.0, -1.0), (t, 0.0, 1.0), (-t, 0.0, -1.0), (-t, 0.0, 1.0),
    ]
    .map(|(x, y, z)| DVec3::new(x, y, z).normalize());
    let f = [
        [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
        [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
        [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
        [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
    ];
    (v, f)
}

/// A dome of frequency `f` with a value at every vertex.
pub struct Dome {
    pub frequency: usize,
    /// Per face, the inverse of the matrix whose columns are its corners:
    /// `M⁻¹ d` gives the ray's (unnormalised) barycentric coordinates.
    inverse: Vec<DMat3>,
    /// Per face, `(f+1)(f+2)/2` values (shared edge vertices are repeated).
    pub values: Vec<[f32; 3]>,
}

impl Dome {
    /// The frequency whose vertex spacing is at most `spacing` radians (the
    /// icosahedron's edge subtends 1.1071 rad).
    pub fn frequency_for(spacing: f64) -> usize {
        ((1.1071487 / spacing.max(1e-6)).ceil() as usize).max(1)
    }

    fn per_face(f: usize) -> usize {
        (f + 1) * (f + 2) / 2
    }

    /// Evaluates `value(direction)` at every vertex.
    pub fn new(frequency: usize, value: impl Fn(DVec3) -> [f32; 3] + Sync) -> Self {
        use rayon::prelude::*;
        let (v, faces) = icosahedron();
        let f = frequency;
        let corners: Vec<[DVec3; 3]> = faces.iter().map(|t| [v[t[0]], v[t[1]], v[t[2]]]).collect();
        let inverse = corners.iter().map(|c| DMat3::from_cols(c[0], c[1], c[2]).inverse()).collect();
        let n = Self::per_face(f);
        let mut values = vec![[0.0f32; 3]; 20 * n];
        values.par_chunks_mut(n).enumerate().for_each(|(face, out)| {
            let [a, b, c] = corners[face];
            let mut k = 0;
            for j in 0..=f {
                for i in 0..=(f - j) {
                    let p = a + (b - a) * (i as f64 / f as f64) + (c - a) * (j as f64 / f as f64);
                    out[k] = value(p.normalize());
                    k += 1;
                }
            }
        });
        Self { frequency: f, inverse, values }
    }

    /// Vertices evaluated (with repeats along face edges).
    pub fn evaluations(&self) -> usize {
        self.values.len()
    }

    #[inline]
    fn at(&self, face: usize, i: usize, j: usize) -> [f32; 3] {
        let f = self.frequency;
        // Offset of row j: Σ_{r<j} (f + 1 − r) = j(f+1) − j(j−1)/2.
        let row = j * (f + 1) - j * (j.max(1) - 1) / 2;
        self.values[face * Self::per_face(f) + row + i]
    }

    /// Linear interpolation over the flat sub-triangle the ray of `d` crosses.
    pub fn sample(&self, d: DVec3) -> [f32; 3] {
        let f = self.frequency;
        // The face whose barycentrics are all ≥ 0 (ties: the largest minimum).
        let (mut best, mut bary, mut best_min) = (0, DVec3::ZERO, f64::NEG_INFINITY);
        for (k, inv) in self.inverse.iter().enumerate() {
            let b = *inv * d;
            let m = b.min_element();
            if m > best_min {
                (best, bary, best_min) = (k, b, m);
                if m >= 0.0 {
                    break;
                }
            }
        }
        let bary = bary.max(DVec3::ZERO);
        let sum = bary.x + bary.y + bary.z;
        let (u, v) = (bary.y / sum * f as f64, bary.z / sum * f as f64);
        // The flat cell (i0, j0) with i0 + j0 ≤ f − 1: its lower triangle
        // holds every point with u + v ≤ f on the face's last row.
        let mut i0 = (u.floor() as i64).clamp(0, f as i64 - 1) as usize;
        let mut j0 = (v.floor() as i64).clamp(0, f as i64 - 1) as usize;
        while i0 + j0 > f - 1 {
            if i0 >= j0 { i0 -= 1 } else { j0 -= 1 }
        }
        let (fu, fv) = (u - i0 as f64, v - j0 as f64);
        let (p, w) = if fu + fv <= 1.0 {
            ([(i0, j0), (i0 + 1, j0), (i0, j0 + 1)], [1.0 - fu - fv, fu, fv])
        } else {
            ([(i0 + 1, j0 + 1), (i0, j0 + 1), (i0 + 1, j0)], [fu + fv - 1.0, 1.0 - fu, 1.0 - fv])
        };
        let mut out = [0.0f32; 3];
        for (&(i, j), &wt) in p.iter().zip(&w) {
            // The upper triangle's corner (i0+1, j0+1) exists only inside the face.
            let (i, j) = if i + j > f { (i - 1, j) } else { (i, j) };
            let val = self.at(best, i, j);
            for c in 0..3 {
                out[c] += wt as f32 * val[c];
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn dome_reproduces_smooth_fields_and_is_continuous() {
        let field = |d: DVec3| [(1.0 + 0.5 * d.x) as f32, (2.0 + d.y * d.z) as f32, (1.0 + d.z) as f32];
        for f in [1, 2, 7, 40] {
            let dome = Dome::new(f, field);
            assert_eq!(dome.evaluations(), 20 * (f + 1) * (f + 2) / 2);
            let mut rng = SplitMix64(f as u64);
            let tol = 2.0 / (f * f) as f32 + 1e-4;
            for _ in 0..2000 {
                let d = rng.unit_vector();
                let (a, b) = (dome.sample(d), field(d));
                for c in 0..3 {
                    assert!((a[c] - b[c]).abs() <= tol, "f={f} {d:?}: {a:?} vs {b:?}");
                }
            }
            // Vertices are reproduced exactly.
            let (v, _) = icosahedron();
            for p in v {
                let (a, b) = (dome.sample(p), field(p));
                assert!((0..3).all(|c| (a[c] - b[c]).abs() < 1e-5), "f={f} vertex {p:?}");
            }
        }
    }

    #[test]
    fn frequency_matches_spacing() {
        assert_eq!(Dome::frequency_for(1.2), 1);
        assert_eq!(Dome::frequency_for(0.01), 111);
    }
}

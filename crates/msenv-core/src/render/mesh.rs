//! Triangle meshes: the builtin shapes, normals where a mesh has none, and
//! the UVs a shininess texture needs where a mesh has none.

use glam::{Mat3, Mat4, Vec2, Vec3};
use std::f32::consts::PI;

/// An indexed triangle mesh. `normals` and `uvs`, when present, have one
/// entry per position. UV (0, 0) is the top-left corner of a texture image.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub indices: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }

    /// Checks what a renderer relies on: indices in range, finite positions,
    /// attribute arrays of the right length. Returns the problem in words.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        if self.indices.is_empty() {
            return Err("the mesh has no triangles".into());
        }
        if let Some((t, tri)) = self
            .indices
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
        {
            return Err(format!(
                "triangle {t} names vertex {} but there are only {n} vertices",
                tri.iter().max().unwrap()
            ));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(format!(
                "vertex {i} has a non-finite position {:?}",
                self.positions[i]
            ));
        }
        if !self.normals.is_empty() && self.normals.len() != n {
            return Err(format!("{} normals for {n} vertices", self.normals.len()));
        }
        if !self.uvs.is_empty() && self.uvs.len() != n {
            return Err(format!(
                "{} texture coordinates for {n} vertices",
                self.uvs.len()
            ));
        }
        if let Some(i) = self.uvs.iter().position(|p| !p.is_finite()) {
            return Err(format!("vertex {i} has non-finite texture coordinates"));
        }
        Ok(())
    }

    /// Replaces missing or unusable normals (non-finite or zero length) by
    /// area-weighted vertex normals. Returns how many were replaced.
    pub fn repair_normals(&mut self) -> usize {
        let n = self.positions.len();
        let mut smooth = vec![Vec3::ZERO; n];
        for t in &self.indices {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            // |(b−a)×(c−a)| is twice the area: the cross product is the
            // area-weighted face normal.
            let f = (b - a).cross(c - a);
            for &i in t {
                smooth[i as usize] += f;
            }
        }
        let smooth: Vec<Vec3> = smooth
            .into_iter()
            .map(|v| v.try_normalize().unwrap_or(Vec3::Y))
            .collect();
        if self.normals.len() != n {
            self.normals = smooth;
            return n;
        }
        let mut fixed = 0;
        for (nrm, s) in self.normals.iter_mut().zip(&smooth) {
            match nrm.try_normalize() {
                Some(u) => *nrm = u,
                None => {
                    *nrm = *s;
                    fixed += 1;
                }
            }
        }
        fixed
    }

    /// Gives a mesh without texture coordinates spherical ones about its
    /// bounding-box centre: `u = ½ + atan2(x, −z)/2π`, `v = acos(y/r)/π` —
    /// the lat-long convention of DESIGN §2, so a texture wraps the object as
    /// a panorama wraps the world.
    pub fn ensure_uvs(&mut self) {
        if self.uvs.len() == self.positions.len() {
            return;
        }
        let (lo, hi) = self.bounds();
        let c = 0.5 * (lo + hi);
        self.uvs = self
            .positions
            .iter()
            .map(|p| {
                crate::dir::latlong_uv_f32((*p - c).try_normalize().unwrap_or(Vec3::Y))
            })
            .collect();
        // A triangle across the seam (u jumps from ~1 to ~0) would otherwise
        // interpolate across the whole texture: give its low-u corners
        // copies at u + 1 (textures repeat, so u > 1 reads the same texels).
        for t in 0..self.indices.len() {
            let tri = self.indices[t];
            let us = tri.map(|i| self.uvs[i as usize].x);
            if us.iter().cloned().fold(f32::MIN, f32::max)
                - us.iter().cloned().fold(f32::MAX, f32::min)
                <= 0.5
            {
                continue;
            }
            #[allow(clippy::needless_range_loop)] // k also indexes self.indices[t]
            for k in 0..3 {
                let i = tri[k] as usize;
                if self.uvs[i].x < 0.5 {
                    self.positions.push(self.positions[i]);
                    if !self.normals.is_empty() {
                        self.normals.push(self.normals[i]);
                    }
                    self.uvs.push(self.uvs[i] + Vec2::X);
                    self.indices[t][k] = (self.positions.len() - 1) as u32;
                }
            }
        }
    }

    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        )
    }

    /// Applies a model matrix to positions and (inverse-transpose) normals.
    pub fn transform(&mut self, m: Mat4) {
        let nm = Mat3::from_mat4(m).inverse().transpose();
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        for n in &mut self.normals {
            *n = (nm * *n).try_normalize().unwrap_or(Vec3::Y);
        }
    }

    /// Appends another mesh (after `transform`, to merge a glTF's nodes).
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        let had_uv = !self.uvs.is_empty() || self.positions.is_empty();
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        if had_uv && other.uvs.len() == other.positions.len() {
            self.uvs.extend_from_slice(&other.uvs);
        } else {
            self.uvs.clear();
        }
        self.indices
            .extend(other.indices.iter().map(|t| t.map(|i| i + base)));
    }

    /// A UV sphere of radius 1 about the origin, `segments` around and
    /// `rings` from pole to pole; exact normals, lat-long UVs.
    pub fn sphere(segments: usize, rings: usize) -> Mesh {
        let (segments, rings) = (segments.max(3), rings.max(2));
        let mut m = Mesh::default();
        for j in 0..=rings {
            let v = j as f32 / rings as f32;
            for i in 0..=segments {
                let u = i as f32 / segments as f32;
                let d = crate::dir::latlong_dir_f32(u, v);
                m.positions.push(d);
                m.normals.push(d);
                m.uvs.push(Vec2::new(u, v));
            }
        }
        for (j, [a, b, c, d]) in grid_quads(segments, rings) {
            // Counter-clockwise seen from outside: (b−a)×(c−a) points out.
            // The pole rows' degenerate halves are left out.
            if j != 0 {
                m.indices.push([a, b, c]);
            }
            if j + 1 != rings as u32 {
                m.indices.push([b, d, c]);
            }
        }
        m
    }

    /// The square [−1, 1]² in the y = 0 plane, normal +Y, `n`×`n` quads.
    pub fn plane(n: usize) -> Mesh {
        let n = n.max(1);
        let mut m = Mesh::default();
        for j in 0..=n {
            for i in 0..=n {
                let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                m.positions
                    .push(Vec3::new(2.0 * u - 1.0, 0.0, 2.0 * v - 1.0));
                m.normals.push(Vec3::Y);
                m.uvs.push(Vec2::new(u, v));
            }
        }
        for (_, [a, b, c, d]) in grid_quads(n, n) {
            m.indices.push([a, c, b]);
            m.indices.push([b, c, d]);
        }
        m
    }

    /// A torus about +Y: ring radius `major`, tube radius `minor`.
    pub fn torus(major: f32, minor: f32, segments: usize, sides: usize) -> Mesh {
        let (segments, sides) = (segments.max(3), sides.max(3));
        let mut m = Mesh::default();
        for j in 0..=sides {
            let v = j as f32 / sides as f32;
            let psi = 2.0 * PI * v;
            for i in 0..=segments {
                let u = i as f32 / segments as f32;
                let phi = 2.0 * PI * u;
                let ring = Vec3::new(phi.cos(), 0.0, -phi.sin());
                let n = ring * psi.cos() + Vec3::Y * psi.sin();
                m.positions.push(ring * major + n * minor);
                m.normals.push(n);
                m.uvs.push(Vec2::new(u, v));
            }
        }
        for (_, [a, b, c, d]) in grid_quads(segments, sides) {
            m.indices.push([a, b, c]);
            m.indices.push([b, d, c]);
        }
        m
    }

    /// A builtin shape by name, at the tessellation `detail` (1 = default).
    pub fn builtin(name: &str, detail: usize) -> Option<Mesh> {
        let d = detail.max(1);
        Some(match name {
            "sphere" => Mesh::sphere(128 * d, 64 * d),
            "plane" => Mesh::plane(8 * d),
            "torus" => Mesh::torus(0.7, 0.3, 128 * d, 64 * d),
            _ => return None,
        })
    }
}

/// The quads of a `(cols+1)×(rows+1)` vertex grid (row-major): for each,
/// its row and corners `[(j,i), (j,i+1), (j+1,i), (j+1,i+1)]`.
fn grid_quads(cols: usize, rows: usize) -> impl Iterator<Item = (u32, [u32; 4])> {
    let row = cols as u32 + 1;
    (0..rows as u32).flat_map(move |j| {
        (0..cols as u32).map(move |i| (j, [j * row + i, j * row + i + 1, (j + 1) * row + i, (j + 1) * row + i + 1]))
    })
}

/// Model matrix: scale, then rotations about X, Y, Z (degrees, in that
/// order), then translation.
pub fn model_matrix(translate: [f32; 3], rotate_deg: [f32; 3], scale: [f32; 3]) -> Mat4 {
    let r = Mat4::from_rotation_z(rotate_deg[2].to_radians())
        * Mat4::from_rotation_y(rotate_deg[1].to_radians())
        * Mat4::from_rotation_x(rotate_deg[0].to_radians());
    Mat4::from_translation(Vec3::from(translate)) * r * Mat4::from_scale(Vec3::from(scale))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_are_valid_and_closed_where_they_should_be() {
        for name in ["sphere", "plane", "torus"] {
            let m = Mesh::builtin(name, 1).unwrap();
            m.validate().unwrap();
            assert_eq!(m.normals.len(), m.positions.len());
        }
        // The sphere's normals are its positions, and it is outward wound:
        // every face normal points away from the centre.
        let s = Mesh::sphere(16, 8);
        for t in &s.indices {
            let [a, b, c] = t.map(|i| s.positions[i as usize]);
            let f = (b - a).cross(c - a);
            assert!(f.dot(a + b + c) > 0.0);
        }
    }

    #[test]
    fn computed_normals_of_a_sphere_are_radial() {
        let mut s = Mesh::sphere(64, 32);
        s.normals.clear();
        assert_eq!(s.repair_normals(), s.positions.len());
        // Seam vertices are duplicated, so they see only one side: check
        // away from the seam and the poles.
        for (p, n) in s.positions.iter().zip(&s.normals) {
            if p.y.abs() < 0.9 && p.z > -0.9 {
                assert!(n.dot(*p) > 0.995, "{p} {n}");
            }
        }
    }

    #[test]
    fn validation_catches_out_of_range_indices() {
        let mut m = Mesh::plane(1);
        m.indices.push([0, 1, 9]);
        let e = m.validate().unwrap_err();
        assert!(e.contains("vertex 9"), "{e}");
    }
}

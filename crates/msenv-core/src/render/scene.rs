//! A scene as the renderers see it: a camera, objects already in world
//! space, and the environment's orientation. (Parsing lives in msenv-io.)

use super::material::{Brdf, Material};
use super::mesh::Mesh;
use glam::{DMat3, DVec3, Mat4, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    Perspective { fov_y_deg: f32 },
    Orthographic { view_height: f32 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub projection: Projection,
    pub width: usize,
    pub height: usize,
}

impl Camera {
    /// (right, up, forward), orthonormal, right-handed, looking down forward.
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let f = (self.target - self.position).try_normalize().unwrap_or(-Vec3::Z);
        let r = f.cross(self.up).try_normalize().unwrap_or_else(|| f.any_orthonormal_vector());
        (r, r.cross(f), f)
    }

    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height.max(1) as f32
    }

    /// World → clip matrix for wgpu: right-handed view space (camera looks
    /// down −z), NDC depth 0 at `near` and 1 at `far`, NDC y up.
    pub fn view_proj(&self, near: f32, far: f32) -> Mat4 {
        let (r, u, f) = self.basis();
        let e = self.position;
        let view = Mat4::from_cols(
            glam::Vec4::new(r.x, u.x, -f.x, 0.0),
            glam::Vec4::new(r.y, u.y, -f.y, 0.0),
            glam::Vec4::new(r.z, u.z, -f.z, 0.0),
            glam::Vec4::new(-r.dot(e), -u.dot(e), f.dot(e), 1.0),
        );
        let proj = match self.projection {
            Projection::Perspective { fov_y_deg } => {
                // x' = x·c/a, y' = y·c, z' = (far·z + near·far)/(near − far), w' = −z.
                let c = 1.0 / (0.5 * fov_y_deg.to_radians()).tan();
                let k = far / (near - far);
                Mat4::from_cols(
                    glam::Vec4::new(c / self.aspect(), 0.0, 0.0, 0.0),
                    glam::Vec4::new(0.0, c, 0.0, 0.0),
                    glam::Vec4::new(0.0, 0.0, k, -1.0),
                    glam::Vec4::new(0.0, 0.0, k * near, 0.0),
                )
            }
            Projection::Orthographic { view_height } => {
                // x' = x/half_w, y' = y/half_h, z' = (−z − near)/(far − near).
                let (hh, hw) = (0.5 * view_height, 0.5 * view_height * self.aspect());
                let k = 1.0 / (far - near);
                Mat4::from_cols(
                    glam::Vec4::new(1.0 / hw, 0.0, 0.0, 0.0),
                    glam::Vec4::new(0.0, 1.0 / hh, 0.0, 0.0),
                    glam::Vec4::new(0.0, 0.0, -k, 0.0),
                    glam::Vec4::new(0.0, 0.0, -near * k, 1.0),
                )
            }
        };
        proj * view
    }

    /// Unit direction of the ray through pixel coordinates (x, y) (pixel
    /// (i, j) spans [i, i+1]×[j, j+1], y down).
    pub fn ray_dir(&self, x: f32, y: f32) -> Vec3 {
        let (r, u, f) = self.basis();
        match self.projection {
            Projection::Perspective { fov_y_deg } => {
                let t = (0.5 * fov_y_deg.to_radians()).tan();
                let nx = (2.0 * x / self.width as f32 - 1.0) * t * self.aspect();
                let ny = (1.0 - 2.0 * y / self.height as f32) * t;
                (f + r * nx + u * ny).normalize()
            }
            Projection::Orthographic { .. } => f,
        }
    }

    pub fn is_orthographic(&self) -> bool {
        matches!(self.projection, Projection::Orthographic { .. })
    }
}

#[derive(Clone, Debug)]
pub struct Object {
    /// World-space mesh with normals and UVs.
    pub mesh: Mesh,
    pub material: Material,
}

#[derive(Clone, Debug)]
pub struct Scene {
    pub camera: Camera,
    pub objects: Vec<Object>,
    /// Rotation of the environment about +Y, degrees: the world radiance in
    /// direction d is the panorama's in direction `R_y(−angle)·d`.
    pub env_rotation_deg: f64,
    /// Display exposure (multiplies radiance before the sRGB curve).
    pub exposure: f64,
    /// What the materials mean: the Phong model (default) or glTF
    /// metallic-roughness shaded with GGX (`material` module notes).
    pub brdf: Brdf,
}

impl Scene {
    /// World direction → the environment's own frame.
    pub fn env_from_world(&self) -> DMat3 {
        DMat3::from_rotation_y(-self.env_rotation_deg.to_radians())
    }

    /// Near and far planes enclosing every object, shared by both renderers
    /// (so the CPU's depth and coverage are the GPU's).
    pub fn clip_range(&self) -> (f32, f32) {
        let (_, _, f) = self.camera.basis();
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for o in &self.objects {
            for p in &o.mesh.positions {
                let z = (*p - self.camera.position).dot(f);
                lo = lo.min(z);
                hi = hi.max(z);
            }
        }
        if !lo.is_finite() {
            return (0.1, 100.0);
        }
        let span = (hi - lo).max(1e-3);
        let far = hi + 0.01 * span + 1e-3;
        let near = if self.camera.is_orthographic() { lo - 0.01 * span - 1e-3 } else { (lo - 0.01 * span).max(far * 1e-4) };
        (near, far)
    }

    pub fn view_proj(&self) -> Mat4 {
        let (n, f) = self.clip_range();
        self.camera.view_proj(n, f)
    }

    /// The smallest perceptual roughness any object's material takes
    /// (`ShininessSource::min_roughness`); 1 for a scene without objects.
    pub fn min_roughness(&self) -> f64 {
        self.objects.iter().map(|o| o.material.shininess.min_roughness()).fold(1.0, f64::min)
    }

    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(|o| o.mesh.triangle_count()).sum()
    }
}

/// Reflection of the view direction about the normal: `R = 2(N·V)N − V`.
#[inline]
pub fn reflect(n: DVec3, v: DVec3) -> DVec3 {
    2.0 * n.dot(v) * n - v
}

//! The orbit camera.


/// Orbit camera state around the scene camera's target.
#[derive(Clone, Copy, Debug)]
pub(super) struct Orbit {
    pub(super) target: glam::Vec3,
    pub(super) yaw: f32,
    pub(super) pitch: f32,
    pub(super) distance: f32,
}

impl Orbit {
    pub(super) fn from_camera(c: &msenv_core::render::scene::Camera) -> Orbit {
        let o = c.position - c.target;
        let distance = o.length().max(1e-4);
        Orbit { target: c.target, yaw: o.x.atan2(o.z), pitch: (o.y / distance).clamp(-1.0, 1.0).asin(), distance }
    }
    pub(super) fn position(&self) -> glam::Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * glam::Vec3::new(cp * sy, sp, cp * cy)
    }
}


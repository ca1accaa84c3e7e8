//! Fixtures shared by the integration tests.

use msenv_core::dir;
use msenv_core::image::Image;
use msenv_core::DVec3;

/// A smooth sky with a small bright sun: dynamic range as in real captures.
pub fn sky(w: usize, h: usize, sun_power: f64) -> Image {
    let sun = DVec3::new(0.4, 0.6, -0.7).normalize();
    Image::from_fn(w, h, |x, y| {
        let d = dir::latlong_texel_dir(x, y, w, h);
        let base = 0.3 + 0.7 * d.y.max(0.0) + 0.2 * (3.0 * d.x).sin().abs();
        let sunv = if d.dot(sun) > 0.9985 { sun_power } else { 0.0 };
        [(base * 0.8 + sunv) as f32, (base + sunv) as f32, (base * 1.3 + sunv * 0.9) as f32]
    })
}

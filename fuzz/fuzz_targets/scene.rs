//! Scene TOML through `msenv_io::scene::load_scene` (the `render` command's
//! entry), in a scratch directory holding the files a scene may name:
//! `env.hdr` (a tiny lat-long), `m.obj` (one triangle), `tex.png` (2×2
//! 8-bit) and `s.exr` (a 2×1 shininess map), so the resolved paths, the
//! meshes and the textures behind them are exercised too.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fuzz_target!(|data: &[u8]| {
    static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| {
        let d = msenv_fuzz::fresh_dir("scene");
        let env = msenv_core::image::Image::from_fn(4, 2, |x, y| [x as f32, y as f32, 1.0]);
        msenv_io::save::write_hdr(&d.join("env.hdr"), &env).expect("env.hdr");
        msenv_io::save::write_exr(&d.join("s.exr"), &msenv_core::image::Image::filled(2, 1, [50.0; 3])).expect("s.exr");
        msenv_io::save::write_png_rgb8(&d.join("tex.png"), 2, 2, &[0, 64, 128, 255, 0, 0, 0, 255, 0, 0, 0, 255]).expect("tex.png");
        msenv_fuzz::put(&d, "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
        d
    });
    let p = msenv_fuzz::put(dir, "scene.toml", data);
    let _ = msenv_io::scene::load_scene(&p);
});

//! Faults of the GPU path (issue 15): no adapter, and a buffer the device
//! refuses. `--device auto` renders on the CPU after one line saying why;
//! `--device gpu` fails naming the cause; nothing panics and no output file
//! is left behind.

use std::path::Path;
use std::process::{Command, Output};

fn msenv_with(env: &[(&str, &str)], args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_msenv"));
    c.args(args).env("MSENV_NO_PROGRESS", "1");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A small environment and a sphere: quick to bake and render.
fn scene(dir: &Path) -> std::path::PathBuf {
    let (w, h) = (64, 32);
    let im = msenv_core::image::Image::from_fn(w, h, |x, y| {
        let d = msenv_core::dir::latlong_texel_dir(x, y, w, h);
        [(1.0 + d.y) as f32, 0.5, (1.0 - 0.5 * d.x) as f32]
    });
    let env = dir.join("sky.hdr");
    msenv_io::save::write_hdr(&env, &im).unwrap();
    let text = format!(
        "[camera]\nposition = [0, 0.3, 3]\nwidth = 24\nheight = 18\n[environment]\nfile = {:?}\n[[object]]\nmesh = \"sphere\"\n[object.material]\nks = 0.8\nshininess = 50\n",
        env.to_str().unwrap()
    );
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// wgpu held to a backend this build does not have (Metal, on Linux): no
/// adapter at all, as on a machine without GPU drivers.
const NO_ADAPTER: &[(&str, &str)] = &[("WGPU_BACKEND", "metal")];

#[test]
fn no_adapter_falls_back_with_one_line_or_fails_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let s = scene(tmp.path());
    let s = s.to_str().unwrap();
    let out = tmp.path().join("gpu.exr");
    let o = msenv_with(NO_ADAPTER, &["render", s, "--layout", "cube", "--device", "gpu", "-o", out.to_str().unwrap()]);
    assert!(!o.status.success(), "--device gpu without an adapter must fail");
    let e = stderr(&o);
    assert!(e.contains("--device gpu: no GPU adapter") && !e.contains("panicked"), "{e}");
    assert!(!out.exists(), "no output after a failure");
    let out = tmp.path().join("auto.exr");
    let o = msenv_with(NO_ADAPTER, &["render", s, "--layout", "cube", "--device", "auto", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.matches("rendering on the CPU").count(), 1, "one line says why: {e}");
    assert!(out.is_file());
    // The CPU image is the --device cpu image, bit for bit.
    let cpu = tmp.path().join("cpu.exr");
    let o = msenv_with(&[], &["render", s, "--layout", "cube", "--device", "cpu", "-o", cpu.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&cpu).unwrap());
    // The GPU bake insists, by name, and writes nothing.
    let base = tmp.path().join("maps");
    let o = msenv_with(NO_ADAPTER, &["bake", tmp.path().join("sky.hdr").to_str().unwrap(), "--device", "gpu", "--layout", "cube", "--size", "16", "-o", base.to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("--device gpu: no GPU adapter"), "{}", stderr(&o));
    assert!(!base.exists());
}

/// A GPU bake whose buffer the device refuses (a 512³ volume is a 2 GiB
/// storage buffer; GL's llvmpipe allows 128 MiB, lavapipe 2 GiB − 1): the
/// limit is named before anything is allocated or written. Where the
/// device allows it, the bake would run: then this test says so and stops.
#[test]
fn a_buffer_the_device_refuses_is_named_before_allocating() {
    let tmp = tempfile::tempdir().unwrap();
    scene(tmp.path()); // writes sky.hdr
    let out = tmp.path().join("v.ktx2");
    // Ask for the limit first: only a device that cannot hold the buffer is tested.
    let probe = msenv_with(&[], &["bake", tmp.path().join("sky.hdr").to_str().unwrap(), "--device", "gpu", "--layout", "volume", "--volume-size", "512", "-o", out.to_str().unwrap()]);
    let e = stderr(&probe);
    if probe.status.success() {
        eprintln!("SKIPPED: this device holds a 2 GiB storage buffer: {e}");
        return;
    }
    if e.contains("no GPU adapter") {
        assert!(!std::env::var("MSENV_REQUIRE_GPU").is_ok_and(|v| v == "1"), "MSENV_REQUIRE_GPU=1 but: {e}");
        eprintln!("SKIPPED: no GPU adapter");
        return;
    }
    assert!(e.contains("the volume needs a 2048 MiB GPU buffer; this device allows") && !e.contains("panicked"), "{e}");
    assert!(!out.exists());
}

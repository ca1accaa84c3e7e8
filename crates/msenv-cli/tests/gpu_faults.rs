//! Faults of the GPU path (issue 15): no adapter, a device that will not
//! open, and a buffer the device refuses (a device lost mid-work is tested
//! in crates/msenv-gpu/tests/gpu.rs). `--device auto` renders on the CPU
//! after one line saying why; `--device gpu` fails naming the cause;
//! nothing panics and no output file is left behind.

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

/// An adapter that will not open a device (`MSENV_GPU_FAULT=device`: wgpu
/// refuses the request, as a driver does that has run out of contexts or
/// memory): `--device auto` renders on the CPU after one line naming the
/// refusal, bit-identical to `--device cpu`; `--device gpu` fails by name
/// for render, bake and bake-seq, and writes nothing.
#[test]
fn a_device_that_will_not_open_falls_back_with_one_line_or_fails_by_name() {
    const FAULT: &[(&str, &str)] = &[("MSENV_GPU_FAULT", "device")];
    let tmp = tempfile::tempdir().unwrap();
    let s = scene(tmp.path());
    let s = s.to_str().unwrap();
    let sky = tmp.path().join("sky.hdr");
    let out = tmp.path().join("gpu.exr");
    let o = msenv_with(FAULT, &["render", s, "--layout", "volume", "--device", "gpu", "-o", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(!o.status.success(), "--device gpu on a device that will not open must fail");
    if e.contains("no GPU adapter") {
        assert!(!std::env::var("MSENV_REQUIRE_GPU").is_ok_and(|v| v == "1"), "MSENV_REQUIRE_GPU=1 but: {e}");
        eprintln!("SKIPPED: no GPU adapter, so no device to refuse");
        return;
    }
    assert!(e.contains("--device gpu: cannot open the GPU device") && !e.contains("panicked"), "{e}");
    assert!(!e.contains("baked the"), "the device is opened before the map is baked: {e}");
    assert!(!out.exists(), "no output after a failure");
    // A GGX scene (its three maps take seconds to bake): the same, first.
    let ggx = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/gltf_spheres.toml");
    let o = msenv_with(FAULT, &["render", ggx.to_str().unwrap(), "--device", "gpu", "-o", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(!o.status.success() && e.contains("--device gpu: cannot open the GPU device") && !e.contains("panicked"), "{e}");
    assert!(!e.contains("baked the"), "the device is opened before the split sum's maps are baked: {e}");
    assert!(!out.exists(), "no output after a failure");
    let auto = tmp.path().join("auto.exr");
    let o = msenv_with(FAULT, &["render", s, "--layout", "volume", "--device", "auto", "-o", auto.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.matches("cannot open the GPU device").count(), 1, "one line says why: {e}");
    assert_eq!(e.matches("rendering on the CPU").count(), 1, "{e}");
    let cpu = tmp.path().join("cpu.exr");
    let o = msenv_with(&[], &["render", s, "--layout", "volume", "--device", "cpu", "-o", cpu.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&auto).unwrap(), std::fs::read(&cpu).unwrap(), "the fallback is the CPU render");
    let base = tmp.path().join("maps");
    let o = msenv_with(FAULT, &["bake", sky.to_str().unwrap(), "--device", "gpu", "--layout", "cube", "--size", "16", "-o", base.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(!o.status.success() && e.contains("cannot open the GPU device") && !e.contains("panicked"), "{e}");
    assert!(std::fs::read_dir(tmp.path()).unwrap().all(|f| !f.unwrap().file_name().to_string_lossy().starts_with("maps")), "bake wrote nothing");
    let frames = tmp.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    for i in 0..2 {
        std::fs::copy(&sky, frames.join(format!("f{i:03}.hdr"))).unwrap();
    }
    let seq = tmp.path().join("seq");
    let o = msenv_with(FAULT, &["bake-seq", frames.join("f%03d.hdr").to_str().unwrap(), "--device", "gpu", "--layout", "cube", "--size", "16", "-o", seq.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(!o.status.success() && e.contains("cannot open the GPU device") && !e.contains("panicked"), "{e}");
    // Its lock and journal may be there (taken before the device is); no map is.
    let maps: Vec<_> = std::fs::read_dir(&seq).into_iter().flatten().map(|f| f.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".ktx2")).collect();
    assert!(maps.is_empty(), "bake-seq wrote no map: {maps:?}");
}

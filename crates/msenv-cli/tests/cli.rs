//! The `msenv` binary end to end: exit codes, messages, outputs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn msenv(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_msenv")).args(args).env("MSENV_NO_PROGRESS", "1").output().unwrap()
}

fn data(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(p)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bake_probe_info_on_a_small_map() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("m");
    let o = msenv(&[
        "bake", "--quality", "draft", "--cube-size", "32", "--levels", "6", "--volume-size", "16",
        "-o", out.to_str().unwrap(), "--dump", tmp.path().join("dump").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cube = tmp.path().join("m.cube.ktx2");
    let vol = tmp.path().join("m.volume.ktx2");
    assert!(cube.exists() && vol.exists());
    assert!(tmp.path().join("dump/contact_sheet.png").exists());
    assert!(tmp.path().join("dump/cube_level_0_s2048.000.exr").exists());
    // No temporary files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().flatten().filter(|e| e.file_name().to_string_lossy().ends_with(".tmp")).collect();
    assert!(leftovers.is_empty());

    let o = msenv(&["info", cube.to_str().unwrap()]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("KTX2 cube map, 32×32×1, rgba16f, 6 level(s)"), "{text}");
    assert!(text.contains("\"layout\": \"cube\""), "{text}");

    // probe: one query, and a CSV with a header, against the exact reference too.
    let o = msenv(&["probe", vol.to_str().unwrap(), "--dir", "0,1,0", "--shininess", "10"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "dx,dy,dz,s,r,g,b");
    assert_eq!(lines.len(), 2);
    let q = tmp.path().join("q.csv");
    std::fs::write(&q, "dx,dy,dz,s\n0,1,0,10\n1,0,0,100\n# comment\n0,0,-1,1\n").unwrap();
    let o = msenv(&["probe", cube.to_str().unwrap(), "--queries", q.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 4);
    let hdr = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/sunset.hdr");
    let csv = tmp.path().join("exact.csv");
    let o = msenv(&["probe", "--exact", hdr.to_str().unwrap(), "--queries", q.to_str().unwrap(), "--out", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let exact = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(exact.lines().count(), 4);
    // The map and the exact reference agree roughly at s = 10, straight up.
    let get = |t: &str| -> f64 { t.lines().nth(1).unwrap().split(',').nth(5).unwrap().parse().unwrap() };
    let m = get(&String::from_utf8_lossy(&msenv(&["probe", cube.to_str().unwrap(), "--queries", q.to_str().unwrap()]).stdout));
    let e = get(&exact);
    // A 32² draft chain is coarse (s interpolated between levels 3.6× apart):
    // this checks the plumbing and the orientation (looking down differs by
    // several times), not the accuracy, which the core tests and bench do.
    assert!((m / e - 1.0).abs() < 0.1, "map {m} vs exact {e}");
}

#[test]
fn errors_are_clear_and_exit_non_zero() {
    let tmp = tempfile::tempdir().unwrap();
    for (file, needle) in [
        ("bad/truncated.hdr", "truncated.hdr"),
        ("bad/huge_dims.hdr", "more than the limit"),
        ("bad/courtyard_dwab.exr", "DWAB"),
        ("bad/wrong_aspect_1000x300.hdr", "--projection"),
        ("bad/empty.exr", "empty"),
    ] {
        let o = msenv(&["bake", data(file).to_str().unwrap(), "-o", tmp.path().join("x").to_str().unwrap()]);
        assert!(!o.status.success(), "{file} succeeded");
        let e = stderr(&o);
        assert!(e.starts_with("msenv: error:") && e.contains(needle), "{file}: {e}");
        assert!(!e.contains("panicked"), "{file}: {e}");
    }
    // Nothing half-written.
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);
    // Bad arguments.
    let o = msenv(&["probe", "--dir", "0,0", "--shininess", "1", "--exact", "x.hdr"]);
    assert!(!o.status.success());
    let o = msenv(&["bake", "--levels", "20", "--layout", "cube"]);
    assert!(!o.status.success() && stderr(&o).contains("--levels 20"));
    let o = msenv(&["info", data("ktx2/../bad/not_an_image.hdr").to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("not a Radiance HDR"));
}

#[test]
fn never_overwrites_an_input() {
    let tmp = tempfile::tempdir().unwrap();
    let input = tmp.path().join("in.hdr");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/sunset.hdr"), &input).unwrap();
    let before = std::fs::read(&input).unwrap();
    let o = msenv(&["bake", input.to_str().unwrap(), "--layout", "cube", "-o", input.to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("overwrite an input"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&input).unwrap(), before);
}

fn write_scene(dir: &Path, mesh: &str, extra: &str) -> PathBuf {
    let env = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/sunset.hdr");
    let text = format!(
        "[camera]\nposition = [0, 0.3, 3]\nwidth = 48\nheight = 36\n[environment]\nfile = {:?}\n[[object]]\nmesh = {:?}\n{extra}",
        env.to_str().unwrap(),
        mesh
    );
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// A `brdf = "ggx"` scene (glTF metallic-roughness): the split-sum fast
/// path against the split sum with exact parts (the maps' error) and the
/// full GGX integral (the reference's default for such a scene), and the
/// scene file's rules for the two kinds of material.
#[test]
fn ggx_scene_renders_with_the_split_sum() {
    let tmp = tempfile::tempdir().unwrap();
    let ggx = |extra: &str| {
        let p = write_scene(tmp.path(), "sphere", extra);
        let text = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, format!("brdf = \"ggx\"\n{text}")).unwrap();
        p
    };
    let scene = ggx("[object.material]\nbase_color = [0.9, 0.7, 0.4]\nmetallic = 1.0\nroughness = 0.35\n");
    let s = scene.to_str().unwrap();
    let fast = tmp.path().join("fast.exr");
    let gb = tmp.path().join("gb");
    let o = msenv(&["render", s, "-o", fast.to_str().unwrap(), "--device", "cpu", "--samples", "1", "--layout", "cube", "--gbuffer", gb.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("split sum: ggx cube"), "{}", stderr(&o));
    assert!(gb.join("roughness.exr").exists());
    let mean_vs = |model: Option<&str>| {
        let out = tmp.path().join(format!("{}.exr", model.unwrap_or("default")));
        let mut args = vec!["reference", s, "-o", out.to_str().unwrap()];
        if let Some(m) = model {
            args.extend(["--model", m]);
        }
        let o = msenv(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains(&format!("{} reference", model.unwrap_or("ggx"))), "{}", stderr(&o));
        let o = msenv(&["compare", fast.to_str().unwrap(), out.to_str().unwrap(), "--gbuffer", gb.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        // By roughness and N·V: the one roughness lands in band 0.2–0.4.
        let by_r = v["bands"]["by_roughness"].as_array().unwrap();
        assert_eq!(by_r.len(), 5);
        assert_eq!(by_r[1]["pixels"], v["pixels"], "{v}");
        v["mean_8bit"].as_array().unwrap().iter().map(|m| m.as_f64().unwrap()).fold(0.0, f64::max)
    };
    let (maps, truth) = (mean_vs(Some("split-sum")), mean_vs(None));
    eprintln!("ggx scene, 256² chain: fast vs split-sum reference {maps:.3}, vs full GGX {truth:.3} (worst channel mean 8-bit)");
    // r = 0.35 falls between the chain's levels 2 and 3 (lod 2.45), where
    // the chain blends two lobes (measured 0.58); the volume meets 0.25
    // (msenv-core's tests/split_sum.rs: 0.03).
    assert!(maps <= 1.0, "{maps}");
    assert!(truth > maps, "the split sum's own error is the larger: {truth} vs {maps}");
    // A sequence: the split-sum maps baked live per frame; bake-seq's
    // Phong maps are refused by name.
    let env = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/sunset.hdr");
    let seq = tmp.path().join("seq/%04d.exr");
    let o = msenv(&["synth-seq", env.to_str().unwrap(), "--size", "128x64", "--frames", "2", "-o", seq.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let outs = tmp.path().join("out/%04d.png");
    let o = msenv(&["render", s, "--sequence", seq.to_str().unwrap(), "--layout", "cube", "--device", "cpu", "-o", outs.to_str().unwrap()]);
    assert!(o.status.success() && stderr(&o).contains("split sum: ggx cube map"), "{}", stderr(&o));
    assert!(tmp.path().join("out/0000.png").is_file() && tmp.path().join("out/0001.png").is_file());
    let o = msenv(&["render", s, "--sequence", seq.to_str().unwrap(), "--maps", tmp.path().to_str().unwrap(), "--device", "cpu", "-o", outs.to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("leave out --maps"), "{}", stderr(&o));
    // The two kinds of material do not mix, and the brdf is named.
    let bad = ggx("[object.material]\nks = 0.5\n");
    let o = msenv(&["render", bad.to_str().unwrap(), "-o", fast.to_str().unwrap(), "--device", "cpu"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("material.ks") && stderr(&o).contains("base_color, metallic and roughness"), "{}", stderr(&o));
    let bad = ggx("[object.material]\nmetallic = 1.5\n");
    let o = msenv(&["render", bad.to_str().unwrap(), "-o", fast.to_str().unwrap(), "--device", "cpu"]);
    assert!(stderr(&o).contains("material.metallic: 1.5 is not in [0, 1]"), "{}", stderr(&o));
    let p = write_scene(tmp.path(), "sphere", "");
    std::fs::write(&p, format!("brdf = \"blinn\"\n{}", std::fs::read_to_string(&p).unwrap())).unwrap();
    let o = msenv(&["render", p.to_str().unwrap(), "-o", fast.to_str().unwrap(), "--device", "cpu"]);
    assert!(stderr(&o).contains("brdf: \"blinn\" is neither"), "{}", stderr(&o));
    let p = write_scene(tmp.path(), "sphere", "[object.material]\nkd = 0.1\nbase_color = 0.5\n");
    let o = msenv(&["render", p.to_str().unwrap(), "-o", fast.to_str().unwrap(), "--device", "cpu"]);
    assert!(stderr(&o).contains("not both"), "{}", stderr(&o));
}

#[test]
fn render_reference_compare_on_a_tiny_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write_scene(tmp.path(), "sphere", "[object.material]\nks = 0.8\nshininess = 50\n");
    let s = scene.to_str().unwrap();
    let fast = tmp.path().join("fast.exr");
    let o = msenv(&["render", s, "-o", fast.to_str().unwrap(), "--device", "cpu", "--samples", "1", "--layout", "cube", "--eval", "rows", "--gbuffer", tmp.path().join("gb").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(fast.exists() && tmp.path().join("fast.png").exists());
    for f in ["N", "V", "kd", "ks", "shininess", "mask"] {
        assert!(tmp.path().join(format!("gb/{f}.exr")).exists(), "{f}");
    }
    let refp = tmp.path().join("ref.exr");
    let o = msenv(&["reference", s, "-o", refp.to_str().unwrap(), "--model", "exact"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = msenv(&["compare", refp.to_str().unwrap(), fast.to_str().unwrap(), "--mask", tmp.path().join("gb/mask.exr").to_str().unwrap(), "--json", "--heatmap", tmp.path().join("heat.png").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let mean = v["mean_8bit"].as_array().unwrap();
    // A 48×36 sphere with a 256² cube chain against the exact reference.
    assert!(mean.iter().all(|m| m.as_f64().unwrap() < 2.0), "{v}");
    assert!(v["pixels"].as_u64().unwrap() > 200, "{v}");
    assert!(tmp.path().join("heat.png").exists());
    // An image compared with itself: zero, and PSNR infinite.
    let o = msenv(&["compare", fast.to_str().unwrap(), fast.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["psnr_db"], "inf");
    // Different sizes: a clear error.
    let other = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/shininess_waves.png");
    let o = msenv(&["compare", fast.to_str().unwrap(), other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("is 48×36 but"), "{}", stderr(&o));
    // Never overwrite an input: a scene file named like an output.
    let as_png = tmp.path().join("scene.png");
    std::fs::copy(&scene, &as_png).unwrap();
    let o = msenv(&["render", as_png.to_str().unwrap(), "-o", as_png.to_str().unwrap(), "--device", "cpu", "--layout", "cube", "--eval", "rows"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("overwrite an input"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&as_png).unwrap(), std::fs::read(&scene).unwrap());
}

/// Whether a `--device gpu` run found a GPU; without one it must say so, and
/// the caller skips (unless MSENV_REQUIRE_GPU=1, where that fails).
/// Where CI sets MSENV_EXPECT_BACKEND (gl or vulkan), the run must have
/// been on that wgpu backend (msenv names the device it used).
fn gpu_ran(o: &Output) -> bool {
    if o.status.success() {
        if let Ok(b) = std::env::var("MSENV_EXPECT_BACKEND") {
            let name = match b.as_str() {
                "gl" => "Gl",
                "vulkan" => "Vulkan",
                other => panic!("MSENV_EXPECT_BACKEND={other}: gl or vulkan"),
            };
            assert!(stderr(o).contains(&format!(", {name}, driver")), "expected the {name} backend: {}", stderr(o));
        }
        return true;
    }
    let e = stderr(o);
    assert!(e.contains("--device gpu"), "{e}");
    assert!(!std::env::var("MSENV_REQUIRE_GPU").is_ok_and(|v| v == "1"), "MSENV_REQUIRE_GPU=1 but: {e}");
    eprintln!("SKIPPED: no GPU adapter: {e}");
    false
}

#[test]
fn gpu_bake_agrees_with_the_cpu_bake_through_the_cli() {
    let tmp = tempfile::tempdir().unwrap();
    let small = ["--quality", "draft", "--cube-size", "32", "--levels", "6", "--volume-size", "16"];
    let (g, c) = (tmp.path().join("gpu"), tmp.path().join("cpu"));
    let mut args = vec!["bake", "-o", g.to_str().unwrap(), "--device", "gpu"];
    args.extend(small);
    let o = msenv(&args);
    if !gpu_ran(&o) {
        return;
    }
    assert!(stderr(&o).contains("GPU pass cube level 0"), "{}", stderr(&o));
    let mut args = vec!["bake", "-o", c.to_str().unwrap(), "--eval", "texel"];
    args.extend(small);
    assert!(msenv(&args).status.success());
    for layout in ["cube", "volume"] {
        let (a, b) = (tmp.path().join(format!("gpu.{layout}.ktx2")), tmp.path().join(format!("cpu.{layout}.ktx2")));
        let o = msenv(&["compare", a.to_str().unwrap(), b.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for part in v.as_array().unwrap() {
            assert!(part["median_rel"].as_f64().unwrap() <= 1e-3, "{layout}: {part}");
        }
    }
    // Maps of different sizes are refused, by name.
    let mut args = vec!["bake", "-o", c.to_str().unwrap(), "--layout", "cube", "--cube-size", "16", "--levels", "5"];
    args.extend(&small[..2]);
    assert!(msenv(&args).status.success());
    let o = msenv(&["compare", tmp.path().join("gpu.cube.ktx2").to_str().unwrap(), c.to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("cube"), "{}", stderr(&o));
    let o = msenv(&["bake", "-o", c.to_str().unwrap(), "--device", "gpu", "--eval", "rows"]);
    assert!(!o.status.success() && stderr(&o).contains("--eval rows is CPU-only"), "{}", stderr(&o));
    // The microfacet maps: a GGX chain and volume, a Charlie chain, the
    // irradiance cube, against the CPU's texel evaluation.
    for (lobe, layout, name) in [("ggx", "both", "ggx"), ("charlie", "cube", "charlie"), ("lambertian", "cube", "irradiance")] {
        let sizes = ["--cube-size", "16", "--levels", "4", "--volume-size", "12"];
        let sizes = if lobe == "ggx" { &sizes[..] } else if lobe == "charlie" { &sizes[..4] } else { &sizes[..2] };
        // One layout: -o names the file; both: its stem.
        let out = |dev: &str| tmp.path().join(if lobe == "ggx" { format!("{dev}-{lobe}") } else { format!("{dev}-{lobe}.{name}.ktx2") });
        let (g, c) = (out("gpu"), out("cpu"));
        for (out, dev) in [(&g, ["--device", "gpu"]), (&c, ["--eval", "texel"])] {
            let mut args = vec!["bake", "-o", out.to_str().unwrap(), "--quality", "draft", "--lobe", lobe, "--layout", layout];
            args.extend(sizes);
            args.extend(dev);
            let o = msenv(&args);
            assert!(o.status.success(), "{args:?}: {}", stderr(&o));
            if dev[0] == "--device" {
                assert!(stderr(&o).contains("msenv: baking on") && stderr(&o).contains(&format!("GPU pass {lobe} level")), "{lobe} did not bake on the GPU: {}", stderr(&o));
            }
        }
        let mut files = vec![name.to_string()];
        if lobe == "ggx" {
            files.push("ggx-volume".into());
        }
        for f in files {
            let (a, b) = (tmp.path().join(format!("gpu-{lobe}.{f}.ktx2")), tmp.path().join(format!("cpu-{lobe}.{f}.ktx2")));
            let o = msenv(&["info", a.to_str().unwrap()]);
            assert!(String::from_utf8_lossy(&o.stdout).contains("\"evaluation\": \"texel\""), "{f}");
            let o = msenv(&["compare", a.to_str().unwrap(), b.to_str().unwrap(), "--json"]);
            assert!(o.status.success(), "{f}: {}", stderr(&o));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            for part in v.as_array().unwrap() {
                assert!(part["median_rel"].as_f64().unwrap() <= 1e-3, "{lobe} {f}: {part}");
            }
        }
    }
}

#[test]
fn render_gpu_agrees_with_cpu_through_the_cli() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write_scene(tmp.path(), "torus", "rotate_deg = [60, 0, 0]\n[object.material]\nks = 0.8\nshininess = 300\n");
    let s = scene.to_str().unwrap();
    let (g, c) = (tmp.path().join("gpu.exr"), tmp.path().join("cpu.exr"));
    let o = msenv(&["render", s, "-o", g.to_str().unwrap(), "--device", "gpu", "--layout", "cube", "--eval", "rows"]);
    if !gpu_ran(&o) {
        return;
    }
    let o = msenv(&["render", s, "-o", c.to_str().unwrap(), "--device", "cpu", "--layout", "cube", "--eval", "rows"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = msenv(&["compare", c.to_str().unwrap(), g.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["mean_8bit"].as_array().unwrap().iter().all(|m| m.as_f64().unwrap() <= 0.1), "{v}");
}

#[test]
fn bad_models_and_scenes_get_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = |m: &str| data(&format!("bad/{m}"));
    let cases: Vec<(PathBuf, &str)> = vec![
        (bad("index_out_of_range.obj"), "index_out_of_range.obj"),
        (bad("truncated.obj"), "truncated.obj"),
        (bad("gltf-BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb"), "BoxWithInfinites.glb"),
        (bad("gltf-IndexOutOfRange/IndexOutOfRange.gltf"), "IndexOutOfRange.gltf"),
        (bad("gltf-IndexOutOfRange/AllIndicesOutOfRange.gltf"), "AllIndicesOutOfRange.gltf"),
        (bad("gltf-MissingBin/BoxTextured.gltf"), "BoxTextured.gltf"),
        (bad("gltf-SchemaFailures/sceneWrongType.gltf"), "sceneWrongType.gltf"),
        (bad("gltf-IncorrectVertexArrays/Cube.gltf"), "Cube.gltf"),
        (bad("gltf-wrongTypes/badArray.gltf"), "badArray.gltf"),
        (bad("gltf-wrongTypes/badNumber.gltf"), "badNumber.gltf"),
        (bad("gltf-wrongTypes/badObject.gltf"), "badObject.gltf"),
        (bad("gltf-wrongTypes/badString.gltf"), "badString.gltf"),
        (bad("gltf-wrongTypes/badUint.gltf"), "badUint.gltf"),
    ];
    for (path, name) in cases {
        let scene = write_scene(tmp.path(), path.to_str().unwrap(), "");
        let o = msenv(&["render", scene.to_str().unwrap(), "-o", tmp.path().join("x.png").to_str().unwrap(), "--device", "cpu", "--layout", "cube", "--eval", "rows"]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {e}");
        assert!(e.contains(name) && e.contains("error"), "{name}: {e}");
        assert!(!e.contains("panicked"), "{name}: {e}");
        assert!(!tmp.path().join("x.png").exists(), "{name}: output written");
    }
    // Bad normals are repaired, with a warning, and the render succeeds.
    let scene = write_scene(tmp.path(), bad("gltf-BoxBadNormals-glTF-Binary/BoxBadNormals.glb").to_str().unwrap(), "");
    let o = msenv(&["render", scene.to_str().unwrap(), "-o", tmp.path().join("box.png").to_str().unwrap(), "--device", "cpu", "--layout", "cube", "--eval", "rows"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Scene files: unknown key, missing file, bad value.
    for (extra, what) in [
        ("colour = 1\n", "unknown field `colour`"),
        ("[object.material]\nshininess_map = { file = \"nope.png\" }\n", "nope.png"),
        ("[object.material]\nshininess = -3\n", "shininess"),
        ("scale = 0\n", "scale"),
    ] {
        let scene = write_scene(tmp.path(), "sphere", extra);
        let o = msenv(&["render", scene.to_str().unwrap(), "-o", tmp.path().join("y.png").to_str().unwrap(), "--device", "cpu"]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{extra}: {e}");
        assert!(e.contains(what) && e.contains("scene.toml"), "{extra}: {e}");
    }
}

/// `msenv web`: the viewer, the maps, one world-space .glb per object (read
/// back to the scene's own triangles), the shininess texture and scene.json;
/// `--serve` answers GET for those files and nothing outside the folder.
#[test]
fn web_writes_a_static_viewer_and_serves_it() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = write_scene(tmp.path(), "torus", "rotate_deg = [60, 0, 0]\n[object.material]\nks = 0.8\nshininess = 300\n");
    let out = tmp.path().join("site");
    let o = msenv(&["web", out.to_str().unwrap(), scene.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["index.html", "viewer.js", "scene.json", "object0.glb"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("scene.json")).unwrap()).unwrap();
    assert_eq!(v["msenv_web"], 1);
    assert_eq!(v["objects"][0]["material"]["shininess"], 300.0);
    for layout in ["cube", "volume"] {
        let name = v["environment"][layout].as_str().unwrap();
        let o = msenv(&["info", out.join(name).to_str().unwrap()]);
        assert!(o.status.success() && String::from_utf8_lossy(&o.stdout).contains(layout), "{layout}: {}", stderr(&o));
    }
    // The .glb holds the scene's mesh as msenv renders it (transform applied).
    let glb = msenv_io::mesh::load_model(&out.join("object0.glb")).unwrap();
    let l = msenv_io::scene::load_scene(&scene).unwrap();
    assert_eq!(glb.mesh.indices, l.scene.objects[0].mesh.indices);
    assert_eq!(glb.mesh.positions, l.scene.objects[0].mesh.positions);
    // Bad input: a sequence, a missing file.
    let o = msenv(&["web", out.to_str().unwrap(), tmp.path().join("nope.hdr").to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("no such file"), "{}", stderr(&o));

    // --serve on a free port: the files, 404 outside, 405 for POST.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_msenv"))
        .args(["web", out.to_str().unwrap(), "--serve", "--no-write", "--port", "0"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    std::io::BufRead::read_line(&mut err, &mut line).unwrap();
    let port: u16 = line.split("http://127.0.0.1:").nth(1).and_then(|s| s.split('/').next()).and_then(|p| p.parse().ok()).unwrap_or_else(|| panic!("{line}"));
    let get = |req: &str| -> String {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
        s.write_all(req.as_bytes()).unwrap();
        let mut r = vec![];
        s.read_to_end(&mut r).unwrap();
        String::from_utf8_lossy(&r).into_owned()
    };
    let r = get("GET /scene.json HTTP/1.0\r\n\r\n");
    assert!(r.starts_with("HTTP/1.") && r.contains(" 200 ") && r.contains("application/json") && r.contains("\"msenv_web\""), "{r}");
    assert!(get("GET / HTTP/1.0\r\n\r\n").contains("<html"));
    assert!(get("GET /../../etc/passwd HTTP/1.0\r\n\r\n").contains(" 404 "));
    assert!(get("POST /scene.json HTTP/1.0\r\nContent-Length: 0\r\n\r\n").contains(" 405 "));
    let _ = child.kill();
    let _ = child.wait();
}

/// `msenv lut`: the DFG table as KTX2 (one 2-D level, the table's texels
/// within f16 of the library's, its conventions in the metadata) and as a
/// 16-bit PNG; bad sizes and extensions are named.
#[test]
fn lut_writes_the_dfg_table() {
    let tmp = tempfile::tempdir().unwrap();
    let k = tmp.path().join("dfg.ktx2");
    let o = msenv(&["lut", "-o", k.to_str().unwrap(), "--size", "16"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let f = msenv_io::ktx2::Ktx2::read_file(&k).unwrap();
    assert_eq!((f.width, f.height, f.depth, f.faces, f.levels.len()), (16, 16, 0, 1, 1));
    let want = msenv_core::microfacet::dfg::dfg_table(16);
    let got = f.decode_level(0).unwrap();
    for (g, w) in got.iter().zip(&want) {
        for c in 0..3 {
            assert!((g[c] - w[c]).abs() <= 1e-3 * w[c].abs().max(1e-2), "{g:?} vs {w:?}");
        }
    }
    let meta: serde_json::Value = serde_json::from_slice(f.value("msenv").unwrap()).unwrap();
    assert_eq!(meta["table"], "dfg");
    // Smooth and head-on: A + B is the whole specular albedo (≈ 1).
    let (a, b) = (got[15][0], got[15][1]);
    assert!((a + b - 1.0).abs() < 0.02, "A + B at N·V ≈ 1, r ≈ 0: {}", a + b);
    let p = tmp.path().join("dfg.png");
    assert!(msenv(&["lut", "-o", p.to_str().unwrap(), "--size", "8"]).status.success());
    let png = std::fs::read(&p).unwrap();
    // IHDR: width, height, bit depth 16, colour type 2 (RGB).
    assert_eq!((&png[16..24], png[24], png[25]), (&[0, 0, 0, 8, 0, 0, 0, 8][..], 16, 2));
    for (args, what) in [(vec!["--size", "1"], "--size 1"), (vec!["-o", "x.txt"], ".ktx2 or .png")] {
        let mut a = vec!["lut"];
        if !args.contains(&"-o") {
            a.extend(["-o", "y.ktx2"]);
        }
        a.extend(args);
        let o = msenv(&a);
        assert!(!o.status.success() && stderr(&o).contains(what), "{}", stderr(&o));
    }
}

/// `bake --sh`: NAME.sh.json holds 9×3 coefficients whose irradiance, for an
/// environment inside bands 0–1 (L = a + b·y, no truncation), matches π ×
/// the exact reference S(n, 1) = E(n)/π from `probe --exact`, at every axis.
#[test]
fn bake_sh_writes_irradiance_coefficients_that_match_the_exact_reference() {
    let tmp = tempfile::tempdir().unwrap();
    let env = tmp.path().join("sky.hdr");
    let (w, h) = (128, 64);
    let im = msenv_core::image::Image::from_fn(w, h, |x, y| {
        let d = msenv_core::dir::latlong_texel_dir(x, y, w, h);
        [(1.0 + 0.5 * d.y) as f32, (2.0 + 0.8 * d.y) as f32, (1.5 - 0.4 * d.y + 0.3 * d.x) as f32]
    });
    msenv_io::save::write_hdr(&env, &im).unwrap();
    let out = tmp.path().join("sky");
    let o = msenv(&["bake", env.to_str().unwrap(), "--layout", "cube", "--size", "8", "--levels", "3", "--sh", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(tmp.path().join("sky.sh.json")).unwrap()).unwrap();
    assert_eq!(v["irradianceCoefficients"].as_array().unwrap().len(), 9);
    for (axis, d) in [("+X", "1,0,0"), ("-X", "-1,0,0"), ("+Y", "0,1,0"), ("-Y", "0,-1,0"), ("+Z", "0,0,1"), ("-Z", "0,0,-1")] {
        let o = msenv(&["probe", "--exact", env.to_str().unwrap(), "--dir", d, "--shininess", "1"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let line = String::from_utf8_lossy(&o.stdout).lines().last().unwrap().to_string();
        let rgb: Vec<f64> = line.split(',').skip(4).map(|t| t.trim().parse().unwrap()).collect();
        for c in 0..3 {
            let e_sh = v["irradiance_at_axes"][axis][c].as_f64().unwrap();
            let e_exact = std::f64::consts::PI * rgb[c];
            assert!((e_sh - e_exact).abs() <= 2e-3 * e_exact, "{axis} channel {c}: SH9 {e_sh}, exact {e_exact}");
        }
    }
}

/// `bake --lobe ggx|charlie|lambertian`: the chain's files, `info`'s
/// roughness per level, `probe --roughness` on the map against
/// `probe --exact --lobe` (the map at a level's own roughness and at a
/// texel centre is the filter's value there), and the errors.
#[test]
fn microfacet_bake_info_probe_and_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let env = tmp.path().join("sky.hdr");
    let (w, h) = (128, 64);
    let im = msenv_core::image::Image::from_fn(w, h, |x, y| {
        let d = msenv_core::dir::latlong_texel_dir(x, y, w, h);
        let sun = if d.dot(msenv_core::DVec3::new(0.3, 0.8, -0.5).normalize()) > 0.97 { 30.0 } else { 0.0 };
        [(1.0 + 0.5 * d.y + sun) as f32, (2.0 + 0.8 * d.y + sun) as f32, (1.5 - 0.4 * d.y + 0.3 * d.x) as f32]
    });
    msenv_io::save::write_hdr(&env, &im).unwrap();
    let e = env.to_str().unwrap();
    let base = tmp.path().join("sky");
    let b = base.to_str().unwrap();
    for (lobe, file, levels) in [("ggx", "sky.ggx.ktx2", 5), ("charlie", "sky.charlie.ktx2", 5), ("lambertian", "sky.irradiance.ktx2", 1)] {
        let mut args = vec!["bake", e, "--lobe", lobe, "--size", "64", "-o", b];
        let lv = levels.to_string();
        if lobe != "lambertian" {
            args.extend(["--levels", &lv]);
        }
        // With -o, that exact path.
        let out = tmp.path().join(file);
        args[7] = out.to_str().unwrap();
        let o = msenv(&args);
        assert!(o.status.success(), "{lobe}: {}", stderr(&o));
        let o = msenv(&["info", out.to_str().unwrap()]);
        let text = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(text.contains(&format!("{levels} level(s)")), "{text}");
        assert!(text.contains(&format!("\"lobe\": \"{lobe}\"")), "{text}");
        // The chains are baked by row kernels unless --eval texel says otherwise.
        assert!(text.contains("\"evaluation\": \"rows\""), "{text}");
        if lobe != "lambertian" {
            assert!(text.contains(&format!("{lobe} roughness r = 0.5000")), "{text}");
            assert!(text.contains("lod = r * (levels - 1)"), "{text}");
        }
        // The map (bilinear within and linear between levels) against the
        // exact integral, loosely: the tests in msenv-core hold the filter to
        // the accuracy bar; this one holds the CLI's plumbing (lobe,
        // roughness, mapping, directions) to the right integral.
        let r = if lobe == "lambertian" { "0.7" } else { "0.5" };
        let probe = |args: &[&str]| -> Vec<f64> {
            let o = msenv(args);
            assert!(o.status.success(), "{args:?}: {}", stderr(&o));
            let line = String::from_utf8_lossy(&o.stdout).lines().last().unwrap().to_string();
            line.split(',').skip(4).map(|t| t.trim().parse().unwrap()).collect()
        };
        let m = probe(&["probe", out.to_str().unwrap(), "--dir", "0.2,1,0.1", "--roughness", r]);
        let x = probe(&["probe", "--exact", e, "--lobe", lobe, "--dir", "0.2,1,0.1", "--roughness", r]);
        for c in 0..3 {
            assert!((m[c] - x[c]).abs() <= 0.05 * x[c], "{lobe} channel {c}: map {} exact {}", m[c], x[c]);
        }
    }
    // Without -o: NAME.ggx.ktx2 beside the input's stem, in the working directory.
    let o = Command::new(env!("CARGO_BIN_EXE_msenv"))
        .args(["bake", e, "--lobe", "ggx", "--size", "8", "--levels", "3", "--roughness-mapping", "filament"])
        .current_dir(tmp.path())
        .env("MSENV_NO_PROGRESS", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = msenv(&["info", tmp.path().join("sky.ggx.ktx2").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("lod = (levels - 1) * r * (2 - r)"));
    // compare reads microfacet maps, and refuses two whose levels hold
    // different roughness (same size, other mapping) by name.
    let gltf = tmp.path().join("gltf.ggx.ktx2");
    assert!(msenv(&["bake", e, "--lobe", "ggx", "--size", "8", "--levels", "3", "-o", gltf.to_str().unwrap()]).status.success());
    let o = msenv(&["compare", gltf.to_str().unwrap(), gltf.to_str().unwrap(), "--json"]);
    assert!(o.status.success() && String::from_utf8_lossy(&o.stdout).contains("level 2 (r = 1.000)"), "{}", stderr(&o));
    let o = msenv(&["compare", gltf.to_str().unwrap(), tmp.path().join("sky.ggx.ktx2").to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("(gltf mapping)") && stderr(&o).contains("(filament mapping)"), "{}", stderr(&o));
    // --eval texel: every texel evaluated at its centre (the reference), close to the rows bake.
    let texel = tmp.path().join("texel.ggx.ktx2");
    let o = msenv(&["bake", e, "--lobe", "ggx", "--size", "32", "--levels", "4", "--eval", "texel", "-o", texel.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = msenv(&["info", texel.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("\"evaluation\": \"texel\""));
    let bad = |args: &[&str], what: &str| {
        let o = msenv(args);
        assert!(!o.status.success(), "{args:?} should fail");
        assert!(stderr(&o).contains(what), "{args:?}: {}", stderr(&o));
    };
    let ggx = tmp.path().join("sky.ggx.ktx2");
    let g = ggx.to_str().unwrap();
    bad(&["bake", e, "--lobe", "charlie", "--layout", "volume", "-o", b], "only GGX has a volume");
    bad(&["bake", e, "--lobe", "ggx", "--layout", "volume", "--roughness-min", "0", "-o", b], "--roughness-min 0");
    bad(&["bake", e, "--lobe", "ggx", "--roughness-min", "0.2", "-o", b], "--roughness-min is for the GGX volume");
    bad(&["bake", e, "--roughness-min", "0.2", "-o", b], "--roughness-min is for the GGX volume (--lobe ggx)");
    bad(&["bake", e, "--lobe", "lambertian", "--layout", "both", "-o", b], "it has no volume layout");
    bad(&["bake", e, "--lobe", "ggx", "--device", "gpu", "--eval", "rows", "-o", b], "--eval rows is CPU-only");
    bad(&["bake", e, "--lobe", "ggx", "--shininess-max", "100", "-o", b], "--shininess-max is for the Phong lobe");
    bad(&["bake", e, "--lobe", "ggx", "--eval", "domes", "-o", b], "--eval domes is for the Phong lobe");
    bad(&["bake", e, "--lobe", "ggx", "--size", "16", "--levels", "9", "-o", b], "1 to 5 mip levels");
    bad(&["bake", e, "--lobe", "lambertian", "--levels", "3", "-o", b], "one level");
    bad(&["bake", e, "--layout", "irradiance", "--lobe", "ggx", "-o", b], "cannot hold --lobe ggx");
    bad(&["probe", g, "--dir", "0,1,0", "--roughness", "1.5"], "must be in [0, 1]");
    bad(&["probe", g, "--dir", "0,1,0", "--shininess", "10"], "indexed by roughness");
    bad(&["probe", "--exact", e, "--lobe", "ggx", "--dir", "0,1,0", "--roughness", "0"], "mirror");
    // The GGX volume: NAME.ggx.ktx2 and NAME.ggx-volume.ktx2 with --layout
    // both; the volume at any roughness against the exact integral.
    let both = tmp.path().join("both");
    let dump = tmp.path().join("dump");
    let o = msenv(&["bake", e, "--lobe", "ggx", "--layout", "both", "--cube-size", "16", "--volume-size", "24", "-o", both.to_str().unwrap(), "--dump", dump.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(tmp.path().join("both.ggx.ktx2").is_file());
    // --dump: the chain's levels and the volume at their roughness, as EXR, and the contact sheet.
    let names: Vec<String> = std::fs::read_dir(&dump).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
    assert!(names.contains(&"contact_sheet.png".to_string()), "{names:?}");
    assert_eq!(names.iter().filter(|n| n.starts_with("ggx_level_")).count(), 5, "{names:?}");
    assert_eq!(names.iter().filter(|n| n.starts_with("ggx_volume_r")).count(), 5, "{names:?}");
    let vol = tmp.path().join("both.ggx-volume.ktx2");
    let o = msenv(&["info", vol.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("3-D texture, 24×24×24") && text.contains("\"r_min\": 0.1486"), "{text}");
    for r in ["0.3", "0.6", "0.95"] {
        let one = |args: &[&str]| -> Vec<f64> {
            let o = msenv(args);
            assert!(o.status.success(), "{args:?}: {}", stderr(&o));
            let line = String::from_utf8_lossy(&o.stdout).lines().last().unwrap().to_string();
            line.split(',').skip(4).map(|t| t.trim().parse().unwrap()).collect()
        };
        let m = one(&["probe", vol.to_str().unwrap(), "--dir", "-0.3,0.9,0.2", "--roughness", r]);
        let x = one(&["probe", "--exact", e, "--lobe", "ggx", "--dir", "-0.3,0.9,0.2", "--roughness", r]);
        for c in 0..3 {
            assert!((m[c] - x[c]).abs() <= 0.05 * x[c], "volume r={r} channel {c}: map {} exact {}", m[c], x[c]);
        }
    }
    // The Phong readers refuse a roughness-indexed map by name.
    let err = msenv_io::ktx2::read_map(&ggx).err().unwrap().to_string();
    assert!(err.contains("ggx map indexed by roughness"), "{err}");
    let (chain, _) = msenv_io::ktx2::read_ibl(&ggx).unwrap();
    assert_eq!((chain.size, chain.levels.len(), chain.mapping), (8, 3, msenv_core::ibl::RoughnessMapping::Filament));
}

/// `msenv project` draws the embedded panorama in each disk projection; the
/// files read back through `--projection` (or detection) with the coverage
/// said; lens flags that cannot work are clear errors.
#[test]
fn projections_convert_read_back_and_refuse_bad_lenses() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n).to_str().unwrap().to_string();
    let ok = |args: &[&str]| {
        let o = msenv(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        (String::from_utf8_lossy(&o.stdout).into_owned(), stderr(&o))
    };
    let (out, _) = ok(&["project", "--to", "angular", "--size", "64", "-o", &p("a.exr")]);
    assert!(out.contains("64×64 angular") && out.contains("12.5664 sr (100.0 %"), "{out}");
    let (out, err) = ok(&["info", &p("a.exr")]);
    assert!(err.contains("black corners") && out.contains("angular, covering 12.5664 sr"), "{out}\n{err}");
    ok(&["project", "--to", "mirrorball", "--size", "64", "-o", &p("m.exr")]);
    let (_, err) = ok(&["bake", &p("m.exr"), "--projection", "mirrorball", "--layout", "cube", "--size", "8", "--levels", "2", "--quality", "draft", "-o", &p("m.ktx2")]);
    assert!(err.contains("msenv: warning:") && err.contains("97.0 %") && err.contains("rim"), "{err}");
    let (out, _) = ok(&["project", "--to", "dual-fisheye", "--size", "48", "--fov", "200,190", "-o", &p("d.exr")]);
    assert!(out.contains("96×48 dual-fisheye") && out.contains("100.0 %"), "{out}");
    let (out, _) = ok(&["info", &p("d.exr"), "--projection", "dual-fisheye", "--fov", "200,190"]);
    assert!(out.contains("dual-fisheye, covering 12.5664 sr"), "{out}");
    // The exact reference through the CLI: the dual-fisheye frame against the angular map.
    let probe = |f: &str, extra: &[&str]| {
        let mut a = vec!["probe", "--exact", f, "--dir", "0.2,0.9,-0.3", "--shininess", "4"];
        a.extend_from_slice(extra);
        let (out, _) = ok(&a);
        out.trim().rsplit(',').take(3).map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>()
    };
    let (a, d) = (probe(&p("a.exr"), &[]), probe(&p("d.exr"), &["--projection", "dual-fisheye", "--fov", "200,190"]));
    for c in 0..3 {
        assert!((a[c] - d[c]).abs() < 0.05 * a[c].abs(), "angular {a:?} vs dual {d:?}");
    }
    let (out, _) = ok(&["project", "--to", "fisheye", "--size", "32", "--fov", "150", "--view-dir", "0,1,0", "-o", &p("f.exr")]);
    assert!(out.contains("37.1 %"), "{out}");
    // Bad values.
    let a_exr = p("a.exr");
    for (args, needle) in [
        (vec!["info", a_exr.as_str(), "--projection", "fisheye", "--fov", "abc"], "--fov \"abc\": expected numbers"),
        (vec!["info", a_exr.as_str(), "--projection", "fisheye", "--fov", "400"], "--fov 400"),
        (vec!["info", a_exr.as_str(), "--projection", "angular", "--fov", "90"], "does not apply to an angular map"),
        (vec!["info", a_exr.as_str(), "--projection", "fisheye", "--lens-center", "1,2,3"], "X,Y pairs"),
        (vec!["info", a_exr.as_str(), "--projection", "mirrorball", "--view-dir", "0,0,0"], "non-zero"),
        (vec!["info", a_exr.as_str(), "--projection", "fisheye", "--lens-radius=-3"], "--lens-radius -3"),
        (vec!["info", a_exr.as_str(), "--projection", "latlong", "--fov", "180"], "describe a lens"),
        (vec!["project", "--to", "latlong", "-o", a_exr.as_str()], "disk projections only"),
        (vec!["info", a_exr.as_str(), "--projection", "bogus"], "dual-fisheye"),
    ] {
        let o = msenv(&args);
        let e = stderr(&o);
        assert!(!o.status.success() && e.contains(needle), "{args:?}: {e}");
        assert!(!e.contains("panicked"), "{args:?}: {e}");
    }
}

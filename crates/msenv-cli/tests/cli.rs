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

//! The viewer under a virtual X server (Xvfb) on whatever Vulkan device
//! there is (lavapipe in CI): its screenshot against `msenv render` of the
//! same view, sequences, models, bad input. Without Xvfb the tests say so
//! and pass, unless MSENV_REQUIRE_DISPLAY=1 (CI, once it has installed
//! Xvfb), where they fail.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

struct Xvfb {
    child: Child,
    display: String,
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        // SIGTERM, so the server removes its socket and lock file.
        let _ = Command::new("kill").arg(self.child.id().to_string()).status();
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn xvfb() -> Option<Xvfb> {
    let required = std::env::var("MSENV_REQUIRE_DISPLAY").is_ok_and(|v| v == "1");
    // Tests run in parallel threads of one process: each takes its own
    // display number (the pid alone would give them the same one).
    static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    for _ in 0..20 {
        let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let n = 40 + (std::process::id() * 13 + k * 7) % 400;
        if Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() || Path::new(&format!("/tmp/.X{n}-lock")).exists() {
            continue;
        }
        let child = match Command::new("Xvfb").args([&format!(":{n}"), "-screen", "0", "1280x900x24", "-nolisten", "tcp"]).stdout(Stdio::null()).stderr(Stdio::null()).spawn() {
            Ok(c) => c,
            Err(e) => {
                assert!(!required, "MSENV_REQUIRE_DISPLAY=1 but Xvfb cannot start: {e} (apt-get install xvfb)");
                eprintln!("SKIPPED: no Xvfb ({e}); apt-get install xvfb to run the viewer tests");
                return None;
            }
        };
        let mut x = Xvfb { child, display: format!(":{n}") };
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(15) {
            // Ours only if our server is still running (another may own the number).
            if x.child.try_wait().ok().flatten().is_some() {
                break;
            }
            if Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() {
                return Some(x);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    assert!(!required, "MSENV_REQUIRE_DISPLAY=1 but no Xvfb display came up");
    eprintln!("SKIPPED: no Xvfb display came up");
    None
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

fn msenv(display: Option<&str>, args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_msenv"));
    c.args(args).env("MSENV_NO_PROGRESS", "1").env_remove("WAYLAND_DISPLAY");
    let xdg = std::env::temp_dir().join("msenv-test-xdg");
    let _ = std::fs::create_dir_all(&xdg);
    c.env("XDG_RUNTIME_DIR", xdg);
    match display {
        Some(d) => c.env("DISPLAY", d),
        None => c.env_remove("DISPLAY"),
    };
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn png(p: &Path) -> (usize, usize, Vec<u8>) {
    let im = msenv_io::load::load_data_image(p, 1 << 24).unwrap();
    let bytes = im.data.iter().flat_map(|c| c.map(|v| (v * 255.0).round() as u8)).collect();
    (im.width, im.height, bytes)
}

#[test]
fn viewer_screenshot_matches_render_of_the_same_view() {
    let Some(x) = xvfb() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let scene = repo("assets/scenes/bunny.toml");
    let (shot, rendered) = (tmp.path().join("view.png"), tmp.path().join("render.png"));
    for layout in ["cube", "volume"] {
        let o = msenv(Some(&x.display), &[
            "view", scene.to_str().unwrap(), "--width", "160", "--height", "120", "--layout", layout, "--quality", "default",
            "--screenshot", shot.to_str().unwrap(), "--frames", "3",
        ]);
        assert!(o.status.success(), "view: {}", stderr(&o));
        let o = msenv(None, &["render", scene.to_str().unwrap(), "--width", "160", "--height", "120", "--layout", layout, "--device", "gpu", "-o", rendered.to_str().unwrap()]);
        assert!(o.status.success(), "render: {}", stderr(&o));
        let (a, b) = (png(&shot), png(&rendered));
        assert_eq!((a.0, a.1), (160, 120));
        assert_eq!((a.0, a.1), (b.0, b.1));
        let diffs: Vec<u32> = a.2.iter().zip(&b.2).map(|(p, q)| (*p as i32 - *q as i32).unsigned_abs()).collect();
        let mean = diffs.iter().sum::<u32>() as f64 / diffs.len() as f64;
        let max = *diffs.iter().max().unwrap();
        eprintln!("{layout}: viewer vs render, mean {mean:.4}, max {max} (8-bit)");
        assert!(mean <= 0.25 && max <= 2, "{layout}: mean {mean}, max {max}");
        // Not a blank frame: the bunny and the sky are there.
        let lit = a.2.chunks(3).filter(|p| p.iter().any(|&v| v > 40)).count();
        assert!(lit > 160 * 120 / 2, "only {lit} lit pixels");
    }
}

/// A `brdf = "ggx"` scene (glTF metallic-roughness): the viewer shades it
/// by the split sum, as `msenv render` does on the GPU.
#[test]
fn viewer_shades_a_ggx_scene_by_the_split_sum() {
    let Some(x) = xvfb() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("gold.toml");
    std::fs::write(
        &scene,
        format!(
            "brdf = \"ggx\"\n[camera]\nposition = [0, 0.4, 3]\nwidth = 160\nheight = 120\n[environment]\nfile = {:?}\n[[object]]\nmesh = \"sphere\"\n[object.material]\nbase_color = [0.95, 0.7, 0.4]\nmetallic = 1.0\nroughness = 0.4\n",
            repo("assets/sunset.hdr").to_str().unwrap()
        ),
    )
    .unwrap();
    let (shot, rendered) = (tmp.path().join("view.png"), tmp.path().join("render.png"));
    let o = msenv(Some(&x.display), &["view", scene.to_str().unwrap(), "--width", "160", "--height", "120", "--layout", "cube", "--quality", "default", "--screenshot", shot.to_str().unwrap(), "--frames", "3"]);
    assert!(o.status.success(), "view: {}", stderr(&o));
    let o = msenv(None, &["render", scene.to_str().unwrap(), "--layout", "cube", "--device", "gpu", "-o", rendered.to_str().unwrap()]);
    assert!(o.status.success(), "render: {}", stderr(&o));
    let (a, b) = (png(&shot), png(&rendered));
    assert_eq!((a.0, a.1), (b.0, b.1));
    let diffs: Vec<u32> = a.2.iter().zip(&b.2).map(|(p, q)| (*p as i32 - *q as i32).unsigned_abs()).collect();
    let mean = diffs.iter().sum::<u32>() as f64 / diffs.len() as f64;
    let max = *diffs.iter().max().unwrap();
    eprintln!("ggx: viewer vs render, mean {mean:.4}, max {max} (8-bit)");
    assert!(mean <= 0.25 && max <= 2, "mean {mean}, max {max}");
    // A Phong scene viewed as GGX (--brdf ggx, what the G key switches to):
    // its kd, ks and shininess read as c_diff, F0 and roughness.
    let bunny = repo("assets/scenes/bunny.toml");
    let (p, g) = (tmp.path().join("phong.png"), tmp.path().join("ggx.png"));
    for (brdf, out) in [("phong", &p), ("ggx", &g)] {
        let o = msenv(Some(&x.display), &["view", bunny.to_str().unwrap(), "--width", "160", "--height", "120", "--brdf", brdf, "--screenshot", out.to_str().unwrap(), "--frames", "2"]);
        assert!(o.status.success(), "view --brdf {brdf}: {}", stderr(&o));
    }
    let (a, b) = (png(&p), png(&g));
    let lit = b.2.chunks(3).filter(|q| q.iter().any(|&v| v > 40)).count();
    let differ = a.2.iter().zip(&b.2).filter(|(x, y)| x != y).count();
    assert!(lit > 160 * 120 / 2 && differ > 1000, "GGX view: {lit} lit, {differ} values differ from the Phong view");
}

#[test]
fn viewer_plays_a_sequence_from_baked_maps_and_opens_models() {
    let Some(x) = xvfb() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let pattern = tmp.path().join("in/%04d.exr");
    let o = msenv(None, &["synth-seq", "--size", "128x64", "--frames", "4", "-o", pattern.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let maps = tmp.path().join("maps");
    let o = msenv(None, &["bake-seq", pattern.to_str().unwrap(), "-o", maps.to_str().unwrap(), "--layout", "cube", "--cube-size", "32", "--levels", "5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let shot = tmp.path().join("seq.png");
    let o = msenv(Some(&x.display), &[
        "view", pattern.to_str().unwrap(), "--maps", maps.to_str().unwrap(), "--fps", "200", "--width", "96", "--height", "64",
        "--screenshot", shot.to_str().unwrap(), "--frames", "12",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(shot.exists());
    // It played: the screenshot's frame is past the first of the sequence.
    let text = stderr(&o);
    let at = text.find("sequence frame ").map(|i| &text[i + 15..]).unwrap_or_else(|| panic!("{text}"));
    let k: usize = at.split('/').next().unwrap().parse().unwrap();
    assert!(k > 1, "still on frame {k}: {text}");
    // A model with a panorama, no scene.
    let o = msenv(Some(&x.display), &[
        "view", repo("assets/bunny.obj").to_str().unwrap(), repo("assets/sunset.hdr").to_str().unwrap(), "--width", "96", "--height", "64",
        "--screenshot", shot.to_str().unwrap(), "--frames", "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn viewer_input_errors_are_clear() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("nope.hdr");
    let o = msenv(None, &["view", missing.to_str().unwrap(), "--screenshot", tmp.path().join("x.png").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nope.hdr"), "{}", stderr(&o));
    let o = msenv(None, &["view", "--width", "10"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--height"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"));
}

#[test]
fn viewer_plays_a_video_live() {
    let ffmpeg = Command::new("ffmpeg").arg("-version").stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success());
    if !ffmpeg {
        assert!(std::env::var("MSENV_REQUIRE_FFMPEG").as_deref() != Ok("1"), "MSENV_REQUIRE_FFMPEG=1 but ffmpeg cannot be run");
        eprintln!("SKIPPED: ffmpeg not installed");
        return;
    }
    let Some(x) = xvfb() else { return };
    let tmp = tempfile::tempdir().unwrap();
    // Two seconds of FFmpeg's test pattern at 30 fps, 2:1: a lat-long panorama.
    let video = tmp.path().join("shot.mkv");
    let o = Command::new("ffmpeg")
        .args(["-nostdin", "-loglevel", "error", "-y", "-f", "lavfi", "-i", "testsrc=size=256x128:rate=30", "-t", "2", "-c:v", "ffv1"])
        .arg(&video)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let shot = tmp.path().join("video.png");
    let o = msenv(Some(&x.display), &["view", video.to_str().unwrap(), "--width", "96", "--height", "64", "--screenshot", shot.to_str().unwrap(), "--frames", "200"]);
    let text = stderr(&o);
    assert!(o.status.success(), "{text}");
    assert!(shot.exists() && text.contains("playing") && text.contains("60 frame(s)"), "{text}");
    // It played live: several frames decoded and baked, the one on screen past the first.
    let stats = text.lines().find(|l| l.contains("decoded")).unwrap_or_else(|| panic!("{text}"));
    let number = |key: &str| -> u64 { stats.split(key).nth(1).and_then(|r| r.split_whitespace().next()).and_then(|n| n.parse().ok()).unwrap_or_else(|| panic!("{key}: {stats}")) };
    assert!(number("decoded ") >= 2 && number("baked ") >= 2, "{stats}");
    let at = text.find("video frame ").map(|i| &text[i + 12..]).unwrap_or_else(|| panic!("{text}"));
    let k: usize = at.split('/').next().unwrap().parse().unwrap();
    assert!(k > 1, "still on frame {k}: {text}");
    // A missing video is named.
    let o = msenv(Some(&x.display), &["view", tmp.path().join("none.mp4").to_str().unwrap(), "--screenshot", shot.to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("none.mp4"), "{}", stderr(&o));
}

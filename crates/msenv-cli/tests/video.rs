//! Video files as sequences (issue 16): `bake-seq shot.mkv` against
//! `bake-seq` of the frames the video was made from, lossless and lossy;
//! killed and resumed; a re-encoded video; a truncated one; frame selection.
//!
//! "The frames" are 8-bit sRGB PNGs written here from `synth-seq` EXR frames
//! (`msenv_core::metrics::to_8bit`), read by msenv as it reads any PNG (v/255,
//! sRGB-decoded). A lossless RGB video of those PNGs (FFV1, or libx264rgb
//! `-qp 0`) decodes, untagged hence sRGB, to the very same linear values, so
//! the maps are the same: identical header and level bytes, and identical
//! metadata but for `source` (a PNG's name vs `video.mkv#N`).
//!
//! Needs `ffmpeg`/`ffprobe`: without them each test prints
//! "SKIPPED: ffmpeg not installed" and passes, unless MSENV_REQUIRE_FFMPEG=1.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const FRAMES: usize = 12;

fn cmd(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_msenv"));
    c.args(args).env("MSENV_NO_PROGRESS", "1").env_remove("SLURM_ARRAY_TASK_ID").env_remove("JOB_COMPLETION_INDEX");
    c
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn have_ffmpeg() -> bool {
    let ok = ["ffmpeg", "ffprobe"]
        .iter()
        .all(|p| Command::new(p).arg("-version").stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success()));
    if !ok {
        assert!(std::env::var("MSENV_REQUIRE_FFMPEG").as_deref() != Ok("1"), "MSENV_REQUIRE_FFMPEG=1 but ffmpeg/ffprobe cannot be run");
        println!("SKIPPED: ffmpeg not installed");
    }
    ok
}

/// As in tests/seq.rs: small maps, one thread, one frame at a time.
const BAKE: &[&str] = &["--threads", "1", "--cube-size", "32", "--levels", "5", "--volume-size", "24", "--jobs", "1"];

fn bake_seq(input: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut args: Vec<&str> = vec![BAKE[0], BAKE[1], "bake-seq", input.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(&BAKE[2..]);
    args.extend_from_slice(extra);
    cmd(&args)
}

/// `synth-seq` frames as 8-bit PNGs in `dir/png/0000.png …`.
fn png_frames(dir: &Path) -> PathBuf {
    let exr = dir.join("exr/%04d.exr");
    let o = cmd(&["synth-seq", "--size", "256x128", "--frames", &FRAMES.to_string(), "-o", exr.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let png = dir.join("png");
    std::fs::create_dir_all(&png).unwrap();
    for i in 0..FRAMES {
        let im = msenv_io::load::load_image(&dir.join(format!("exr/{i:04}.exr")), 1 << 24).unwrap();
        let rgb: Vec<u8> = im.data.iter().flat_map(|p| p.map(|c| msenv_core::metrics::to_8bit(c as f64, 1.0))).collect();
        msenv_io::save::write_png_rgb8(&png.join(format!("{i:04}.png")), im.width, im.height, &rgb).unwrap();
    }
    png
}

fn ffmpeg(args: &[&str]) {
    let o = Command::new("ffmpeg").args(["-nostdin", "-hide_banner", "-loglevel", "error", "-y"]).args(args).output().unwrap();
    assert!(o.status.success(), "ffmpeg {args:?}: {}", stderr(&o));
}

fn encode(png: &Path, out: &Path, codec: &[&str]) -> PathBuf {
    let input = png.join("%04d.png");
    let mut args = vec!["-framerate", "10", "-i", input.to_str().unwrap()];
    args.extend_from_slice(codec);
    args.push(out.to_str().unwrap());
    ffmpeg(&args);
    out.to_path_buf()
}

fn maps(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".ktx2"))
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect()
}

/// Header numbers, level bytes, key/values.
type Parts = (Vec<u32>, Vec<Vec<u8>>, Vec<(String, Vec<u8>)>);

/// A map with its metadata's `source` blanked.
fn comparable(bytes: &[u8]) -> Parts {
    let k = msenv_io::ktx2::Ktx2::parse(bytes).unwrap();
    let kv = k
        .kv
        .iter()
        .map(|(key, v)| {
            let v = match serde_json::from_slice::<serde_json::Value>(v.strip_suffix(&[0]).unwrap_or(v)) {
                Ok(mut j) if j.get("source").is_some() => {
                    j["source"] = serde_json::Value::Null;
                    j.to_string().into_bytes()
                }
                _ => v.clone(),
            };
            (key.clone(), v)
        })
        .collect();
    (vec![k.vk_format, k.type_size, k.width, k.height, k.depth, k.layers, k.faces], k.levels.clone(), kv)
}

fn journal_lines(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("manifest.jsonl")).map(|t| t.lines().filter(|l| l.ends_with('}')).count()).unwrap_or(0)
}

#[test]
fn lossless_video_bakes_like_its_png_frames() {
    if !have_ffmpeg() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let png = png_frames(tmp.path());
    let want = tmp.path().join("from-png");
    let o = bake_seq(&png, &want, &[]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let want = maps(&want);
    assert_eq!(want.len(), 2 * FRAMES);
    for (name, codec) in [("ffv1.mkv", &["-c:v", "ffv1"][..]), ("x264rgb.mp4", &["-c:v", "libx264rgb", "-qp", "0"][..])] {
        let video = encode(&png, &tmp.path().join(name), codec);
        let out = tmp.path().join(format!("from-{name}"));
        let o = bake_seq(&video, &out, &[]).output().unwrap();
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let got = maps(&out);
        assert_eq!(got.keys().collect::<Vec<_>>(), want.keys().collect::<Vec<_>>(), "{name}: map names");
        for (file, bytes) in &got {
            assert!(comparable(bytes) == comparable(&want[file]), "{name}: {file} differs from the PNG frames' map");
        }
        let journal = std::fs::read_to_string(out.join("manifest.jsonl")).unwrap();
        assert!(journal.contains(&format!("{name}#t=0.300000")), "frame 3 keyed by its timestamp: {journal}");
    }

    // Frame selection: --frames A..B then --every N; --fps by timestamp.
    let video = tmp.path().join("ffv1.mkv");
    let sel = tmp.path().join("sel");
    let o = bake_seq(&video, &sel, &["--frames", "2..9", "--every", "3", "--layout", "cube"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(maps(&sel).keys().cloned().collect::<Vec<_>>(), ["0002.cube.ktx2", "0005.cube.ktx2", "0008.cube.ktx2"]);
    let fps = tmp.path().join("fps");
    let o = bake_seq(&video, &fps, &["--fps", "2.5", "--layout", "cube"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    // 10 fps → 2.5 fps: t = 0, 0.4, 0.8, 1.2 s → frames 0, 4, 8 and 11 (t = 1.1 s, the nearest to 1.2).
    let names: Vec<String> = maps(&fps).keys().cloned().collect();
    assert_eq!(names, ["0000.cube.ktx2", "0004.cube.ktx2", "0008.cube.ktx2", "0011.cube.ktx2"]);
    // --video-size: FFmpeg scales before msenv reads; the maps record the decoded size.
    let small = tmp.path().join("small");
    let o = bake_seq(&video, &small, &["--frames", "..2", "--video-size", "64x32", "--layout", "cube"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let m = msenv_io::ktx2::Ktx2::parse(&maps(&small)["0001.cube.ktx2"]).unwrap().meta().unwrap().unwrap();
    assert_eq!(m.source_size, [64, 32]);
    assert_eq!(m.source, "ffv1.mkv#1");
    let o = bake_seq(&png, &fps, &["--fps", "2"]).output().unwrap();
    assert!(!o.status.success() && stderr(&o).contains("apply to a video file"), "{}", stderr(&o));
}

#[test]
fn lossy_video_is_within_the_stated_bound() {
    if !have_ffmpeg() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let png = png_frames(tmp.path());
    let f32maps = ["--format", "rgba32f", "--layout", "cube"];
    let want = tmp.path().join("from-png");
    assert!(bake_seq(&png, &want, &f32maps).output().unwrap().status.success());
    let video = encode(&png, &tmp.path().join("lossy.mp4"), &["-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "18"]);
    let out = tmp.path().join("from-mp4");
    let o = bake_seq(&video, &out, &f32maps).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let (want, got) = (maps(&want), maps(&out));
    assert_eq!(want.len(), FRAMES);
    let floats = |b: &[u8]| b.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap()) as f64).collect::<Vec<_>>();
    let mut worst = [0f64; 5];
    for (file, bytes) in &want {
        let (a, b) = (comparable(bytes).1, comparable(&got[file]).1);
        for (l, (x, y)) in a.iter().zip(&b).enumerate() {
            let (x, y) = (floats(x), floats(y));
            // Relative RMS error of the level: ‖y − x‖ / ‖x‖.
            let num: f64 = x.iter().zip(&y).map(|(p, q)| (p - q) * (p - q)).sum();
            let den: f64 = x.iter().map(|p| p * p).sum();
            worst[l] = worst[l].max((num / den.max(1e-30)).sqrt());
        }
    }
    println!("lossy libx264 yuv420p crf 18: worst relative RMS error per level (sharp → blurred) {worst:?}");
    // The stated bound: 3 % at level 0 (the source itself, 32² faces:
    // chroma subsampling, quantisation), 2 % at the blurred levels.
    // Measured (ffmpeg 5.1, Debian 12): 1.46 % and ≤ 1.06 %.
    assert!(worst[0] < 0.03, "level 0: {worst:?}");
    assert!(worst[1..].iter().all(|&e| e < 0.02), "{worst:?}");
}

#[test]
fn killed_video_bake_resumes_to_the_same_bytes_and_a_re_encode_re_bakes() {
    if !have_ffmpeg() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let png = png_frames(tmp.path());
    let video = encode(&png, &tmp.path().join("shot.mkv"), &["-c:v", "ffv1"]);
    let reference = tmp.path().join("ref");
    let o = bake_seq(&video, &reference, &[]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let want = maps(&reference);
    assert_eq!(want.len(), 2 * FRAMES);

    let run = tmp.path().join("run");
    let mut child = bake_seq(&video, &run, &[]).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    while journal_lines(&run) < 2 {
        assert!(t0.elapsed() < Duration::from_secs(60), "bake-seq journalled nothing");
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done = journal_lines(&run);
    assert!((2..FRAMES).contains(&done), "the kill must land mid-video ({done} of {FRAMES} frames journalled)");
    let o = bake_seq(&video, &run, &[]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("{done} already done and verified")), "{}", stderr(&o));
    assert_eq!(maps(&run), want, "resumed outputs differ from an uninterrupted run");

    // The same pictures re-encoded (other bytes, other hash): every frame re-bakes, to the same maps.
    encode(&png, &video, &["-c:v", "ffv1", "-level", "1", "-g", "1"]);
    let o = bake_seq(&video, &run, &[]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("{FRAMES} frame(s) baked")), "{}", stderr(&o));
    assert_eq!(maps(&run), want);
}

#[test]
fn truncated_video_keeps_the_good_frames_and_names_the_failure() {
    if !have_ffmpeg() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let png = png_frames(tmp.path());
    let video = encode(&png, &tmp.path().join("cut.mkv"), &["-c:v", "ffv1"]);
    let reference = tmp.path().join("ref");
    assert!(bake_seq(&video, &reference, &[]).output().unwrap().status.success());
    let want = maps(&reference);
    let bytes = std::fs::read(&video).unwrap();
    std::fs::write(&video, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let out = tmp.path().join("out");
    let o = bake_seq(&video, &out, &[]).output().unwrap();
    let text = stderr(&o);
    assert!(!o.status.success(), "a truncated video must fail: {text}");
    assert!(text.contains("cut.mkv") && text.contains("truncated"), "{text}");
    let got = maps(&out);
    assert!(got.len() >= 2 && got.len() < want.len(), "{} maps kept: {text}", got.len());
    for (file, b) in &got {
        assert_eq!(b, &want[file], "{file}: a kept frame differs");
    }
    assert_eq!(journal_lines(&out), got.len() / 2);
}

#[test]
fn missing_ffmpeg_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let video = tmp.path().join("shot.mp4");
    std::fs::write(&video, b"not really").unwrap();
    let o = cmd(&["bake-seq", video.to_str().unwrap(), "-o", tmp.path().join("o").to_str().unwrap()])
        .env("MSENV_FFPROBE", "/nonexistent/ffprobe")
        .output()
        .unwrap();
    let text = stderr(&o);
    assert!(!o.status.success());
    assert!(text.contains("shot.mp4") && text.contains("not installed") && text.contains("apt-get install ffmpeg"), "{text}");
}

/// A 10-bit RGB video (FFV1 gbrp10le, codes 513/514/515, tagged PQ) is read
/// at 16 bits: neighbouring 10-bit codes stay apart, and the PQ tag gives
/// cd/m² / 203.
#[test]
fn ten_bit_pq_video_keeps_its_codes_and_its_transfer() {
    if !have_ffmpeg() {
        return;
    }
    use msenv_io::video::{DecodeOptions, Decoder, Transfer, probe};
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("ten.mkv");
    ffmpeg(&[
        "-f", "lavfi", "-i", "color=c=0x808080:s=64x32:r=10", "-frames:v", "3",
        "-vf", "format=gbrp10le,lutrgb=r=513:g=514:b=515", "-c:v", "ffv1",
        "-color_trc", "smpte2084", path.to_str().unwrap(),
    ]);
    let p = probe(&path, 1 << 20).unwrap();
    assert!(p.deep, "{}", p.describe());
    assert_eq!(p.color_transfer.as_deref(), Some("smpte2084"));
    assert_eq!(p.timestamps.len(), 3);
    let signal = |transfer: Option<Transfer>| {
        let mut d = Decoder::open(&p, &DecodeOptions { transfer, ..Default::default() }).unwrap();
        let im = d.next_frame().unwrap().unwrap();
        assert!(d.next_frame().unwrap().is_some() && d.next_frame().unwrap().is_some());
        assert!(d.next_frame().unwrap().is_none(), "three frames, then the end");
        im.get(10, 10)
    };
    let raw = signal(Some(Transfer::Linear));
    for (c, code) in raw.iter().zip([513.0f32, 514.0, 515.0]) {
        assert!((c - code / 1023.0).abs() < 2e-5, "{raw:?}: 10-bit code {code} not kept");
    }
    let pq = signal(None);
    for (l, s) in pq.iter().zip(raw) {
        assert!((l - Transfer::Pq.to_linear(s)).abs() < 1e-6, "{pq:?} vs {raw:?}");
    }
    // Signal ≈ 0.502: ≈ 95 cd/m², i.e. ≈ 0.47 of reference white.
    assert!((0.4..0.55).contains(&pq[1]), "{pq:?}");
}

#[test]
fn render_plays_a_video_like_its_png_frames() {
    if !have_ffmpeg() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let png = png_frames(tmp.path());
    let video = encode(&png, &tmp.path().join("shot.mkv"), &["-c:v", "ffv1"]);
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/bunny.toml");
    let render = |seq: &Path, out: &str, extra: &[&str]| {
        let pattern = tmp.path().join(out).join("%04d.png");
        let mut args = vec!["--threads", "1", "render", scene.to_str().unwrap(), "--width", "48", "--height", "36", "--layout", "cube", "--device", "cpu"];
        args.extend(["--sequence", seq.to_str().unwrap(), "-o", pattern.to_str().unwrap(), "--frames", "3..6"]);
        args.extend_from_slice(extra);
        cmd(&args).output().unwrap()
    };
    let o = render(&png, "from-png", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = render(&video, "from-video", &[]);
    let text = stderr(&o);
    assert!(o.status.success(), "{text}");
    // The video's own rate is the playback rate reported against.
    assert!(text.contains("3 frames of") && text.contains("runs at 10 fps"), "{text}");
    for n in 3..6 {
        let name = format!("{n:04}.png");
        let (a, b) = (std::fs::read(tmp.path().join("from-png").join(&name)).unwrap(), std::fs::read(tmp.path().join("from-video").join(&name)).unwrap());
        assert!(a == b, "{name}: the video's render differs from its PNG frame's");
    }
    assert_eq!(std::fs::read_dir(tmp.path().join("from-video")).unwrap().count(), 3);
    // From maps bake-seq made of the video: one image per selected frame,
    // nothing decoded (the background then comes from the map, so the
    // images differ from the live ones there).
    let maps = tmp.path().join("maps");
    assert!(bake_seq(&video, &maps, &["--layout", "cube", "--frames", "3..6"]).output().unwrap().status.success());
    let o = render(&video, "from-maps", &["--maps", maps.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_dir(tmp.path().join("from-maps")).unwrap().count(), 3);
    // A truncated video: the frames before the cut are rendered, the failure named.
    let bytes = std::fs::read(&video).unwrap();
    std::fs::write(&video, &bytes[..bytes.len() * 4 / 10]).unwrap();
    let pattern = tmp.path().join("cut").join("%04d.png");
    let o = cmd(&["--threads", "1", "render", scene.to_str().unwrap(), "--width", "48", "--height", "36", "--layout", "cube", "--device", "cpu", "--sequence", video.to_str().unwrap(), "-o", pattern.to_str().unwrap()])
        .output()
        .unwrap();
    let text = stderr(&o);
    assert!(!o.status.success() && text.contains("shot.mkv") && text.contains("rendered"), "{text}");
}

#[test]
fn synth_seq_writes_a_pq_video_that_reads_back_as_its_frames() {
    if !have_ffmpeg() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    // A panorama within PQ's range (0.02 … 8, plus a light of 20× its mean
    // luminance): nothing clips, so the video holds every frame up to the
    // PQ code's 16-bit quantisation.
    let pano = tmp.path().join("pano.exr");
    let im = msenv_core::image::Image::from_fn(128, 64, |x, y| {
        let t = x as f32 / 127.0;
        let u = y as f32 / 63.0;
        [0.02 + 8.0 * t * (1.0 - u), 0.5 + 2.0 * u, 0.1 + 3.0 * t * u]
    });
    msenv_io::save::write_exr(&pano, &im).unwrap();
    let common = ["--size", "128x64", "--frames", "6", "--light-gain", "20"];
    let exr = tmp.path().join("exr/%04d.exr");
    let mut args = vec!["synth-seq", pano.to_str().unwrap(), "-o", exr.to_str().unwrap()];
    args.extend(common);
    assert!(cmd(&args).output().unwrap().status.success());
    let video = tmp.path().join("shot.mkv");
    let mut args = vec!["synth-seq", pano.to_str().unwrap(), "-o", video.to_str().unwrap(), "--fps", "12"];
    args.extend(common);
    let o = cmd(&args).output().unwrap();
    let text = stderr(&o);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("PQ video at 12 fps") && text.contains("; 0 value(s) above"), "{text}");
    let probe = msenv_io::video::probe(&video, 1 << 24).unwrap();
    assert_eq!(probe.color_transfer.as_deref(), Some("smpte2084"));
    assert_eq!(probe.timestamps.len(), 6);
    let mut dec = msenv_io::video::Decoder::open(&probe, &Default::default()).unwrap();
    let mut worst = 0f64;
    for i in 0..6 {
        let got = dec.next_frame().unwrap().unwrap();
        let want = msenv_io::load::load_image(&tmp.path().join(format!("exr/{i:04}.exr")), 1 << 24).unwrap();
        for (p, q) in got.data.iter().zip(&want.data) {
            for c in 0..3 {
                let (a, b) = (p[c] as f64, q[c] as f64);
                worst = worst.max((a - b).abs() / (b + 1e-3));
            }
        }
    }
    assert!(dec.next_frame().unwrap().is_none());
    // PQ's 16-bit code steps: measured 1.1e-4 relative at worst over this range.
    println!("synth-seq → FFV1 16-bit PQ → decode: worst relative error {worst:.2e}");
    assert!(worst < 1e-3, "{worst}");
    // H.265 10-bit 4:2:0 (lossy): each frame's mean colour within 3 % of its
    // EXR frame's (measured ≤ 1.8 %; a BT.601/BT.709 matrix mix-up, which
    // this guards against, shifts the channels by 4.5–7 %).
    let encoders = Command::new("ffmpeg").args(["-hide_banner", "-encoders"]).output().unwrap();
    if String::from_utf8_lossy(&encoders.stdout).contains("libx265") {
        let mp4 = tmp.path().join("shot.mp4");
        let mut args = vec!["synth-seq", pano.to_str().unwrap(), "-o", mp4.to_str().unwrap()];
        args.extend(common);
        let o = cmd(&args).output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let probe = msenv_io::video::probe(&mp4, 1 << 24).unwrap();
        let mut dec = msenv_io::video::Decoder::open(&probe, &Default::default()).unwrap();
        let mean = |im: &msenv_core::image::Image| -> [f64; 3] {
            let mut m = [0f64; 3];
            for p in &im.data {
                for c in 0..3 {
                    m[c] += p[c] as f64 / im.data.len() as f64;
                }
            }
            m
        };
        for i in 0..6 {
            let got = mean(&dec.next_frame().unwrap().unwrap());
            let want = mean(&msenv_io::load::load_image(&tmp.path().join(format!("exr/{i:04}.exr")), 1 << 24).unwrap());
            for c in 0..3 {
                assert!((got[c] / want[c] - 1.0).abs() < 0.03, "frame {i} channel {c}: {} vs {}", got[c], want[c]);
            }
        }
    } else {
        println!("SKIPPED (H.265 part): this ffmpeg has no libx265");
    }
    // An output that is neither a pattern nor a video is refused by name.
    let o = cmd(&["synth-seq", "-o", tmp.path().join("shot.gif").to_str().unwrap()]).output().unwrap();
    assert!(!o.status.success() && stderr(&o).contains("shot.gif"), "{}", stderr(&o));
}

#[test]
fn bake_and_info_take_a_video_too() {
    if !have_ffmpeg() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let video = tmp.path().join("shot.mkv");
    let o = cmd(&["synth-seq", "--size", "64x32", "--frames", "3", "-o", video.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = cmd(&["info", video.to_str().unwrap()]).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success() && text.contains("video, ffv1 64×32") && text.contains("3 frame(s)") && text.contains("smpte2084"), "{text}{}", stderr(&o));
    // `bake` of a video is bake-seq's: one map per frame into -o.
    let out = tmp.path().join("maps");
    let o = cmd(&["bake", video.to_str().unwrap(), "-o", out.to_str().unwrap(), "--layout", "cube", "--size", "16", "--levels", "3"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(maps(&out).keys().cloned().collect::<Vec<_>>(), ["0000.cube.ktx2", "0001.cube.ktx2", "0002.cube.ktx2"]);
    let o = cmd(&["bake", video.to_str().unwrap()]).output().unwrap();
    assert!(!o.status.success() && stderr(&o).contains("output directory"), "{}", stderr(&o));
}

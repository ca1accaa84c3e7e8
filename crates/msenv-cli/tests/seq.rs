//! Sequences end to end: synth-seq, bake-seq killed and resumed, shards,
//! bad frames.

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

fn msenv(args: &[&str]) -> Output {
    cmd(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Small frames and maps; one thread, one frame at a time, so a frame takes
/// long enough (tens of ms) for a kill to land mid-sequence.
const BAKE: &[&str] = &["--threads", "1", "--cube-size", "32", "--levels", "5", "--volume-size", "24", "--jobs", "1"];

fn bake_seq(pattern: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut args: Vec<&str> = vec![BAKE[0], BAKE[1], "bake-seq", pattern.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(&BAKE[2..]);
    args.extend_from_slice(extra);
    cmd(&args)
}

fn synth(dir: &Path) -> PathBuf {
    let pattern = dir.join("in/%04d.exr");
    let o = msenv(&["synth-seq", "--size", "256x128", "--frames", &FRAMES.to_string(), "-o", pattern.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    pattern
}

/// Every map in `dir`, by name.
fn maps(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".ktx2"))
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect()
}

fn journal_lines(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("manifest.jsonl")).map(|t| t.lines().filter(|l| l.ends_with('}')).count()).unwrap_or(0)
}

fn summary_frames(dir: &Path) -> usize {
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["frames_total"].as_u64().unwrap() as usize, FRAMES);
    v["frames"].as_array().unwrap().len()
}

#[test]
fn killed_bake_seq_resumes_to_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let pattern = synth(tmp.path());
    assert_eq!(std::fs::read_dir(tmp.path().join("in")).unwrap().count(), FRAMES);

    // Uninterrupted.
    let reference = tmp.path().join("ref");
    let o = bake_seq(&pattern, &reference, &[]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let want = maps(&reference);
    assert_eq!(want.len(), 2 * FRAMES);
    assert_eq!(summary_frames(&reference), FRAMES);

    // Killed (SIGKILL) once two frames are journalled, then run again.
    let run = tmp.path().join("run");
    let mut child = bake_seq(&pattern, &run, &[]).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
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
    assert!((2..FRAMES).contains(&done), "the kill must land mid-sequence ({done} of {FRAMES} frames journalled)");

    let o = bake_seq(&pattern, &run, &[]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stderr(&o);
    assert!(text.contains(&format!("{done} already done and verified")), "{text}");
    assert_eq!(maps(&run), want, "resumed outputs differ from an uninterrupted run");
    assert_eq!(summary_frames(&run), FRAMES);
    let leftovers: Vec<_> = std::fs::read_dir(&run).unwrap().flatten().filter(|e| e.file_name().to_string_lossy().ends_with(".tmp")).collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");

    // A third run bakes nothing; a damaged map is found and re-baked, alone.
    let o = bake_seq(&pattern, &run, &[]).output().unwrap();
    assert!(stderr(&o).contains("0 frame(s) baked in") && stderr(&o).contains(&format!("{FRAMES} already done")), "{}", stderr(&o));
    let victim = run.join("0005.cube.ktx2");
    let mut bytes = std::fs::read(&victim).unwrap();
    let n = bytes.len();
    bytes[n - 7] ^= 0x40;
    std::fs::write(&victim, &bytes).unwrap();
    let o = bake_seq(&pattern, &run, &[]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 frame(s) baked"), "{}", stderr(&o));
    assert_eq!(maps(&run), want);

    // Other options are another bake: nothing is skipped.
    let o = bake_seq(&pattern, &run, &["--quality", "draft"]).output().unwrap();
    assert!(stderr(&o).contains(&format!("{FRAMES} frame(s) baked")), "{}", stderr(&o));
}

#[test]
fn shards_split_the_sequence_and_together_make_the_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let pattern = synth(tmp.path());
    let reference = tmp.path().join("ref");
    assert!(bake_seq(&pattern, &reference, &["--layout", "cube"]).output().unwrap().status.success());
    let out = tmp.path().join("sharded");
    // Shard 0 by its index, shard 1 as a Kubernetes Indexed Job would run it.
    let o = bake_seq(&pattern, &out, &["--layout", "cube", "--shard", "0/2"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(maps(&out).len(), FRAMES / 2);
    assert!(out.join("manifest.shard-0-of-2.jsonl").exists());
    let o = bake_seq(&pattern, &out, &["--layout", "cube", "--shard", "auto/2"]).env("JOB_COMPLETION_INDEX", "1").output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("manifest.shard-1-of-2.jsonl").exists());
    assert_eq!(maps(&out), maps(&reference));
    assert_eq!(summary_frames(&out), FRAMES);
    // The same sequence as a glob and as a directory: nothing left to do.
    for spec in [tmp.path().join("in/*.exr"), tmp.path().join("in")] {
        let o = bake_seq(&spec, &out, &["--layout", "cube"]).output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains(&format!("{FRAMES} already done")), "{}", stderr(&o));
    }
    // Deterministic whatever the thread count: two threads, two frames at a time.
    let threads = tmp.path().join("threads");
    let o = cmd(&["--threads", "2", "bake-seq", pattern.to_str().unwrap(), "-o", threads.to_str().unwrap(), "--layout", "cube", "--cube-size", "32", "--levels", "5", "--jobs", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(maps(&threads), maps(&reference), "maps depend on the thread count");
    let o = bake_seq(&pattern, &out, &["--shard", "2/2"]).output().unwrap();
    assert!(!o.status.success() && stderr(&o).contains("not below"), "{}", stderr(&o));
    let o = bake_seq(&pattern, &out, &["--shard", "auto/2"]).output().unwrap();
    assert!(!o.status.success() && stderr(&o).contains("SLURM_ARRAY_TASK_ID"), "{}", stderr(&o));
}

#[test]
fn a_bad_frame_is_reported_by_name_and_the_others_are_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let pattern = synth(tmp.path());
    let bad = tmp.path().join("in/0004.exr");
    let bytes = std::fs::read(&bad).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 3]).unwrap();
    let out = tmp.path().join("out");
    let o = bake_seq(&pattern, &out, &["--layout", "cube"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let text = stderr(&o);
    assert!(text.contains("0004.exr") && text.contains("1 of 12 frame(s) failed"), "{text}");
    assert!(!text.contains("panicked"), "{text}");
    let got = maps(&out);
    assert_eq!(got.len(), FRAMES - 1);
    assert!(!got.contains_key("0004.cube.ktx2"));
    assert_eq!(summary_frames(&out), FRAMES - 1);
    // Repaired, a second run bakes only that frame.
    std::fs::write(&bad, &bytes).unwrap();
    let o = bake_seq(&pattern, &out, &["--layout", "cube"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 frame(s) baked"), "{}", stderr(&o));
    assert_eq!(summary_frames(&out), FRAMES);
    // Broken again after it was baked: its old journal entry no longer counts.
    std::fs::write(&bad, &bytes[..bytes.len() / 3]).unwrap();
    let o = bake_seq(&pattern, &out, &["--layout", "cube"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(summary_frames(&out), FRAMES - 1);
}

#[test]
fn synth_seq_rejects_bad_arguments() {
    let tmp = tempfile::tempdir().unwrap();
    let o = msenv(&["synth-seq", "-o", tmp.path().join("plain.exr").to_str().unwrap(), "--frames", "2"]);
    assert!(!o.status.success() && stderr(&o).contains("frame pattern"), "{}", stderr(&o));
    let o = msenv(&["synth-seq", "-o", tmp.path().join("%04d.png").to_str().unwrap(), "--frames", "2"]);
    assert!(!o.status.success() && stderr(&o).contains("OpenEXR"), "{}", stderr(&o));
    let o = msenv(&["synth-seq", "-o", tmp.path().join("%04d.exr").to_str().unwrap(), "--frames", "0"]);
    assert!(!o.status.success(), "{}", stderr(&o));
    let o = msenv(&["bake-seq", tmp.path().join("none/%04d.exr").to_str().unwrap(), "-o", tmp.path().join("o").to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("none"), "{}", stderr(&o));
}

#[test]
fn render_plays_a_sequence_live_and_from_baked_maps() {
    let tmp = tempfile::tempdir().unwrap();
    let pattern = synth(tmp.path());
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/bunny.toml");
    let maps = tmp.path().join("maps");
    assert!(bake_seq(&pattern, &maps, &["--layout", "cube"]).output().unwrap().status.success());
    for (dir, extra) in [("live", vec![]), ("baked", vec!["--maps", maps.to_str().unwrap()])] {
        let out = tmp.path().join(dir).join("%04d.png");
        let mut args = vec!["render", scene.to_str().unwrap(), "--width", "64", "--height", "48", "--layout", "cube"];
        args.extend(["--device", "cpu", "--sequence", pattern.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        args.extend(extra.iter().copied());
        // The maps were baked with --cube-size 32: render reads what is there.
        let o = msenv(&args);
        assert!(o.status.success(), "{dir}: {}", stderr(&o));
        assert!(stderr(&o).contains("fps"), "{}", stderr(&o));
        let n = std::fs::read_dir(tmp.path().join(dir)).unwrap().count();
        assert_eq!(n, FRAMES, "{dir}: {n} images");
    }
    let o = msenv(&["render", scene.to_str().unwrap(), "--sequence", pattern.to_str().unwrap(), "-o", tmp.path().join("one.png").to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("pattern"), "{}", stderr(&o));
    let o = msenv(&["render", scene.to_str().unwrap(), "--maps", maps.to_str().unwrap(), "-o", tmp.path().join("one.png").to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("--sequence"), "{}", stderr(&o));
}

#[test]
fn bake_and_info_take_a_sequence_too() {
    let tmp = tempfile::tempdir().unwrap();
    let pattern = synth(tmp.path());
    let out = tmp.path().join("maps");
    let o = msenv(&["bake", tmp.path().join("in/*.exr").to_str().unwrap(), "-o", out.to_str().unwrap(), "--layout", "cube", "--cube-size", "16", "--levels", "4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(maps(&out).len(), FRAMES);
    assert_eq!(summary_frames(&out), FRAMES);
    let o = msenv(&["bake", pattern.to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("output directory"), "{}", stderr(&o));
    let o = msenv(&["info", pattern.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains(&format!("sequence of {FRAMES} frame(s), numbers 0 … {}", FRAMES - 1)) && text.contains("256×128"), "{text}");
}

/// Starts bake-seq and waits until it has journalled `frames` frames.
fn started(pattern: &Path, out: &Path, frames: usize) -> std::process::Child {
    let mut child = bake_seq(pattern, out, &[]).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let t0 = Instant::now();
    while journal_lines(out) < frames {
        assert!(t0.elapsed() < Duration::from_secs(60), "bake-seq journalled nothing");
        assert!(child.try_wait().unwrap().is_none(), "bake-seq ended before journalling {frames} frame(s)");
        std::thread::sleep(Duration::from_millis(2));
    }
    child
}

/// Two bake-seq on one output folder and shard: the second refuses, naming
/// the first (its pid), while the first runs on; with --wait it waits and
/// then finds every frame done. Nothing is written twice.
#[test]
fn a_second_bake_seq_on_the_same_output_and_shard_refuses_or_waits() {
    let tmp = tempfile::tempdir().unwrap();
    let pattern = synth(tmp.path());
    let out = tmp.path().join("out");
    let mut first = started(&pattern, &out, 1);
    let o = bake_seq(&pattern, &out, &[]).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("another msenv bake-seq") && stderr(&o).contains(&format!("pid {}", first.id())), "{}", stderr(&o));
    // With --wait (started while the first has most frames to go) it waits.
    let waiter = bake_seq(&pattern, &out, &["--wait"]).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    // Another shard of the same folder is not blocked by it.
    let o = bake_seq(&pattern, &out, &["--shard", "1/2"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(first.wait().unwrap().success());
    let waited = waiter.wait_with_output().unwrap();
    assert!(waited.status.success(), "{}", stderr(&waited));
    assert!(stderr(&waited).contains("waiting for the other bake-seq"), "{}", stderr(&waited));
    assert!(stderr(&waited).contains("0 frame(s) baked in"), "{}", stderr(&waited));
    // One journal line per frame: no frame of the unsharded journal was baked twice.
    assert_eq!(journal_lines(&out), FRAMES);
}

/// SIGTERM (and SIGINT): the frames in flight finish and are journalled, no
/// new frame starts, the exit status is 128 + the signal; the next run
/// resumes to the bytes of an uninterrupted one. A second signal ends the
/// process at once.
#[cfg(unix)]
#[test]
fn sigterm_stops_bake_seq_cleanly_and_the_run_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let pattern = synth(tmp.path());
    let reference = tmp.path().join("ref");
    assert!(bake_seq(&pattern, &reference, &[]).output().unwrap().status.success());
    let want = maps(&reference);
    for (sig, name) in [(libc::SIGTERM, "TERM"), (libc::SIGINT, "INT")] {
        let run = tmp.path().join(format!("run-{name}"));
        let child = started(&pattern, &run, 2);
        // SAFETY: signalling our own child process.
        unsafe { libc::kill(child.id() as i32, sig) };
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(128 + sig), "SIG{name}: {}", stderr(&o));
        assert!(stderr(&o).contains("not started") && stderr(&o).contains("run the same command again"), "{}", stderr(&o));
        let done = journal_lines(&run);
        assert!((2..FRAMES).contains(&done), "SIG{name}: {done} frames journalled");
        let leftovers: Vec<_> = std::fs::read_dir(&run).unwrap().flatten().filter(|e| e.file_name().to_string_lossy().ends_with(".tmp")).collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
        let o = bake_seq(&pattern, &run, &[]).output().unwrap();
        assert!(o.status.success() && stderr(&o).contains(&format!("{done} already done and verified")), "{}", stderr(&o));
        assert_eq!(maps(&run), want, "SIG{name}: resumed outputs differ");
    }
    // Two signals: the second ends the process at once.
    let run = tmp.path().join("run-twice");
    let child = started(&pattern, &run, 1);
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(128 + libc::SIGTERM), "{}", stderr(&o));
    let o = bake_seq(&pattern, &run, &[]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(maps(&run), want);
}

/// `bake-seq --lobe ggx --layout both`: each frame's chain and volume, the
/// journal's outputs, and a second run that verifies and skips every frame.
#[test]
fn bake_seq_bakes_microfacet_maps_resumably() {
    let tmp = tempfile::tempdir().unwrap();
    let pattern = synth(tmp.path());
    let out = tmp.path().join("ggx");
    let args = ["bake-seq", pattern.to_str().unwrap(), "-o", out.to_str().unwrap(), "--lobe", "ggx", "--layout", "both", "--cube-size", "8", "--levels", "3", "--volume-size", "8"];
    let o = msenv(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let files = maps(&out);
    assert_eq!(files.len(), 2 * FRAMES, "{:?}", files.keys().collect::<Vec<_>>());
    assert!(files.contains_key("0000.ggx.ktx2") && files.contains_key("0000.ggx-volume.ktx2"));
    let (chain, _) = msenv_io::ktx2::read_ibl(&out.join("0003.ggx.ktx2")).unwrap();
    assert_eq!((chain.size, chain.levels.len()), (8, 3));
    let o = msenv(&args);
    assert!(o.status.success() && stderr(&o).contains(&format!("{FRAMES} already done and verified")), "{}", stderr(&o));
    assert_eq!(maps(&out), files);
}

/// A source frame that changes or disappears (issue 15). Each frame is read
/// once and the bytes hashed are the bytes baked (`manifest::read_frame`),
/// so a journal entry always describes what was baked; a frame rewritten
/// after its bake is baked again on the next run (its maps then equal a
/// bake of the new file), the others are verified and kept; a frame that
/// disappears is no longer part of the sequence: the run bakes nothing,
/// keeps every other frame and its summary lists the frames present.
#[test]
fn a_changed_frame_is_baked_again_and_a_vanished_one_drops_out() {
    let tmp = tempfile::tempdir().unwrap();
    let pattern = synth(tmp.path());
    let out = tmp.path().join("maps");
    let o = bake_seq(&pattern, &out, &[]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let first = maps(&out);
    // Frame 3 becomes frame 5's picture.
    let dir = pattern.parent().unwrap();
    std::fs::copy(dir.join("0005.exr"), dir.join("0003.exr")).unwrap();
    let o = bake_seq(&pattern, &out, &[]).output().unwrap();
    let e = stderr(&o);
    assert!(o.status.success() && e.contains("1 frame(s) baked") && e.contains(&format!("{} already done and verified", FRAMES - 1)), "{e}");
    let second = maps(&out);
    for (name, bytes) in &first {
        if name.starts_with("0003.") {
            assert_ne!(&second[name], bytes, "{name} was baked again");
        } else {
            assert_eq!(&second[name], bytes, "{name} kept");
        }
    }
    // The new 0003 maps are what a fresh bake of the new file gives.
    let alone = tmp.path().join("alone");
    std::fs::create_dir_all(alone.join("in")).unwrap();
    std::fs::copy(dir.join("0003.exr"), alone.join("in/0003.exr")).unwrap();
    let o = bake_seq(&alone.join("in/%04d.exr"), &alone.join("maps"), &[]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    for (name, bytes) in maps(&alone.join("maps")) {
        assert_eq!(second[&name], bytes, "{name}");
    }
    // Frame 7 vanishes: nothing is baked, the rest is verified, the summary lists 11 frames.
    std::fs::remove_file(dir.join("0007.exr")).unwrap();
    let o = bake_seq(&pattern, &out, &[]).output().unwrap();
    let e = stderr(&o);
    assert!(o.status.success() && e.contains("0 frame(s) baked") && e.contains(&format!("{} already done and verified", FRAMES - 1)), "{e}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!((v["frames_total"].as_u64(), v["frames"].as_array().map(Vec::len)), (Some(FRAMES as u64 - 1), Some(FRAMES - 1)), "{v}");
    assert_eq!(maps(&out), second, "no map is removed or rewritten");
}

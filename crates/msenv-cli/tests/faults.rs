//! Faults of long work, end to end: a full disk (a small tmpfs the test
//! mounts) under bake, render and bake-seq — a clear error naming the file,
//! no partial and no temporary file left, and bake-seq resuming to the bytes
//! of an undisturbed run once there is room again. Mounting needs root (CI
//! runs as root): elsewhere the test says SKIPPED, unless
//! MSENV_REQUIRE_TMPFS=1, where that fails.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn msenv(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_msenv")).args(args).env("MSENV_NO_PROGRESS", "1").output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A tmpfs of `kib` KiB mounted at `dir`, unmounted on drop.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, kib: usize) -> Option<Tmpfs> {
        std::fs::create_dir_all(dir).unwrap();
        let ok = Command::new("mount").args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs", dir.to_str().unwrap()]).output().map(|o| o.status.success()).unwrap_or(false);
        if ok {
            return Some(Tmpfs(dir.to_path_buf()));
        }
        assert!(!std::env::var("MSENV_REQUIRE_TMPFS").is_ok_and(|v| v == "1"), "MSENV_REQUIRE_TMPFS=1 but a tmpfs cannot be mounted (not root?)");
        eprintln!("SKIPPED: cannot mount a tmpfs here (not root?): the full-disk tests need one");
        None
    }
    fn resize(&self, kib: usize) {
        let o = Command::new("mount").args(["-o", &format!("remount,size={kib}k"), self.0.to_str().unwrap()]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).output();
    }
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

fn maps(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".ktx2"))
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect()
}

#[test]
fn a_full_disk_fails_clearly_leaves_nothing_and_bake_seq_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let full = tmp.path().join("full");
    let Some(disk) = Tmpfs::mount(&full, 512) else { return };

    // bake: a 256² cube chain (4 MiB) into 512 KiB.
    let out = full.join("big.ktx2");
    let o = msenv(&["bake", "-o", out.to_str().unwrap(), "--layout", "cube"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("big.ktx2") && stderr(&o).contains("No space left"), "{}", stderr(&o));
    assert!(files(&full).is_empty(), "left behind: {:?}", files(&full));

    // render: a 1024×768 linear EXR.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/bunny.toml");
    let o = msenv(&["render", scene.to_str().unwrap(), "--device", "cpu", "--width", "1024", "--height", "768", "--samples", "1", "-o", full.join("r.exr").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("r.exr") && stderr(&o).contains("No space left"), "{}", stderr(&o));
    assert!(files(&full).is_empty(), "left behind: {:?}", files(&full));

    // bake-seq: frames of ~170 KiB of maps each; the disk fills after a few.
    let pattern = tmp.path().join("in/%04d.exr");
    let o = msenv(&["synth-seq", "--size", "256x128", "--frames", "8", "-o", pattern.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bake = ["--cube-size", "32", "--levels", "5", "--volume-size", "24", "--jobs", "1"];
    let reference = tmp.path().join("ref");
    let mut args = vec!["bake-seq", pattern.to_str().unwrap(), "-o", reference.to_str().unwrap()];
    args.extend(bake);
    assert!(msenv(&args).status.success());
    let want = maps(&reference);
    let seq_out = full.join("maps");
    let mut args = vec!["bake-seq", pattern.to_str().unwrap(), "-o", seq_out.to_str().unwrap()];
    args.extend(bake);
    let o = msenv(&args);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("No space left") && stderr(&o).contains("frame(s) failed"), "{}", stderr(&o));
    let left = files(&seq_out);
    assert!(left.iter().all(|f| !f.ends_with(".tmp")), "temporary files left: {left:?}");
    let partial = maps(&seq_out);
    assert!(partial.len() < want.len(), "the disk should have filled: {} maps", partial.len());
    for (name, bytes) in &partial {
        assert_eq!(Some(bytes), want.get(name), "{name}: a map on the full disk is not whole");
    }
    // Room again: the same command resumes to the bytes of the undisturbed run.
    disk.resize(8192);
    let o = msenv(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(maps(&seq_out), want, "resumed outputs differ");
}

/// An output path that is a directory, and a read-only output folder (a
/// read-only tmpfs): clear errors naming the path, nothing written, and the
/// directory left as it was.
#[test]
fn outputs_that_cannot_be_written_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let dir_out = tmp.path().join("a.ktx2");
    std::fs::create_dir(&dir_out).unwrap();
    let o = msenv(&["bake", "-o", dir_out.to_str().unwrap(), "--layout", "cube", "--size", "16", "--levels", "3"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("a.ktx2") && stderr(&o).to_lowercase().contains("directory"), "{}", stderr(&o));
    assert!(dir_out.is_dir() && files(&dir_out).is_empty());
    let ro = tmp.path().join("ro");
    std::fs::create_dir_all(&ro).unwrap();
    let ok = Command::new("mount").args(["-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", ro.to_str().unwrap()]).output().map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        assert!(!std::env::var("MSENV_REQUIRE_TMPFS").is_ok_and(|v| v == "1"), "MSENV_REQUIRE_TMPFS=1 but a tmpfs cannot be mounted");
        eprintln!("SKIPPED: cannot mount a read-only tmpfs here (not root?)");
        return;
    }
    let _guard = Tmpfs(ro.clone());
    let o = msenv(&["bake", "-o", ro.join("m.ktx2").to_str().unwrap(), "--layout", "cube", "--size", "16", "--levels", "3"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("m.ktx2") && stderr(&o).contains("Read-only"), "{}", stderr(&o));
    let pattern = tmp.path().join("in/%04d.exr");
    assert!(msenv(&["synth-seq", "--size", "64x32", "--frames", "2", "-o", pattern.to_str().unwrap()]).status.success());
    let o = msenv(&["bake-seq", pattern.to_str().unwrap(), "-o", ro.join("maps").to_str().unwrap(), "--cube-size", "16", "--levels", "3", "--volume-size", "8"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("maps") && stderr(&o).contains("Read-only"), "{}", stderr(&o));
}

/// A journal line damaged in the middle of the journal (not only a torn last
/// line): it is counted and ignored, the frames the other lines record stay
/// verified, and only the frame whose line was lost is re-baked.
#[test]
fn a_corrupt_journal_line_in_the_middle_loses_one_frame_at_most() {
    let tmp = tempfile::tempdir().unwrap();
    let pattern = tmp.path().join("in/%04d.exr");
    assert!(msenv(&["synth-seq", "--size", "64x32", "--frames", "5", "-o", pattern.to_str().unwrap()]).status.success());
    let out = tmp.path().join("maps");
    let args = ["bake-seq", pattern.to_str().unwrap(), "-o", out.to_str().unwrap(), "--cube-size", "16", "--levels", "3", "--volume-size", "8", "--jobs", "1"];
    assert!(msenv(&args).status.success());
    let want = maps(&out);
    let journal = out.join("manifest.jsonl");
    let text = std::fs::read_to_string(&journal).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    assert_eq!(lines.len(), 5);
    lines[2] = lines[2][..lines[2].len() / 2].to_string() + "\u{0}garbage";
    std::fs::write(&journal, lines.join("\n") + "\n").unwrap();
    let o = msenv(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 unreadable manifest line"), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 frame(s) baked") && stderr(&o).contains("4 already done and verified"), "{}", stderr(&o));
    assert_eq!(maps(&out), want);
}

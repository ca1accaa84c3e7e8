//! The manifest of a sequence bake: one JSON line per finished frame (frame,
//! source, size, checksums, outputs), appended and fsynced after the frame's
//! maps are in place. A run that is killed (even `kill -9`) leaves at worst a
//! torn last line, which is ignored; a frame is only skipped on a later run
//! when its entry parses, its options match, its source is unchanged and
//! every output re-hashes to the recorded checksum.
//!
//! Each shard appends to its own journal (`manifest.jsonl`, or
//! `manifest.shard-I-of-N.jsonl`), so shards on different machines never
//! write the same file; readers take the union of all of them. `manifest.json`
//! is the summary: every verified frame, rewritten atomically at the end of a run.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// File name inside the output directory.
    pub file: String,
    pub bytes: u64,
    pub sha256: String,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    pub frame: u64,
    pub source: String,
    pub source_bytes: u64,
    pub source_sha256: String,
    /// Fingerprint of every option that changes the output bytes.
    pub options: String,
    pub outputs: Vec<Output>,
}

/// The summary `manifest.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    pub msenv: String,
    pub sequence: String,
    pub options: String,
    pub options_text: String,
    pub frames_total: usize,
    pub frames: Vec<Entry>,
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// The largest frame file `read_frame` reads into memory (a 16K lat-long
/// as uncompressed 32-bit RGBA EXR is 2 GiB).
pub const MAX_FRAME_FILE: u64 = 4 << 30;

/// A frame file's bytes, read once, with their size and SHA-256: what is
/// hashed is what is decoded (`load_environment_bytes`), so a frame rewritten
/// while it is baked is journalled with the hash of what was baked (the next
/// run sees the new hash and bakes it again), and one that vanishes after the
/// read is baked from what was read. Bounded by [`MAX_FRAME_FILE`] before
/// anything is read.
pub fn read_frame(path: &Path) -> Result<(Vec<u8>, u64, String)> {
    let len = std::fs::metadata(path).map_err(|e| Error::file(path, format!("cannot open: {e}")))?.len();
    if len > MAX_FRAME_FILE {
        return Err(Error::file(path, format!("a {:.1} GiB frame file: more than the {} GiB a frame may be", len as f64 / (1u64 << 30) as f64, MAX_FRAME_FILE >> 30)));
    }
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    let n = bytes.len() as u64;
    let sha = sha256_hex(&bytes);
    Ok((bytes, n, sha))
}

/// Size and SHA-256 of a file, streamed.
pub fn sha256_file(path: &Path) -> Result<(u64, String)> {
    let mut f = std::fs::File::open(path).map_err(|e| Error::file(path, format!("cannot open: {e}")))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0u64;
    loop {
        let k = f.read(&mut buf).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
        n += k as u64;
    }
    Ok((n, hex(&h.finalize())))
}

/// The journal file name of shard `index` of `count` (unsharded: `manifest.jsonl`).
pub fn journal_name(shard: Option<(usize, usize)>) -> String {
    match shard {
        Some((i, n)) if n > 1 => format!("manifest.shard-{i}-of-{n}.jsonl"),
        _ => "manifest.jsonl".into(),
    }
}

/// An append-only journal.
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

impl Journal {
    pub fn open(path: &Path) -> Result<Journal> {
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .read(true)
            .append(true)
            .open(path)
            .map_err(|e| Error::file(path, format!("cannot open the manifest: {e}")))?;
        // A torn last line (killed mid-append) must not swallow the next entry.
        let len = file.metadata().map_err(|e| Error::file(path, format!("cannot stat: {e}")))?.len();
        if len > 0 {
            let mut last = [0u8; 1];
            file.seek(SeekFrom::Start(len - 1)).and_then(|_| file.read_exact(&mut last)).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
            if last[0] != b'\n' {
                file.write_all(b"\n").map_err(|e| Error::file(path, format!("cannot write: {e}")))?;
            }
        }
        Ok(Journal { path: path.to_path_buf(), file: Mutex::new(file) })
    }

    /// Appends one entry as one line, and fsyncs.
    pub fn append(&self, e: &Entry) -> Result<()> {
        let mut line = serde_json::to_string(e).map_err(|err| Error::file(&self.path, format!("cannot encode: {err}")))?;
        line.push('\n');
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        f.write_all(line.as_bytes())
            .and_then(|_| f.sync_data())
            .map_err(|err| Error::file(&self.path, format!("cannot append to the manifest: {err}")))
    }
}

/// Every entry of every journal in `dir` (later lines win per frame), and how
/// many lines could not be parsed (torn by a kill, or edited).
pub fn read_journals(dir: &Path) -> (Vec<Entry>, usize) {
    let mut names: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("manifest") && n.ends_with(".jsonl"))
            })
            .collect(),
        Err(_) => return (vec![], 0),
    };
    names.sort();
    let mut by_frame = std::collections::BTreeMap::new();
    let mut bad = 0;
    for p in names {
        let Ok(text) = std::fs::read_to_string(&p) else { continue };
        for line in text.lines().filter(|l| !l.trim().is_empty()) {
            match serde_json::from_str::<Entry>(line) {
                Ok(e) => {
                    by_frame.insert((e.frame, e.options.clone()), e);
                }
                Err(_) => bad += 1,
            }
        }
    }
    (by_frame.into_values().collect(), bad)
}

/// Whether every output of `e` is in `dir` with the recorded size and checksum.
pub fn outputs_verified(dir: &Path, e: &Entry) -> bool {
    !e.outputs.is_empty()
        && e.outputs.iter().all(|o| {
            let p = dir.join(&o.file);
            std::fs::metadata(&p).is_ok_and(|m| m.len() == o.bytes)
                && sha256_file(&p).is_ok_and(|(n, h)| n == o.bytes && h == o.sha256)
        })
}

/// Writes `manifest.json` atomically.
pub fn write_summary(dir: &Path, s: &Summary) -> Result<()> {
    let path = dir.join("manifest.json");
    let text = serde_json::to_string_pretty(s).map_err(|e| Error::file(&path, format!("cannot encode: {e}")))?;
    crate::save::atomic_write(&path, text.as_bytes())
}

/// Removes temporary files an earlier, killed writer left for `file` in `dir`
/// (`.NAME.PID.tmp`, see `save`).
pub fn remove_stale_temps(dir: &Path, file: &str) {
    let prefix = format!(".{file}.");
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let n = e.file_name();
            let Some(n) = n.to_str() else { continue };
            if n.starts_with(&prefix) && n.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(frame: u64, file: &str, bytes: &[u8]) -> Entry {
        Entry {
            frame,
            source: format!("{frame}.hdr"),
            source_bytes: 1,
            source_sha256: "00".into(),
            options: "opt".into(),
            outputs: vec![Output { file: file.into(), bytes: bytes.len() as u64, sha256: sha256_hex(bytes) }],
        }
    }

    #[test]
    fn sha256_of_known_vector() {
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }

    #[test]
    fn torn_lines_are_ignored_and_do_not_swallow_the_next_entry() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(journal_name(None));
        std::fs::write(dir.path().join("a"), b"hello").unwrap();
        std::fs::write(dir.path().join("b"), b"world").unwrap();
        let j = Journal::open(&path).unwrap();
        j.append(&entry(1, "a", b"hello")).unwrap();
        drop(j);
        // A kill mid-append: half a line, no newline.
        let mut f = std::fs::OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(br#"{"frame":2,"sour"#).unwrap();
        drop(f);
        let j = Journal::open(&path).unwrap();
        j.append(&entry(3, "b", b"world")).unwrap();
        let (entries, bad) = read_journals(dir.path());
        assert_eq!(bad, 1);
        assert_eq!(entries.iter().map(|e| e.frame).collect::<Vec<_>>(), vec![1, 3]);
        assert!(entries.iter().all(|e| outputs_verified(dir.path(), e)));
        // A changed output fails verification.
        std::fs::write(dir.path().join("b"), b"World").unwrap();
        assert!(!outputs_verified(dir.path(), &entries[1]));
        std::fs::remove_file(dir.path().join("a")).unwrap();
        assert!(!outputs_verified(dir.path(), &entries[0]));
    }

    #[test]
    fn shard_journals_are_separate_files() {
        assert_eq!(journal_name(None), "manifest.jsonl");
        assert_eq!(journal_name(Some((0, 1))), "manifest.jsonl");
        assert_eq!(journal_name(Some((2, 8))), "manifest.shard-2-of-8.jsonl");
    }
}

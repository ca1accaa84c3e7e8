//! Frame sequences: a printf pattern (`frames/%04d.hdr`, or `frames/####.hdr`),
//! a glob (`frames/*.exr`), or a directory of images, resolved to numbered
//! frames in playback order.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Image extensions a directory sequence picks up.
pub const FRAME_EXTENSIONS: &[&str] = &["hdr", "exr", "png", "jpg", "jpeg"];

/// One frame of a sequence.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    /// The frame number: the pattern's number, else the last run of digits
    /// in the file name (when every frame has a distinct one), else the
    /// position in sorted order.
    pub number: u64,
    pub path: PathBuf,
}

/// A resolved sequence.
#[derive(Clone, Debug)]
pub struct Sequence {
    /// What the user gave.
    pub spec: String,
    pub frames: Vec<Frame>,
    /// Digits to print frame numbers with (the pattern's width, at least 4).
    pub digits: usize,
}

/// A parsed printf-style file name: `prefix%0Nd suffix` or `prefix###suffix`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pattern {
    pub dir: PathBuf,
    pub prefix: String,
    pub suffix: String,
    /// Zero-padded width (0: `%d`, any number of digits).
    pub width: usize,
}

impl Pattern {
    /// Parses the file-name part of `p`; None when it has no `%d`/`%0Nd`/`#`.
    /// The directory part must be literal.
    pub fn parse(p: &Path) -> Option<Pattern> {
        let name = p.file_name()?.to_str()?;
        let dir = p.parent().map(Path::to_path_buf).unwrap_or_default();
        if let Some(at) = name.find('%') {
            let rest = &name[at + 1..];
            let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
            let after = &rest[digits.len()..];
            if let Some(suffix) = after.strip_prefix('d') {
                let width = if digits.is_empty() { 0 } else { digits.parse().ok()? };
                if width > 18 || suffix.contains('%') {
                    return None;
                }
                return Some(Pattern { dir, prefix: name[..at].into(), suffix: suffix.into(), width });
            }
            return None;
        }
        let at = name.find('#')?;
        let width = name[at..].chars().take_while(|&c| c == '#').count();
        let suffix = &name[at + width..];
        if suffix.contains('#') {
            return None;
        }
        Some(Pattern { dir, prefix: name[..at].into(), suffix: suffix.into(), width })
    }

    /// The file name of frame `n`.
    pub fn format(&self, n: u64) -> PathBuf {
        self.dir.join(format!("{}{:0w$}{}", self.prefix, n, self.suffix, w = self.width))
    }

    /// The frame number of file name `name`, if it matches.
    pub fn matches(&self, name: &str) -> Option<u64> {
        let mid = name.strip_prefix(&self.prefix)?.strip_suffix(&self.suffix)?;
        if mid.is_empty() || !mid.bytes().all(|b| b.is_ascii_digit()) || mid.len() > 18 {
            return None;
        }
        // Zero-padded: exactly the width, unless the number needs more digits.
        if self.width > 0 && (mid.len() < self.width || (mid.len() > self.width && mid.starts_with('0'))) {
            return None;
        }
        if self.width == 0 && mid.len() > 1 && mid.starts_with('0') {
            return None;
        }
        mid.parse().ok()
    }
}

/// Whether `arg` names a sequence (pattern, glob or directory) rather than
/// one file.
pub fn is_sequence(arg: &Path) -> bool {
    arg.is_dir() || Pattern::parse(arg).is_some() || is_glob(arg)
}

fn is_glob(arg: &Path) -> bool {
    let s = arg.to_string_lossy();
    !arg.exists() && (s.contains('*') || s.contains('?') || s.contains('['))
}

/// Resolves a pattern, glob or directory to its frames, in playback order.
/// An error when nothing matches, naming what was searched.
pub fn resolve(arg: &Path) -> Result<Sequence> {
    let spec = arg.display().to_string();
    let (mut frames, digits) = if arg.is_dir() {
        let mut paths = vec![];
        let rd = std::fs::read_dir(arg).map_err(|e| Error::file(arg, format!("cannot list directory: {e}")))?;
        for entry in rd {
            let entry = entry.map_err(|e| Error::file(arg, format!("cannot list directory: {e}")))?;
            let p = entry.path();
            let ext = p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
            let hidden = p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with('.'));
            if p.is_file() && !hidden && ext.is_some_and(|e| FRAME_EXTENSIONS.contains(&e.as_str())) {
                paths.push(p);
            }
        }
        number_by_name(paths)
    } else if let Some(pat) = Pattern::parse(arg) {
        let dir = if pat.dir.as_os_str().is_empty() { Path::new(".") } else { pat.dir.as_path() };
        let rd = std::fs::read_dir(dir).map_err(|e| Error::file(dir, format!("cannot list the frame pattern's directory: {e}")))?;
        let mut frames = vec![];
        for entry in rd {
            let entry = entry.map_err(|e| Error::file(dir, format!("cannot list directory: {e}")))?;
            let name = entry.file_name();
            let Some(name) = name.to_str() else { continue };
            if let Some(n) = pat.matches(name) {
                frames.push(Frame { number: n, path: pat.dir.join(name) });
            }
        }
        (frames, pat.width.max(4))
    } else if is_glob(arg) {
        let paths: Vec<PathBuf> = glob::glob(&spec)
            .map_err(|e| Error::file(arg, format!("bad glob pattern: {e}")))?
            .filter_map(|r| r.ok())
            .filter(|p| p.is_file())
            .collect();
        number_by_name(paths)
    } else {
        return Err(Error::file(arg, "is not a frame pattern (%04d or ####), a glob or a directory"));
    };
    if frames.is_empty() {
        return Err(Error::file(arg, "no frames match"));
    }
    frames.sort_by(|a, b| a.number.cmp(&b.number).then_with(|| a.path.cmp(&b.path)));
    Ok(Sequence { spec, frames, digits })
}

/// Numbers files by the last digit run of their names when those are
/// distinct, else by sorted position.
fn number_by_name(mut paths: Vec<PathBuf>) -> (Vec<Frame>, usize) {
    paths.sort();
    let last_digits = |p: &PathBuf| -> Option<(u64, usize)> {
        let stem = p.file_stem()?.to_str()?;
        let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
        let start = stem[..end].rfind(|c: char| !c.is_ascii_digit()).map_or(0, |i| i + 1);
        let run = &stem[start..end];
        (run.len() <= 18).then(|| run.parse().ok().map(|n| (n, run.len()))).flatten()
    };
    let nums: Option<Vec<(u64, usize)>> = paths.iter().map(last_digits).collect();
    if let Some(nums) = nums {
        let mut seen: Vec<u64> = nums.iter().map(|n| n.0).collect();
        seen.sort_unstable();
        seen.dedup();
        if seen.len() == paths.len() {
            let digits = nums.iter().map(|n| n.1).max().unwrap_or(4).max(4);
            let frames = paths.into_iter().zip(nums).map(|(path, (number, _))| Frame { number, path }).collect();
            return (frames, digits);
        }
    }
    let frames = paths.into_iter().enumerate().map(|(i, path)| Frame { number: i as u64, path }).collect();
    (frames, 4)
}

/// Which frames shard `index` of `count` takes: a contiguous block of the
/// sequence, so shards together take every frame exactly once.
pub fn shard_range(len: usize, index: usize, count: usize) -> std::ops::Range<usize> {
    let count = count.max(1);
    (index * len / count)..((index + 1) * len / count)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_parse_format_and_match() {
        let p = Pattern::parse(Path::new("frames/shot_%04d.hdr")).unwrap();
        assert_eq!(p.prefix, "shot_");
        assert_eq!(p.suffix, ".hdr");
        assert_eq!(p.width, 4);
        assert_eq!(p.format(7), PathBuf::from("frames/shot_0007.hdr"));
        assert_eq!(p.matches("shot_0007.hdr"), Some(7));
        assert_eq!(p.matches("shot_12345.hdr"), Some(12345));
        assert_eq!(p.matches("shot_007.hdr"), None);
        assert_eq!(p.matches("shot_00007.hdr"), None);
        assert_eq!(p.matches("shot_0007.exr"), None);
        assert_eq!(p.matches("shot_.hdr"), None);
        let h = Pattern::parse(Path::new("x/####.exr")).unwrap();
        assert_eq!(h.width, 4);
        assert_eq!(h.format(3), PathBuf::from("x/0003.exr"));
        let d = Pattern::parse(Path::new("f%d.png")).unwrap();
        assert_eq!(d.width, 0);
        assert_eq!(d.matches("f10.png"), Some(10));
        assert_eq!(d.matches("f010.png"), None);
        assert!(Pattern::parse(Path::new("plain.hdr")).is_none());
        assert!(Pattern::parse(Path::new("bad%s.hdr")).is_none());
    }

    #[test]
    fn resolve_pattern_glob_and_directory_agree() {
        let dir = tempfile::tempdir().unwrap();
        for n in [3u64, 1, 2, 10] {
            std::fs::write(dir.path().join(format!("{n:04}.hdr")), b"x").unwrap();
        }
        std::fs::write(dir.path().join("notes.txt"), b"x").unwrap();
        std::fs::write(dir.path().join(".0005.hdr.1.tmp"), b"x").unwrap();
        let by_pattern = resolve(&dir.path().join("%04d.hdr")).unwrap();
        let by_glob = resolve(&dir.path().join("*.hdr")).unwrap();
        let by_dir = resolve(dir.path()).unwrap();
        let numbers = |s: &Sequence| s.frames.iter().map(|f| f.number).collect::<Vec<_>>();
        assert_eq!(numbers(&by_pattern), vec![1, 2, 3, 10]);
        assert_eq!(numbers(&by_glob), vec![1, 2, 3, 10]);
        assert_eq!(numbers(&by_dir), vec![1, 2, 3, 10]);
        assert_eq!(by_pattern.frames, by_dir.frames);
        let err = resolve(&dir.path().join("%04d.exr")).unwrap_err().to_string();
        assert!(err.contains("no frames match"), "{err}");
    }

    #[test]
    fn shards_cover_every_frame_once() {
        for len in [0usize, 1, 5, 17, 100] {
            for count in 1..7 {
                let mut all: Vec<usize> = (0..count).flat_map(|i| shard_range(len, i, count)).collect();
                all.sort_unstable();
                assert_eq!(all, (0..len).collect::<Vec<_>>(), "len {len} count {count}");
            }
        }
    }
}

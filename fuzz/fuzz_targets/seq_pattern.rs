//! The sequence pattern parser (`msenv_io::seq`): `Pattern::parse` of a
//! printf / `#` pattern, `format` and `matches` round-tripping, and
//! `resolve` of the name (pattern, glob or directory) inside a scratch
//! directory of frames. The input is split at the first NUL: a pattern, then
//! a file name to match.
#![no_main]
use libfuzzer_sys::fuzz_target;
use msenv_io::seq::{Pattern, resolve};
use std::path::Path;
use std::sync::OnceLock;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let (pat, name) = text.split_once('\0').unwrap_or((text, ""));
    if let Some(p) = Pattern::parse(Path::new(pat)) {
        let _ = p.matches(name);
        for n in [0u64, 7, 12345, 999_999_999_999_999_999] {
            let f = p.format(n);
            if let Some(file) = f.file_name().and_then(|s| s.to_str()) {
                if let Some(m) = p.matches(file) {
                    assert_eq!(m, n, "{pat:?}: {file:?} reads back as frame {m}, not {n}");
                }
            }
        }
    }
    // Resolve inside the scratch directory only: a name without separators,
    // so a glob cannot walk the machine.
    static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| {
        let d = msenv_fuzz::fresh_dir("seq");
        for n in ["0001.hdr", "0002.hdr", "0010.hdr", "shot_7.exr", "a.png", "b12c3.jpg", ".0005.hdr.1.tmp", "notes.txt"] {
            msenv_fuzz::put(&d, n, b"x");
        }
        d
    });
    if !pat.contains('/') && !pat.contains("..") && !pat.contains("**") && pat.len() < 64 {
        let _ = resolve(&dir.join(pat));
    }
});

//! The bake-seq journal (`manifest.jsonl`, the one manifest msenv reads;
//! `manifest.json` is only written): read by `read_journals`, every entry's
//! outputs verified as `bake-seq` does before skipping a frame, then the
//! journal reopened and appended to as a resumed run does.
#![no_main]
use libfuzzer_sys::fuzz_target;
use msenv_io::manifest::{self, Journal};

fuzz_target!(|data: &[u8]| {
    let dir = msenv_fuzz::fresh_dir("journal");
    msenv_fuzz::put(&dir, "0001.cube.ktx2", b"frame one");
    let p = msenv_fuzz::put(&dir, &manifest::journal_name(None), data);
    let (entries, _bad) = manifest::read_journals(&dir);
    for e in &entries {
        let _ = manifest::outputs_verified(&dir, e);
    }
    if let Ok(j) = Journal::open(&p) {
        if let Some(e) = entries.first() {
            j.append(e).expect("append to a scratch journal");
            let (again, _) = manifest::read_journals(&dir);
            assert!(again.iter().any(|x| x == e), "an appended entry reads back");
        }
    }
});

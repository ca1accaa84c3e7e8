//! The KTX2 reader: `Ktx2::parse` (every offset and size validated), then
//! what `msenv info` / `probe` / the renderer do with a file: decode every
//! level, read the metadata, build the map (`read_map`) and sample it.
#![no_main]
use libfuzzer_sys::fuzz_target;
use msenv_io::ktx2::{Ktx2, read_map};

fuzz_target!(|data: &[u8]| {
    let Ok(k) = Ktx2::parse(data) else { return };
    for i in 0..k.levels.len() {
        let _ = k.decode_level(i);
    }
    let _ = k.meta();
    // read_map takes a path: the same bytes through the file entry.
    let p = msenv_fuzz::put(msenv_fuzz::scratch(), "map.ktx2", data);
    if let Ok((map, _meta)) = read_map(&p) {
        for d in [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.3, -0.5, 0.8], [0.0, 0.0, 0.0]] {
            for s in [0.0, 1.0, 7.5, 1e3, 1e9, f64::NAN, f64::INFINITY, -1.0] {
                let _ = map.sample(glam::DVec3::from_array(d), s);
            }
        }
    }
});

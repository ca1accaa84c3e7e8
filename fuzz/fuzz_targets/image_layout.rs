//! Any image format, and the layouts: detected from the shape (lat-long
//! 2:1, horizontal cross 4:3, vertical cross 3:4) or given, as
//! `--projection` does; the input's length picks which (so every seed
//! exercises one without a prefix byte). Through
//! `msenv_io::load::load_environment_bytes`, the CLI loader's shared entry.
#![no_main]
use libfuzzer_sys::fuzz_target;
use msenv_io::load::{LoadOptions, Projection, load_environment_bytes};

fuzz_target!(|data: &[u8]| {
    let projection = [None, Some(Projection::LatLong), Some(Projection::HCross), Some(Projection::VCross), Some(Projection::Faces)][data.len() % 5];
    let opts = LoadOptions { projection, max_pixels: msenv_fuzz::MAX_PIXELS, ..Default::default() };
    if let Ok(l) = load_environment_bytes("fuzz", data, &opts) {
        // What every command does next with a loaded environment.
        let ll = l.env.to_latlong();
        assert_eq!(ll.data.len(), ll.width * ll.height);
        assert!(ll.data.iter().flatten().all(|v| v.is_finite() && *v >= 0.0), "sanitised pixels are finite and ≥ 0");
    }
});

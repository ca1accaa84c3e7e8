//! OpenEXR (every compression the exr crate decodes; DWA refused).
//! Through `msenv_io::load::load_environment_bytes`, the entry the CLI's
//! file loader shares (same sniffing, size bound and decoder), with the
//! layout detected from the shape.
#![no_main]
use libfuzzer_sys::fuzz_target;
use msenv_io::load::{LoadOptions, load_environment_bytes};

fuzz_target!(|data: &[u8]| {
    if !(data.starts_with(&[0x76, 0x2f, 0x31, 0x01])) {
        return;
    }
    let opts = LoadOptions { projection: None, max_pixels: msenv_fuzz::MAX_PIXELS, ..Default::default() };
    let _ = load_environment_bytes("fuzz", data, &opts);
});

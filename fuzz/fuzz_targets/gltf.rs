//! glTF 2.0 (.gltf JSON, or .glb when the input starts with `glTF`) through
//! `msenv_io::mesh::load_model`, from a file in a scratch directory that
//! also holds the buffers and images the seeds name (so relative URIs
//! resolve; hostile ones resolve wherever they point).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

const AUX: &[(&str, &[u8])] = &[
    ("IndexOutOfRange.bin", include_bytes!("../../tests/data/bad/gltf-IndexOutOfRange/IndexOutOfRange.bin")),
    ("AllIndicesOutOfRange.bin", include_bytes!("../../tests/data/bad/gltf-IndexOutOfRange/AllIndicesOutOfRange.bin")),
    ("Cube.bin", include_bytes!("../../tests/data/bad/gltf-IncorrectVertexArrays/Cube.bin")),
    ("BoxTextured0.bin", include_bytes!("../../tests/data/bad/gltf-wrongTypes/BoxTextured0.bin")),
    ("CesiumLogoFlat.png", include_bytes!("../../tests/data/bad/gltf-wrongTypes/CesiumLogoFlat.png")),
];

fuzz_target!(|data: &[u8]| {
    static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| {
        let d = msenv_fuzz::fresh_dir("gltf");
        for (name, bytes) in AUX {
            msenv_fuzz::put(&d, name, bytes);
        }
        d
    });
    let name = if data.starts_with(b"glTF") { "m.glb" } else { "m.gltf" };
    let p = msenv_fuzz::put(dir, name, data);
    if let Ok(m) = msenv_io::mesh::load_model(&p) {
        m.mesh.validate().expect("a loaded mesh is valid");
    }
    let _ = std::fs::remove_file(&p);
});

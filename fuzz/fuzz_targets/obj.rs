//! Wavefront OBJ through `msenv_io::mesh::load_model` (the scene loader's
//! and the CLI's entry), from a file in a scratch directory (an OBJ may name
//! a .mtl beside it; the directory has none).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = msenv_fuzz::scratch().join("obj");
    let _ = std::fs::create_dir_all(&dir);
    let p = msenv_fuzz::put(&dir, "m.obj", data);
    if let Ok(m) = msenv_io::mesh::load_model(&p) {
        m.mesh.validate().expect("a loaded mesh is valid");
    }
});

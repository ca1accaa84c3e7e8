//! Every input the fuzz targets (fuzz/, `scripts/fuzz`) ever found, replayed
//! on stable through the same entries: `tests/data/fuzz/TARGET/*` is read
//! the way target TARGET reads its input, and must give Ok or Err — no
//! panic — within a time bound. A new finding is its minimised input
//! committed there, plus a named test below saying what was wrong.

use msenv_io::load::{LoadOptions, Projection, load_environment, load_environment_bytes, load_image_bytes};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The image targets' `--max-pixels` (fuzz/src/lib.rs).
const MAX_PIXELS: u64 = 1 << 20;
/// Per input: the fuzzers' limit is 1 s under the address sanitizer; this
/// leaves room for a loaded test machine.
const BOUND: Duration = Duration::from_secs(10);

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

/// The committed inputs of one target (none yet is fine).
fn inputs(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = repo("tests/data/fuzz").join(target);
    let mut out: Vec<_> = std::fs::read_dir(&dir)
        .map(|rd| rd.flatten().map(|e| e.path()).filter(|p| p.is_file()).collect::<Vec<_>>())
        .unwrap_or_default()
        .into_iter()
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect();
    out.sort();
    out
}

fn timed(target: &str, name: &str, f: impl FnOnce()) {
    let t = Instant::now();
    f();
    assert!(t.elapsed() < BOUND, "{target}/{name} took {:?}", t.elapsed());
}

fn replay(target: &str, each: impl Fn(&[u8])) -> usize {
    let all = inputs(target);
    for (name, bytes) in &all {
        timed(target, name, || each(bytes));
    }
    all.len()
}

fn load_bytes_every_layout(data: &[u8]) {
    for projection in [None, Some(Projection::LatLong), Some(Projection::HCross), Some(Projection::VCross)] {
        let _ = load_environment_bytes("fuzz", data, &LoadOptions { projection, max_pixels: MAX_PIXELS, ..Default::default() });
    }
}

#[test]
fn image_findings_replay() {
    for t in ["image_hdr", "image_exr", "image_png_jpg", "image_layout"] {
        replay(t, load_bytes_every_layout);
    }
}

#[test]
fn ktx2_findings_replay() {
    let dir = tempfile::tempdir().unwrap();
    replay("ktx2", |data| {
        if msenv_io::ktx2::Ktx2::parse(data).is_ok() {
            let p = dir.path().join("map.ktx2");
            std::fs::write(&p, data).unwrap();
            if let Ok((map, _)) = msenv_io::ktx2::read_map(&p) {
                for s in [0.0, 1.0, 1e3, f64::NAN, f64::INFINITY] {
                    let _ = map.sample(glam::DVec3::Y, s);
                }
            }
        }
    });
}

/// A directory holding the buffers and images the gltf target's scratch
/// directory holds (fuzz/fuzz_targets/gltf.rs), so findings resolve their URIs alike.
fn model_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for f in [
        "gltf-IndexOutOfRange/IndexOutOfRange.bin",
        "gltf-IndexOutOfRange/AllIndicesOutOfRange.bin",
        "gltf-IncorrectVertexArrays/Cube.bin",
        "gltf-wrongTypes/BoxTextured0.bin",
        "gltf-wrongTypes/CesiumLogoFlat.png",
    ] {
        let src = repo("tests/data/bad").join(f);
        std::fs::copy(&src, dir.path().join(src.file_name().unwrap())).unwrap();
    }
    dir
}

/// A model file in its own directory, loaded the way the obj / gltf targets do.
fn load_model_bytes(ext: &str, data: &[u8]) {
    let dir = model_dir();
    let p = dir.path().join(format!("m.{ext}"));
    std::fs::write(&p, data).unwrap();
    if let Ok(m) = msenv_io::mesh::load_model(&p) {
        m.mesh.validate().unwrap();
    }
}

#[test]
fn mesh_findings_replay() {
    replay("obj", |d| load_model_bytes("obj", d));
    replay("gltf", |d| load_model_bytes(if d.starts_with(b"glTF") { "glb" } else { "gltf" }, d));
}

#[test]
fn scene_findings_replay() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    msenv_io::save::write_hdr(&d.join("env.hdr"), &msenv_core::image::Image::filled(4, 2, [1.0; 3])).unwrap();
    std::fs::write(d.join("m.obj"), b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    replay("scene", |data| {
        let p = d.join("scene.toml");
        std::fs::write(&p, data).unwrap();
        let _ = msenv_io::scene::load_scene(&p);
    });
}

#[test]
fn journal_findings_replay() {
    replay("journal", |data| {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("manifest.jsonl");
        std::fs::write(&p, data).unwrap();
        let (entries, _) = msenv_io::manifest::read_journals(dir.path());
        for e in &entries {
            let _ = msenv_io::manifest::outputs_verified(dir.path(), e);
        }
        let _ = msenv_io::manifest::Journal::open(&p);
    });
}

#[test]
fn seq_pattern_findings_replay() {
    replay("seq_pattern", |data| {
        let Ok(text) = std::str::from_utf8(data) else { return };
        let (pat, name) = text.split_once('\0').unwrap_or((text, ""));
        if let Some(p) = msenv_io::seq::Pattern::parse(Path::new(pat)) {
            let _ = p.matches(name);
            let _ = p.format(12345);
        }
    });
}

/// The bytes entry the fuzz targets use is the file entry's decoder: the
/// same pixels from the same bytes, for every format.
#[test]
fn bytes_and_file_entries_decode_alike() {
    for f in ["assets/sunset.hdr", "assets/shininess_waves.png", "tests/data/bad/nan_inf_negative.exr"] {
        let p = repo(f);
        let bytes = std::fs::read(&p).unwrap();
        let a = msenv_io::load::load_image(&p, 1 << 27).unwrap();
        let b = load_image_bytes("x", &bytes, 1 << 27).unwrap();
        assert_eq!((a.width, a.height), (b.width, b.height), "{f}");
        assert!(a.data.iter().zip(&b.data).all(|(x, y)| x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits())), "{f}");
    }
    let p = repo("assets/sunset.hdr");
    let file = load_environment(std::slice::from_ref(&p), &LoadOptions::default()).unwrap();
    let mem = load_environment_bytes("sunset.hdr", &std::fs::read(&p).unwrap(), &LoadOptions::default()).unwrap();
    assert_eq!((file.source, file.file_size), (mem.source, mem.file_size));
    // Bounds and errors are the file entry's too.
    let huge = std::fs::read(repo("tests/data/bad/huge_dims.hdr")).unwrap();
    let e = load_environment_bytes("huge_dims.hdr", &huge, &LoadOptions::default()).err().unwrap().to_string();
    assert!(e.contains("huge_dims.hdr") && e.contains("more than the limit"), "{e}");
    let e = load_environment_bytes("empty.exr", b"", &LoadOptions::default()).err().unwrap().to_string();
    assert!(e.contains("empty"), "{e}");
}

fn model_err(ext: &str, data: &[u8]) -> String {
    let dir = model_dir();
    let p = dir.path().join(format!("m.{ext}"));
    std::fs::write(&p, data).unwrap();
    match msenv_io::mesh::load_model(&p) {
        Ok(_) => panic!("loaded but should not"),
        Err(e) => e.to_string(),
    }
}

/// obj: `f 2/-11` after one texture coordinate made tobj 4.0 wrap the index
/// and overflow (a panic with overflow checks, as in tests); now a named error.
#[test]
fn obj_negative_index_past_the_start_is_an_error() {
    let e = model_err("obj", &std::fs::read(repo("tests/data/fuzz/obj/negative_texcoord_index.obj")).unwrap());
    assert!(e.contains("line 4: texture coordinate index -11 is out of range"), "{e}");
    let e = model_err("obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9223372036854775807\n");
    assert!(e.contains("vertex index 9223372036854775807 is out of range"), "{e}");
    let e = model_err("obj", b"v 0 0 0\nv 1 0 0\nf 1 2 -9223372036854775808\n");
    assert!(e.contains("out of range"), "{e}");
}

/// obj: `mtllib` may name any file; msenv reads no materials from OBJ, so
/// `/dev/zero` (a read that never ends) is not opened.
#[test]
fn obj_mtllib_is_not_read() {
    let t = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.obj");
    std::fs::write(&p, b"mtllib /dev/zero\nusemtl x\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let m = msenv_io::mesh::load_model(&p).unwrap();
    assert_eq!(m.mesh.indices.len(), 1);
    assert!(t.elapsed() < BOUND);
}

/// gltf: a primitive whose POSITION names a missing accessor panicked in
/// gltf-json 1.4's validation (it indexes before it checks); now an error.
#[test]
fn gltf_missing_position_accessor_is_an_error() {
    let e = model_err("gltf", &std::fs::read(repo("tests/data/fuzz/gltf/position_accessor_missing.gltf")).unwrap());
    assert!(e.contains("names accessor 6 of 0"), "{e}");
}

/// scene: a builtin's `detail` was unbounded, and its triangles grow as
/// detail² (detail = 100000: ~10¹⁰ vertices from a one-line value).
#[test]
fn scene_detail_is_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    msenv_io::save::write_hdr(&d.join("env.hdr"), &msenv_core::image::Image::filled(4, 2, [1.0; 3])).unwrap();
    let scene = |detail: usize| {
        let p = d.join("s.toml");
        std::fs::write(&p, format!("[camera]\nposition = [0, 0, 3]\n[environment]\nfile = \"env.hdr\"\n[[object]]\nmesh = \"sphere\"\ndetail = {detail}\n")).unwrap();
        msenv_io::scene::load_scene(&p)
    };
    let t = Instant::now();
    let e = scene(100_000).err().unwrap().to_string();
    assert!(e.contains("object[0].detail: 100000 is more than 8"), "{e}");
    assert!(t.elapsed() < BOUND);
    assert!(scene(msenv_io::scene::MAX_DETAIL).is_ok());
}

/// gltf: a NORMAL accessor of unsigned shorts tripped gltf 1.4's reader
/// (it asserts the element size; without debug assertions it reads past
/// the element); every accessor msenv reads is now checked first.
#[test]
fn gltf_accessor_of_the_wrong_type_is_an_error() {
    let e = model_err("gltf", &std::fs::read(repo("tests/data/fuzz/gltf/normal_accessor_wrong_type.gltf")).unwrap());
    assert!(e.contains("NORMAL (accessor 0) is Scalar U16; expected Vec3 of [F32]"), "{e}");
}

/// bake: a 3×2 lat-long with one f32::MAX texel (finite, so the repair kept
/// it) baked to NaN texels with the row kernels (the filter's f32 sums
/// overflow); the repair now clamps radiance to MAX_RADIANCE, and the loader
/// says so. Input: tests/data/fuzz/bake/f32_max_texel_gave_nan (the bake
/// target's encoding: shape, flags, sizes, volume byte, then texels).
#[test]
fn bake_of_f32_max_radiance_has_no_nan() {
    use msenv_core::filter::{Evaluation, Filter, Quality};
    use msenv_core::layout::{CubeChain, LevelMap, RadiusKind, RadiusMap, Volume};
    let mut im = msenv_core::image::Image::new(3, 2);
    im.data[1] = [1e-45, 1e38, f32::MAX];
    let mut env = msenv_core::env::Environment::LatLong(im);
    assert_eq!(env.sanitize(), 1);
    let ll = env.to_latlong().into_owned();
    assert_eq!(ll.data[1], [1e-45, msenv_core::image::MAX_RADIANCE, msenv_core::image::MAX_RADIANCE]);
    let f = Filter::new(&ll, Quality::Draft.params());
    let p = &msenv_core::progress::NoProgress;
    for eval in [Evaluation::TexelCentres, Evaluation::RowKernels, Evaluation::Domes] {
        let c = CubeChain::bake(&f, 2, LevelMap::resolution_matched(2, 1, 2.0), eval, p);
        let v = Volume::bake(&f, 3, RadiusMap { kind: RadiusKind::Sqrt, s_max: 2.0, rho_min: 0.0 }, eval, p);
        assert!(c.levels.iter().flatten().chain(&v.data).flatten().all(|x| !x.is_nan()), "{eval:?}");
    }
    // Through a file: the loader clamps and warns.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("max.exr");
    let mut src = msenv_core::image::Image::filled(4, 2, [1.0; 3]);
    src.data[3] = [f32::MAX, 2.0, 3.0];
    msenv_io::save::write_exr(&p, &src).unwrap();
    let l = load_environment(&[p], &LoadOptions::default()).unwrap();
    assert!(l.warnings[0].contains("1 pixels had NaN, ±Inf or negative values (set to 0) or values above 1e30 (clamped)"), "{}", l.warnings[0]);
}

/// gltf: a GLB header whose length is below its own 12 bytes made gltf 1.4
/// subtract with overflow (a panic with overflow checks).
#[test]
fn glb_length_below_its_header_is_an_error() {
    let e = model_err("glb", &std::fs::read(repo("tests/data/fuzz/gltf/glb_length_below_header.glb")).unwrap());
    assert!(e.contains("the GLB header gives a length of 0 bytes"), "{e}");
}

/// gltf: URIs gltf would read without a bound, or panic decoding.
#[test]
fn gltf_uris_are_bounded() {
    let doc = |uri: &str| format!(r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":4,"uri":"{uri}"}}]}}"#);
    let t = Instant::now();
    for (uri, what) in [("/dev/zero", "is not a regular file"), ("file:///dev/zero", "is not a regular file"), ("%FF.bin", "not UTF-8"), ("missing.bin", "cannot read")] {
        let e = model_err("gltf", doc(uri).as_bytes());
        assert!(e.contains(what), "{uri}: {e}");
    }
    assert!(t.elapsed() < BOUND);
}

/// gltf: a node listed as its own child made the node walk endless (a hang
/// that grew memory without bound); a node reached twice is now an error.
#[test]
fn gltf_node_cycle_is_an_error() {
    let t = Instant::now();
    let e = model_err("gltf", &std::fs::read(repo("tests/data/fuzz/gltf/node_is_its_own_child.gltf")).unwrap());
    assert!(e.contains("node 0 is reached twice"), "{e}");
    assert!(t.elapsed() < BOUND);
}

/// gltf: an image with a bufferView but no mimeType (or with neither a
/// bufferView nor a uri) panicked in gltf 1.4's `Image::source` (an unwrap).
#[test]
fn gltf_image_without_its_source_fields_is_an_error() {
    let e = model_err("gltf", &std::fs::read(repo("tests/data/fuzz/gltf/image_without_its_source.gltf")).unwrap());
    assert!(e.contains("has a bufferView but no mimeType") || e.contains("has neither a uri nor a bufferView"), "{e}");
    let doc = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,AAAAAA=="}],"bufferViews":[{"buffer":0,"byteLength":4}],"images":[{"bufferView":0}]}"#;
    let e = model_err("gltf", doc.as_bytes());
    assert!(e.contains("image 0 has a bufferView but no mimeType"), "{e}");
    let doc = r#"{"asset":{"version":"2.0"},"images":[{"name":"none"}]}"#;
    let e = model_err("gltf", doc.as_bytes());
    assert!(e.contains("image 0 has neither a uri nor a bufferView"), "{e}");
}

/// zune-jpeg 0.5.15's `i32` overflow (`dc_prediction * qt_table[0]`) on a
/// hostile DC coefficient: built as it ships (no overflow checks, the
/// workspace's `Cargo.toml`), it decodes to garbage or an error; no panic
/// either way, and a panic of any decoder would be the file's error.
#[test]
fn zune_jpeg_dc_overflow_is_no_panic() {
    let bytes = std::fs::read(repo("tests/data/fuzz/image_png_jpg/zune-jpeg-dc-overflow.jpg")).unwrap();
    let r = std::panic::catch_unwind(|| load_image_bytes("zune-jpeg-dc-overflow.jpg", &bytes, MAX_PIXELS).map(|im| (im.width, im.height)));
    assert!(r.is_ok(), "the JPEG decoder panicked");
    load_bytes_every_layout(&bytes);
}

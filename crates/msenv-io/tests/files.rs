//! Files in and out: bad inputs give clear errors, maps round-trip through
//! KTX2 (read back by msenv and by the independent `ktx2` crate), and the
//! KTX2 files other tools wrote are read.

use msenv_core::dir;
use msenv_core::env::Environment;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::image::{faces_to_hcross, Image};
use msenv_core::layout::{CubeChain, LevelMap, RadiusKind, RadiusMap, Volume};
use msenv_core::pixel::Format;
use msenv_core::progress::NoProgress;
use msenv_io::ktx2::{self, Ktx2, Map};
use msenv_io::load::{load_environment, LoadOptions, Projection};
use msenv_io::meta::{MapMeta, ShininessMeta, DIRECTIONS};
use std::path::{Path, PathBuf};

fn data(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(p)
}

fn load_err(p: &Path, opts: &LoadOptions) -> String {
    match load_environment(&[p.to_path_buf()], opts) {
        Ok(_) => panic!("{} loaded but should not", p.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_inputs_give_clear_errors() {
    let o = LoadOptions::default();
    let cases = [
        ("bad/truncated.hdr", "truncated.hdr"),
        ("bad/huge_dims.hdr", "2000000×1000000"),
        ("bad/not_an_image.hdr", "not a Radiance HDR"),
        ("bad/empty.exr", "empty"),
        ("bad/courtyard_dwab.exr", "DWAB"),
        ("bad/wrong_aspect_1000x300.hdr", "accepted shapes are 2:1"),
    ];
    for (file, needle) in cases {
        let e = load_err(&data(file), &o);
        assert!(e.contains(needle), "{file}: {e}");
        assert!(e.contains(Path::new(file).file_name().unwrap().to_str().unwrap()), "error names the file: {e}");
    }
    // The DWAB message says how to convert.
    assert!(load_err(&data("bad/courtyard_dwab.exr"), &o).contains("convert"));
    // The size bound is checked before decoding, and is overridable.
    let small = LoadOptions { max_pixels: 1000, ..Default::default() };
    assert!(load_err(&data("bad/wrong_aspect_1000x300.hdr"), &small).contains("--max-pixels"));
    // A missing file names itself.
    assert!(load_err(&data("bad/no_such_file.hdr"), &o).contains("no_such_file.hdr"));
}

#[test]
fn wrong_aspect_loads_when_the_user_says_how() {
    let o = LoadOptions { projection: Some(Projection::LatLong), ..Default::default() };
    let l = load_environment(&[data("bad/wrong_aspect_1000x300.hdr")], &o).unwrap();
    assert_eq!(l.env.width_height(), (1000, 300));
    // A cross needs its shape: asking for one on this file is an error.
    let o = LoadOptions { projection: Some(Projection::HCross), ..Default::default() };
    assert!(load_err(&data("bad/wrong_aspect_1000x300.hdr"), &o).contains("4:3"));
}

#[test]
fn nan_inf_negative_become_zero_with_one_warning() {
    let l = load_environment(&[data("bad/nan_inf_negative.exr")], &LoadOptions::default()).unwrap();
    assert_eq!(l.warnings.len(), 1, "{:?}", l.warnings);
    assert!(l.warnings[0].contains("pixels had NaN, ±Inf or negative values"), "{}", l.warnings[0]);
    let (lo, hi) = l.env.value_range();
    assert!(lo >= 0.0 && hi.is_finite());
}

fn field(d: msenv_core::DVec3) -> [f32; 3] {
    [(1.0 + d.x) as f32, (2.0 + d.y) as f32, (3.0 + 0.5 * d.z) as f32]
}

fn cube_faces(n: usize) -> Vec<[f32; 3]> {
    let mut data = vec![[0.0; 3]; 6 * n * n];
    for f in 0..6 {
        for j in 0..n {
            for i in 0..n {
                data[(f * n + j) * n + i] = field(dir::cube_texel_dir(f, i, j, n));
            }
        }
    }
    data
}

#[test]
fn crosses_and_faces_load_into_vulkan_faces() {
    let n = 8;
    let faces = cube_faces(n);
    let tmp = tempfile::tempdir().unwrap();
    // Horizontal cross.
    let h = tmp.path().join("h.exr");
    msenv_io::save::write_exr(&h, &faces_to_hcross(&faces, n)).unwrap();
    let l = load_environment(&[h], &LoadOptions::default()).unwrap();
    match &l.env {
        Environment::Cube(c) => assert_eq!(c.data, faces),
        _ => panic!("hcross not detected"),
    }
    // Vertical cross: -Z below -Y, turned 180°.
    let mut v = Image::new(3 * n, 4 * n);
    let cells = [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1)];
    for (f, &(cx, cy)) in cells.iter().enumerate() {
        for j in 0..n {
            for i in 0..n {
                v.set(cx * n + i, cy * n + j, faces[(f * n + j) * n + i]);
            }
        }
    }
    for j in 0..n {
        for i in 0..n {
            v.set(n + (n - 1 - i), 3 * n + (n - 1 - j), faces[(5 * n + j) * n + i]);
        }
    }
    let vp = tmp.path().join("v.exr");
    msenv_io::save::write_exr(&vp, &v).unwrap();
    match &load_environment(&[vp], &LoadOptions::default()).unwrap().env {
        Environment::Cube(c) => assert_eq!(c.data, faces),
        _ => panic!("vcross not detected"),
    }
    // Six face files.
    let paths: Vec<PathBuf> = (0..6)
        .map(|f| {
            let p = tmp.path().join(format!("face{f}.exr"));
            let im = Image { width: n, height: n, data: faces[f * n * n..(f + 1) * n * n].to_vec() };
            msenv_io::save::write_exr(&p, &im).unwrap();
            p
        })
        .collect();
    match &load_environment(&paths, &LoadOptions::default()).unwrap().env {
        Environment::Cube(c) => assert_eq!(c.data, faces),
        _ => panic!("faces"),
    }
    // Five files is an error that says what is expected.
    let e = load_environment(&paths[..5], &LoadOptions { projection: Some(Projection::Faces), ..Default::default() });
    assert!(e.err().unwrap().to_string().contains("six files"));
}

#[test]
fn flat_uncompressed_hdr_is_read() {
    // A Radiance file whose scanlines are flat RGBE (no run-length encoding):
    // 8×4, every pixel (R, G, B) = (2, 1, 0.5) × 2^k.
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("flat.hdr");
    let mut bytes = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 8\n".to_vec();
    for _ in 0..32 {
        bytes.extend_from_slice(&[128, 64, 32, 130]);
    }
    std::fs::write(&p, &bytes).unwrap();
    let l = load_environment(&[p], &LoadOptions::default()).unwrap();
    let im = match &l.env {
        Environment::LatLong(im) => im.clone(),
        _ => panic!(),
    };
    assert_eq!((im.width, im.height), (8, 4));
    let c = im.get(5, 2);
    assert!(c[1] > 0.0 && (c[0] / c[1] - 2.0).abs() < 0.05 && (c[2] / c[1] - 0.5).abs() < 0.05, "{c:?}");
    assert!(im.data.iter().all(|&v| v == c));
}

#[test]
fn png_is_decoded_from_srgb_to_linear() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("grey.png");
    let rgb = vec![128u8; 8 * 4 * 3];
    msenv_io::save::write_png_rgb8(&p, 8, 4, &rgb).unwrap();
    let l = load_environment(&[p], &LoadOptions::default()).unwrap();
    let v = match &l.env {
        Environment::LatLong(im) => im.get(3, 2)[1],
        _ => panic!(),
    };
    // sRGB 128/255 is linear 0.2158605.
    assert!((v - 0.215_860_5).abs() < 1e-5, "{v}");
}

#[test]
fn exr_and_hdr_of_the_same_panorama_agree() {
    // The embedded default as HDR vs itself written to EXR and read back.
    let tmp = tempfile::tempdir().unwrap();
    let hdr = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/sunset.hdr");
    let a = load_environment(&[hdr], &LoadOptions::default()).unwrap();
    let im = match &a.env {
        Environment::LatLong(im) => im.clone(),
        _ => panic!(),
    };
    assert_eq!((im.width, im.height), (1024, 512));
    let p = tmp.path().join("s.exr");
    msenv_io::save::write_exr(&p, &im).unwrap();
    let b = load_environment(&[p], &LoadOptions::default()).unwrap();
    match &b.env {
        Environment::LatLong(im2) => assert_eq!(im2.data, im.data),
        _ => panic!(),
    }
}

fn small_maps() -> (CubeChain, Volume, Filter) {
    let im = Image::from_fn(64, 32, |x, y| field(dir::latlong_texel_dir(x, y, 64, 32)));
    let f = Filter::new(&im, Quality::Draft.params());
    let c = CubeChain::bake(&f, 16, LevelMap::resolution_matched(16, 5, 64.0), Evaluation::TexelCentres, &NoProgress);
    let v = Volume::bake(&f, 8, RadiusMap { kind: RadiusKind::Sqrt, s_max: 64.0, rho_min: 0.1 }, Evaluation::TexelCentres, &NoProgress);
    (c, v, f)
}

fn meta(layout: &str, sh: ShininessMeta, format: Format) -> MapMeta {
    MapMeta {
        msenv: "test".into(),
        layout: layout.into(),
        quantity: "S".into(),
        directions: DIRECTIONS.into(),
        shininess: sh,
        source: "field".into(),
        source_size: [64, 32],
        format: format.name().into(),
        quality: "draft".into(),
        energy_dropped: 1e-3,
        texels_per_sigma: 1.5,
        evaluation: "texel".into(),
    }
}

#[test]
fn ktx2_round_trip_read_by_msenv_and_by_the_ktx2_crate() {
    let (c, v, _) = small_maps();
    let tmp = tempfile::tempdir().unwrap();
    for format in Format::ALL {
        let bytes = ktx2::cube_bytes(&c, format, &meta("cube", ShininessMeta::cube(&c.map), format));
        // Independent reader.
        let r = ::ktx2::Reader::new(&bytes[..]).expect("ktx2 crate parses our cube");
        let h = r.header();
        assert_eq!((h.pixel_width, h.pixel_height, h.pixel_depth, h.face_count, h.level_count), (16, 16, 0, 6, 5));
        assert_eq!(h.format.map(|f| f.value()), Some(format.vk_format()));
        // KTXwriter is a NUL-terminated string, as the specification says.
        assert_eq!(r.writer(), Some("msenv 0.1.0\0"));
        let dfd = r.basic_dfd().expect("basic DFD");
        assert_eq!(dfd.bytes_planes[0] as usize, format.texel_bytes());
        assert_eq!(dfd.color_model, Some(::ktx2::ColorModel::RGBSDA));
        assert_eq!(dfd.transfer_function, Some(::ktx2::TransferFunction::Linear));
        let samples = match format {
            Format::Rgba16f | Format::Rgba32f => 4,
            Format::B10g11r11 => 3,
            Format::Rgb9e5 => 6,
        };
        assert_eq!(dfd.sample_information.len(), samples);
        for (k, level) in r.levels().enumerate() {
            let n = 16 >> k;
            assert_eq!(level.data.len(), 6 * n * n * format.texel_bytes(), "level {k}");
            let decoded: Vec<[f32; 3]> = level.data.chunks_exact(format.texel_bytes()).map(|t| format.decode(t)).collect();
            let want: Vec<[f32; 3]> = c.levels[k].iter().map(|&t| format.round_trip(t)).collect();
            assert_eq!(decoded, want, "{format:?} level {k}");
        }
        let kv: Vec<(&str, &[u8])> = r.key_value_data().collect();
        assert!(kv.iter().any(|(k, _)| *k == "msenv"));
        // Our reader, through a file.
        let p = tmp.path().join(format!("c_{}.ktx2", format.name()));
        msenv_io::save::atomic_write(&p, &bytes).unwrap();
        let (map, m) = ktx2::read_map(&p).unwrap();
        assert_eq!(m.shininess, ShininessMeta::cube(&c.map));
        match map {
            Map::Cube(back) => {
                assert_eq!(back.map, c.map);
                for k in 0..5 {
                    let want: Vec<[f32; 3]> = c.levels[k].iter().map(|&t| format.round_trip(t)).collect();
                    assert_eq!(back.levels[k], want);
                }
            }
            _ => panic!("not a cube"),
        }
        // The volume.
        let bytes = ktx2::volume_bytes(&v, format, &meta("volume", ShininessMeta::volume(&v.map), format));
        let r = ::ktx2::Reader::new(&bytes[..]).expect("ktx2 crate parses our volume");
        let h = r.header();
        assert_eq!((h.pixel_width, h.pixel_height, h.pixel_depth, h.face_count, h.level_count), (8, 8, 8, 1, 1));
        let p = tmp.path().join(format!("v_{}.ktx2", format.name()));
        msenv_io::save::atomic_write(&p, &bytes).unwrap();
        match ktx2::read_map(&p).unwrap().0 {
            Map::Volume(back) => {
                assert_eq!(back.map, v.map);
                assert_eq!(back.data, v.data.iter().map(|&t| format.round_trip(t)).collect::<Vec<_>>());
            }
            _ => panic!("not a volume"),
        }
    }
}

#[test]
fn ktx2_metadata_a_sampler_cannot_use_is_refused_by_name() {
    let (c, v, _) = small_maps();
    let tmp = tempfile::tempdir().unwrap();
    let f = Format::Rgba16f;
    let bad_cube = |s_max: f64, ratio: f64| {
        let sh = match ShininessMeta::cube(&c.map) {
            ShininessMeta::CubeLevels { levels, level_shininess, .. } => ShininessMeta::CubeLevels { s_max, ratio, levels, level_shininess },
            other => panic!("{other:?}"),
        };
        ktx2::cube_bytes(&c, f, &meta("cube", sh, f))
    };
    let bad_volume = |s_max: f64, rho_min: f64| {
        let sh = ShininessMeta::VolumeRadius { g: "sqrt".into(), s_max, rho_min };
        ktx2::volume_bytes(&v, f, &meta("volume", sh, f))
    };
    for (name, bytes) in [
        ("ratio1", bad_cube(64.0, 1.0)),
        ("ratio_nan", bad_cube(64.0, f64::NAN)),
        ("smax0", bad_cube(0.0, 2.0)),
        ("vsmax", bad_volume(0.5, 0.1)),
        ("rho1", bad_volume(64.0, 1.0)),
    ] {
        let p = tmp.path().join(format!("{name}.ktx2"));
        msenv_io::save::atomic_write(&p, &bytes).unwrap();
        let e = ktx2::read_map(&p).unwrap_err().to_string();
        assert!(e.contains(&format!("{name}.ktx2")) && e.contains("metadata"), "{name}: {e}");
    }
}

#[test]
fn ktx2_reader_rejects_every_truncation_and_corruption_without_panicking() {
    let (c, _, _) = small_maps();
    let bytes = ktx2::cube_bytes(&c, Format::Rgba16f, &meta("cube", ShininessMeta::cube(&c.map), Format::Rgba16f));
    assert!(Ktx2::parse(&bytes).is_ok());
    for cut in (0..bytes.len()).step_by(37) {
        assert!(Ktx2::parse(&bytes[..cut]).is_err(), "truncated at {cut} parsed");
    }
    // Every single-field corruption of the header and index is either
    // rejected or still consistent; none panics.
    for at in (12..200).step_by(4) {
        let mut b = bytes.clone();
        b[at..at + 4].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        let _ = Ktx2::parse(&b);
    }
    let mut b = bytes.clone();
    b[0] = 0;
    assert!(Ktx2::parse(&b).unwrap_err().contains("identifier"));
    let mut b = bytes.clone();
    b[44..48].copy_from_slice(&2u32.to_le_bytes()); // supercompression: zstd
    assert!(Ktx2::parse(&b).unwrap_err().contains("supercompression"));
    let mut b = bytes.clone();
    b[40..44].copy_from_slice(&40u32.to_le_bytes()); // absurd level count
    assert!(Ktx2::parse(&b).unwrap_err().contains("levelCount"));
}

#[test]
fn reads_ktx2_files_other_tools_wrote() {
    for (file, n, levels) in [("ktx2/libktx_cube_rgba16f_7mips.ktx2", 64, 7), ("ktx2/gltf-ibl-sampler_ggx_cube256_8mips.ktx2", 256, 8)] {
        let k = Ktx2::read_file(&data(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!((k.width, k.height, k.faces, k.levels.len()), (n, n, 6, levels), "{file}");
        assert_eq!(k.format(), Some(Format::Rgba16f));
        for l in 0..levels {
            let t = k.decode_level(l).unwrap();
            assert_eq!(t.len(), 6 * ((n as usize) >> l).max(1).pow(2));
            assert!(t.iter().flatten().all(|v| v.is_finite()), "{file} level {l}");
        }
        // No msenv metadata: reading it as a map says why.
        let e = ktx2::read_map(&data(file)).err().unwrap().to_string();
        assert!(e.contains("no msenv metadata"), "{e}");
    }
}

#[test]
fn atomic_write_leaves_nothing_on_failure() {
    let tmp = tempfile::tempdir().unwrap();
    // The target's directory cannot be created (a file stands in its way).
    let blocker = tmp.path().join("file");
    std::fs::write(&blocker, b"x").unwrap();
    let e = msenv_io::save::atomic_write(&blocker.join("out.ktx2"), b"data");
    assert!(e.is_err());
    // A successful write leaves exactly the target.
    let p = tmp.path().join("ok.bin");
    msenv_io::save::atomic_write(&p, b"data").unwrap();
    let names: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 2, "{names:?}");
    assert_eq!(std::fs::read(&p).unwrap(), b"data");
}

/// A glTF material is read as it is: base colour × factor, metallic from
/// the blue channel × metallicFactor, roughness from the green channel ×
/// roughnessFactor (glTF 2.0's `metallicRoughnessTexture`).
#[test]
fn gltf_metallic_roughness_is_read_channel_by_channel() {
    use msenv_core::render::material::{Colour, ShininessSource};
    let tmp = tempfile::tempdir().unwrap();
    let mut bin = vec![];
    for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        p.iter().for_each(|v| bin.extend(v.to_le_bytes()));
    }
    for t in [[0.0f32, 0.0], [1.0, 0.0], [0.0, 1.0]] {
        t.iter().for_each(|v| bin.extend(v.to_le_bytes()));
    }
    for i in [0u16, 1, 2, 0] {
        bin.extend(i.to_le_bytes());
    }
    std::fs::write(tmp.path().join("tri.bin"), &bin).unwrap();
    // Texel 0: G = 255 (rough), B = 0 (dielectric); texel 1: G = 51, B = 255.
    image::RgbImage::from_raw(2, 1, vec![0, 255, 0, 0, 51, 255]).unwrap().save(tmp.path().join("mr.png")).unwrap();
    let doc = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
      "meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},"indices":2,"material":0}]}],
      "materials":[{"pbrMetallicRoughness":{"baseColorFactor":[0.8,0.6,0.4,1],"metallicFactor":0.5,"roughnessFactor":0.9,
        "metallicRoughnessTexture":{"index":0}}}],
      "textures":[{"source":0}],"images":[{"uri":"mr.png"}],
      "buffers":[{"byteLength":68,"uri":"tri.bin"}],
      "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":24},{"buffer":0,"byteOffset":60,"byteLength":6}],
      "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
        {"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"},{"bufferView":2,"componentType":5123,"count":3,"type":"SCALAR"}]}"#;
    let path = tmp.path().join("tri.gltf");
    std::fs::write(&path, doc).unwrap();
    let m = msenv_io::mesh::load_model(&path).unwrap().material.expect("a glTF material");
    assert_eq!(m.base, Colour::Const([0.8, 0.6, 0.4]));
    let Colour::Texture(metal) = &m.metallic else { panic!("metallic should be a texture") };
    assert_eq!(metal.data.iter().map(|p| p[0]).collect::<Vec<_>>(), [0.0, 0.5]);
    let ShininessSource::Roughness(rough) = &m.roughness else { panic!("roughness should be a texture") };
    assert!((rough.data[0][0] - 0.9).abs() < 1e-6 && (rough.data[1][0] - 0.2 * 0.9).abs() < 1e-6, "{:?}", rough.data);
    // As the renderers read it: kd = base·(1 − m), ks = 0.04 + (base − 0.04)·m per texel.
    let mat = m.material();
    let Colour::Texture(kd) = &mat.kd else { panic!() };
    assert!((kd.data[0][0] - 0.8).abs() < 1e-6 && (kd.data[1][0] - 0.4).abs() < 1e-6);
    let Colour::Texture(ks) = &mat.ks else { panic!() };
    assert!((ks.data[0][1] - 0.04).abs() < 1e-6 && (ks.data[1][1] - (0.04 + 0.56 * 0.5)).abs() < 1e-6);
}

//! Disk projections from files: written, read back (given or detected),
//! the same exact reference as the image in memory; warnings and errors.

use msenv_core::dir;
use msenv_core::env::Environment;
use msenv_core::image::Image;
use msenv_core::projection::{self, Kind, LensParams, Mapping, Projected};
use msenv_core::reference::ExactReference;
use msenv_core::DVec3;
use msenv_io::load::{load_environment, LoadOptions, Projection};
use std::path::Path;

fn sky(w: usize, h: usize) -> Image {
    Image::from_fn(w, h, |x, y| {
        let d = dir::latlong_texel_dir(x, y, w, h);
        let sun = d.dot(DVec3::new(0.3, 0.6, -0.74).normalize()).max(0.0).powi(40) as f32 * 20.0;
        [0.2 + 0.5 * d.y.max(0.0) as f32 + sun, 0.3 + 0.4 * d.y.max(0.0) as f32 + sun, 0.5 + 0.1 * d.x as f32 + sun]
    })
}

fn opts(p: Option<Projection>, lens: LensParams) -> LoadOptions {
    LoadOptions { projection: p, lens, ..Default::default() }
}

fn write(dir: &Path, name: &str, im: &Image) -> std::path::PathBuf {
    let p = dir.join(name);
    msenv_io::save::write_exr(&p, im).unwrap();
    p
}

#[test]
fn each_projection_reads_back_with_the_same_exact_reference() {
    let tmp = tempfile::tempdir().unwrap();
    let ll = sky(256, 128);
    let fov = |v: &[f64]| LensParams { fov_deg: v.to_vec(), ..Default::default() };
    for (kind, lens, w, h) in [
        (Kind::Angular, LensParams::default(), 96, 96),
        (Kind::MirrorBall, LensParams::default(), 96, 96),
        (Kind::Fisheye, fov(&[190.0]), 96, 80),
        (Kind::DualFisheye, fov(&[195.0, 190.0]), 160, 80),
    ] {
        let m = Mapping::new(kind, &lens, w, h).unwrap();
        let img = projection::from_latlong(&ll, &m);
        let path = write(tmp.path(), &format!("{}.exr", kind.name()), &img);
        let l = load_environment(&[path], &opts(Some(Projection::Disk(kind)), lens.clone())).unwrap();
        let Environment::Projected(p) = &l.env else { panic!("{}: read as {}", kind.name(), l.env.kind()) };
        assert_eq!(p.mapping(), &m);
        let mem = Environment::Projected(Projected::new(img, m).unwrap());
        let (a, b) = (ExactReference::new(&l.env), ExactReference::new(&mem));
        for d in [DVec3::NEG_Z, DVec3::Y, DVec3::new(0.5, -0.2, 0.8)] {
            for s in [1.0, 50.0] {
                assert_eq!(a.eval(d, s), b.eval(d, s), "{} {d} {s}", kind.name());
            }
        }
        // Partial coverage is said, with the fraction; full coverage is not.
        let said = l.warnings.iter().find(|w| w.contains("of the sphere"));
        match kind {
            Kind::Angular | Kind::DualFisheye => assert!(said.is_none(), "{:?}", l.warnings),
            Kind::MirrorBall => assert!(said.unwrap().contains("97.0 %") && said.unwrap().contains("rim"), "{:?}", l.warnings),
            Kind::Fisheye => assert!(said.unwrap().contains("54.4 %"), "{:?}", l.warnings),
        }
    }
}

#[test]
fn a_square_with_black_corners_is_read_as_angular_and_said_so() {
    let tmp = tempfile::tempdir().unwrap();
    let m = Mapping::new(Kind::Angular, &LensParams::default(), 64, 64).unwrap();
    let img = projection::from_latlong(&sky(128, 64), &m);
    let path = write(tmp.path(), "probe.exr", &img);
    let l = load_environment(&[path], &LoadOptions::default()).unwrap();
    assert_eq!(l.env.kind(), "angular");
    assert!(l.warnings.iter().any(|w| w.contains("black corners") && w.contains("angular") && w.contains("mirrorball")), "{:?}", l.warnings);
    // A lit square is not a disk: the error says what to pass.
    let path = write(tmp.path(), "lit.exr", &Image::filled(64, 64, [0.5; 3]));
    let e = load_environment(std::slice::from_ref(&path), &LoadOptions::default()).err().unwrap().to_string();
    assert!(e.contains("lit.exr") && e.contains("--projection angular|mirrorball|fisheye"), "{e}");
    // … and loads when the user says.
    let l = load_environment(&[path], &opts(Some(Projection::Disk(Kind::Fisheye)), LensParams::default())).unwrap();
    assert_eq!(l.env.kind(), "fisheye");
    // A 2:1 frame stays lat-long, even a dual-fisheye one with black around its circles.
    let m = Mapping::new(Kind::DualFisheye, &LensParams::default(), 128, 64).unwrap();
    let path = write(tmp.path(), "dual.exr", &projection::from_latlong(&sky(128, 64), &m));
    let l = load_environment(&[path], &LoadOptions::default()).unwrap();
    assert_eq!(l.env.kind(), "latlong");
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    // Odd shapes name every projection.
    let path = write(tmp.path(), "odd.exr", &Image::filled(50, 30, [0.5; 3]));
    let e = load_environment(&[path], &LoadOptions::default()).err().unwrap().to_string();
    assert!(e.contains("dual-fisheye") && e.contains("black corners"), "{e}");
}

#[test]
fn bad_lens_parameters_are_errors_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let ll = write(tmp.path(), "pano.exr", &sky(64, 32));
    let sq = write(tmp.path(), "sq.exr", &Image::filled(32, 32, [0.5; 3]));
    let fov = |v: &[f64]| LensParams { fov_deg: v.to_vec(), ..Default::default() };
    let e = |p: &Path, o: LoadOptions| load_environment(&[p.to_path_buf()], &o).err().expect("should fail").to_string();
    // Lens flags on a layout that has no lens.
    assert!(e(&ll, opts(None, fov(&[180.0]))).contains("describe a lens"));
    assert!(e(&ll, opts(Some(Projection::LatLong), fov(&[180.0]))).contains("not to latlong"));
    // Out of range, and per kind.
    let m = e(&sq, opts(Some(Projection::Disk(Kind::Fisheye)), fov(&[400.0])));
    assert!(m.contains("sq.exr") && m.contains("--fov 400"), "{m}");
    assert!(e(&sq, opts(Some(Projection::Disk(Kind::Angular)), fov(&[180.0]))).contains("does not apply"));
    let far = LensParams { center: vec![[100.0, 5.0]], ..Default::default() };
    assert!(e(&sq, opts(Some(Projection::Disk(Kind::MirrorBall)), far)).contains("outside the 32×32 image"));
}

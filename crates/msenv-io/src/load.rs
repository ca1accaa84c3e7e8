//! Reading environments.
//!
//! Formats: Radiance `.hdr` (run-length and flat, via `image`), OpenEXR (what
//! the `exr` crate decodes), PNG and JPEG (8/16-bit, sRGB decoded to linear).
//! Layouts: lat-long (2:1), horizontal cross (4:3), vertical cross (3:4), six
//! face files — detected from the shape, or given — and the disk projections
//! of `msenv_core::projection` (angular map, mirror ball, fisheye, dual
//! fisheye): given, or for a square image whose corners are black, read as an
//! angular map with a warning.

use crate::error::{Error, Result};
use msenv_core::env::Environment;
use msenv_core::image::{CubeFaces, Image};
use msenv_core::metrics::srgb_eotf;
use msenv_core::projection::{self, Kind, LensParams, Mapping, Projected};
use std::io::{BufRead, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// The default bound on decoded pixels per input file: a 16K lat-long
/// (16384×8192 = 2²⁷). Checked against the header before anything is allocated.
pub const DEFAULT_MAX_PIXELS: u64 = 1 << 27;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    LatLong,
    HCross,
    VCross,
    Faces,
    /// A disk projection (`msenv_core::projection`).
    Disk(Kind),
}

impl Projection {
    /// Every name `from_name` takes, for help and errors.
    pub const NAMES: &'static str = "latlong, hcross, vcross, faces, angular, mirrorball, fisheye, dual-fisheye";

    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "latlong" => Some(Self::LatLong),
            "hcross" => Some(Self::HCross),
            "vcross" => Some(Self::VCross),
            "faces" => Some(Self::Faces),
            _ => Kind::from_name(s).map(Self::Disk),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::LatLong => "latlong",
            Self::HCross => "hcross",
            Self::VCross => "vcross",
            Self::Faces => "faces",
            Self::Disk(k) => k.name(),
        }
    }
}

#[derive(Clone, Debug)]
pub struct LoadOptions {
    pub projection: Option<Projection>,
    pub max_pixels: u64,
    /// Field of view, disk centres and radii, view direction of a disk
    /// projection; refused for the other layouts.
    pub lens: LensParams,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self { projection: None, max_pixels: DEFAULT_MAX_PIXELS, lens: LensParams::default() }
    }
}

/// A decoded environment with what the user should hear about it.
pub struct Loaded {
    pub env: Environment,
    pub warnings: Vec<String>,
    /// Source file name(s), for metadata.
    pub source: String,
    pub file_size: (usize, usize),
}

/// Loads one panorama / cross, or six face files (+X, −X, +Y, −Y, +Z, −Z).
pub fn load_environment(paths: &[PathBuf], opts: &LoadOptions) -> Result<Loaded> {
    let faces = matches!(opts.projection, Some(Projection::Faces)) || paths.len() == 6;
    if faces {
        if paths.len() != 6 {
            return Err(Error::Other(format!(
                "--projection faces needs six files in the order +X -X +Y -Y +Z -Z, got {}",
                paths.len()
            )));
        }
        if !opts.lens.is_empty() {
            return Err(Error::Other(
                "--fov, --lens-center, --lens-radius and --view-dir describe a lens: they do not apply to six face files".into(),
            ));
        }
        return load_faces(paths, opts);
    }
    if paths.len() != 1 {
        return Err(Error::Other(format!(
            "expected one environment file (or six face files), got {}",
            paths.len()
        )));
    }
    let path = &paths[0];
    let im = load_image(path, opts.max_pixels)?;
    environment_from_image(path, im, opts)
}

/// Decodes one panorama or cross held in memory, with the same checks,
/// bounds and layout detection as [`load_environment`] on a file; `name`
/// names it in errors and metadata.
pub fn load_environment_bytes(name: &str, bytes: &[u8], opts: &LoadOptions) -> Result<Loaded> {
    if matches!(opts.projection, Some(Projection::Faces)) {
        return Err(Error::Other("--projection faces needs six files in the order +X -X +Y -Y +Z -Z, got 1".into()));
    }
    let path = Path::new(name);
    let im = decode_image(path, &mut std::io::Cursor::new(bytes), opts.max_pixels, true)?;
    environment_from_image(path, im, opts)
}

/// The layout of one decoded image (given, or detected from its shape) → an
/// environment: the lens applied, bad pixels repaired — what
/// `load_environment` does after decoding; public for video frames
/// (`path` names the frame in messages and `Loaded::source`).
pub fn environment_from_image(path: &Path, im: Image, opts: &LoadOptions) -> Result<Loaded> {
    let mut warnings = vec![];
    let (w, h) = (im.width, im.height);
    let proj = match opts.projection {
        Some(p) => p,
        None => detect(&im).map_err(|m| Error::file(path, m))?,
    };
    if opts.projection.is_none() && proj == Projection::Disk(Kind::Angular) {
        warnings.push(format!(
            "{}: a square image with black corners: read as an angular map (Debevec light probe, r = θ/π); \
             pass --projection mirrorball|fisheye if it is one of those",
            path.display()
        ));
    }
    let mut said = vec![];
    let mut env = image_environment(im, proj, &opts.lens, &mut said).map_err(|m| Error::file(path, m))?;
    warnings.extend(said.into_iter().map(|m| format!("{}: {m}", path.display())));
    sanitize(&mut env, path, &mut warnings);
    Ok(Loaded { env, warnings, source: file_name(path), file_size: (w, h) })
}

/// The layout a single image's shape (and, for a square, its black
/// corners) says; an error where it cannot tell.
pub fn detect(im: &Image) -> std::result::Result<Projection, String> {
    let (w, h) = (im.width, im.height);
    if w == 2 * h {
        Ok(Projection::LatLong)
    } else if 3 * w == 4 * h {
        Ok(Projection::HCross)
    } else if 4 * w == 3 * h {
        Ok(Projection::VCross)
    } else if w == h && projection::corners_are_black(im) {
        Ok(Projection::Disk(Kind::Angular))
    } else if w == h {
        Err(format!(
            "is {w}×{h}: a square image is read as an angular map only when it is a lit disk with black corners, \
             and this one is not; pass --projection angular|mirrorball|fisheye to say how to read it \
             (or give six face files for a cube)"
        ))
    } else {
        Err(format!(
            "is {w}×{h}, which fits no environment layout: accepted shapes are 2:1 (lat-long), \
             4:3 (horizontal cube cross), 3:4 (vertical cube cross), a square disk with black corners \
             (angular map), or six square face files; pass --projection {} to say how to read it",
            Projection::NAMES.replace(", ", "|")
        ))
    }
}

/// One decoded image read as `proj` (not `Faces`): the environment, and
/// warnings for what a disk projection leaves uncovered. Errors are bare
/// messages, for the caller to prefix with the file or array name.
pub fn image_environment(
    im: Image,
    proj: Projection,
    lens: &LensParams,
    warnings: &mut Vec<String>,
) -> std::result::Result<Environment, String> {
    let kind = match proj {
        Projection::Disk(k) => k,
        _ if !lens.is_empty() => {
            return Err(format!(
                "--fov, --lens-center, --lens-radius and --view-dir describe a lens: they apply to --projection \
                 angular|mirrorball|fisheye|dual-fisheye, not to {} (pass --projection to say which)",
                proj.name()
            ));
        }
        Projection::LatLong => return Ok(Environment::LatLong(im)),
        Projection::HCross | Projection::VCross => {
            return Ok(Environment::Cube(cross_faces(&im, proj == Projection::HCross)?));
        }
        Projection::Faces => return Err("--projection faces needs six files in the order +X -X +Y -Y +Z -Z".into()),
    };
    let mapping = Mapping::new(kind, lens, im.width, im.height).map_err(|e| e.0)?;
    let closed = mapping.covered_solid_angle();
    let p = Projected::new(im, mapping).map_err(|e| e.0)?;
    let covered = p.covered_solid_angle();
    let full = 4.0 * std::f64::consts::PI;
    if covered < full * (1.0 - 1e-9) {
        let mut why = match kind {
            Kind::MirrorBall => format!(
                "the ball's rim is cut at --fov {:.0}° (directions within {:.0}° of the view direction, behind the ball, are left out)",
                2.0 * p.mapping().disks[0].theta_max.to_degrees(),
                180.0 - p.mapping().disks[0].theta_max.to_degrees()
            ),
            Kind::Fisheye => format!("a {:.0}° lens", 2.0 * p.mapping().disks[0].theta_max.to_degrees()),
            Kind::DualFisheye => "the two lenses leave a gap at the seam".into(),
            Kind::Angular => "the disk".into(),
        };
        if covered < closed * (1.0 - 1e-9) {
            why.push_str("; the lens circle reaches past the image's edge");
        }
        warnings.push(format!(
            "the {} image covers {:.1} % of the sphere ({covered:.3} of 4π = {full:.3} sr): {why}; \
             the other directions hold zero radiance (black)",
            kind.name(),
            100.0 * covered / full
        ));
    }
    Ok(Environment::Projected(p))
}

fn file_name(p: &Path) -> String {
    p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| p.display().to_string())
}

fn sanitize(env: &mut Environment, path: &Path, warnings: &mut Vec<String>) {
    let bad = env.sanitize();
    if bad > 0 {
        warnings.push(format!("{}: {bad} pixels had NaN, ±Inf or negative values (set to 0) or values above {max:e} (clamped)", path.display(), max = msenv_core::image::MAX_RADIANCE));
    }
}

fn load_faces(paths: &[PathBuf], opts: &LoadOptions) -> Result<Loaded> {
    let mut warnings = vec![];
    let mut faces: Vec<Image> = vec![];
    for p in paths {
        let im = load_image(p, opts.max_pixels)?;
        if im.width != im.height {
            return Err(Error::file(p, format!("is {}×{}: a cube face must be square", im.width, im.height)));
        }
        if let Some(first) = faces.first()
            && first.width != im.width
        {
            return Err(Error::file(p, format!("is {}² but the first face is {}²", im.width, first.width)));
        }
        faces.push(im);
    }
    let n = faces[0].width;
    let mut cube = CubeFaces::new(n);
    for (f, im) in faces.iter().enumerate() {
        cube.face_mut(f).copy_from_slice(&im.data);
    }
    let mut env = Environment::Cube(cube);
    sanitize(&mut env, &paths[0], &mut warnings);
    let source = paths.iter().map(|p| file_name(p)).collect::<Vec<_>>().join(",");
    Ok(Loaded { env, warnings, source, file_size: (n, n) })
}

/// Cuts a cross into faces. Horizontal (4:3): `+Y` above `+Z`; the middle row
/// is `−X +Z +X −Z`; `−Y` below `+Z`. Vertical (3:4): the same top three rows
/// with `−Z` below `−Y`, turned 180°. With Vulkan face orientation the
/// unfolded faces meet without flips.
///
/// A cube cross cut into its six faces (horizontal 4:3 or vertical 3:4, the
/// layouts above), for images from files and from memory alike; the error
/// says what is wrong with the shape.
pub fn cross_faces(im: &Image, horizontal: bool) -> std::result::Result<CubeFaces, String> {
    let (n, cells): (usize, [(usize, usize, bool); 6]) = if horizontal {
        if 3 * im.width != 4 * im.height {
            return Err(format!("is {}×{}: a horizontal cross is 4:3", im.width, im.height));
        }
        (im.width / 4, msenv_core::image::HCROSS_CELLS.map(|(x, y)| (x, y, false)))
    } else {
        if 4 * im.width != 3 * im.height {
            return Err(format!("is {}×{}: a vertical cross is 3:4", im.width, im.height));
        }
        (im.width / 3, [(2, 1, false), (0, 1, false), (1, 0, false), (1, 2, false), (1, 1, false), (1, 3, true)])
    };
    if n == 0 {
        return Err("is too small for a cube cross".into());
    }
    let mut cube = CubeFaces::new(n);
    for (f, &(cx, cy, rotated)) in cells.iter().enumerate() {
        let face = cube.face_mut(f);
        for j in 0..n {
            for i in 0..n {
                let (si, sj) = if rotated { (n - 1 - i, n - 1 - j) } else { (i, j) };
                face[j * n + i] = im.get(cx * n + si, cy * n + sj);
            }
        }
    }
    Ok(cube)
}

fn check_size(path: &Path, w: u64, h: u64, max_pixels: u64) -> Result<()> {
    if w == 0 || h == 0 {
        return Err(Error::file(path, format!("header says {w}×{h} pixels: empty image")));
    }
    if w.saturating_mul(h) > max_pixels {
        return Err(Error::file(
            path,
            format!(
                "header says {w}×{h} pixels, more than the limit of {max_pixels} (about {} MiB decoded); \
                 raise it with --max-pixels if the file is genuine",
                max_pixels * 12 / (1 << 20)
            ),
        ));
    }
    Ok(())
}

/// Decodes any supported image to linear RGB f32.
pub fn load_image(path: &Path, max_pixels: u64) -> Result<Image> {
    load_image_with(path, max_pixels, true)
}

/// Decodes an image whose values are data, not colour (a shininess map):
/// 8-bit PNG/JPEG values are taken as they are, `v/255`, not sRGB-decoded.
pub fn load_data_image(path: &Path, max_pixels: u64) -> Result<Image> {
    load_image_with(path, max_pixels, false)
}

fn load_image_with(path: &Path, max_pixels: u64, decode_srgb: bool) -> Result<Image> {
    let f = std::fs::File::open(path).map_err(|e| Error::file(path, format!("cannot open: {e}")))?;
    decode_image(path, &mut std::io::BufReader::new(f), max_pixels, decode_srgb)
}

/// Decodes an HDR/EXR/PNG/JPEG image held in memory, with the same checks
/// and bounds as [`load_image`] on a file; `name` names it in errors.
pub fn load_image_bytes(name: &str, bytes: &[u8], max_pixels: u64) -> Result<Image> {
    decode_image(Path::new(name), &mut std::io::Cursor::new(bytes), max_pixels, true)
}

/// The first 16 bytes of `src` (fewer for a short file; an error for an
/// empty one), rewound after.
fn sniff<R: Read + Seek>(path: &Path, src: &mut R) -> Result<[u8; 16]> {
    let mut head = [0u8; 16];
    let mut n = 0;
    while n < head.len() {
        match src.read(&mut head[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) => return Err(Error::file(path, format!("cannot read: {e}"))),
        }
    }
    if n == 0 {
        return Err(Error::file(path, "is empty (0 bytes)"));
    }
    rewind(path, src)?;
    Ok(head)
}

fn rewind<R: Seek>(path: &Path, src: &mut R) -> Result<()> {
    src.seek(SeekFrom::Start(0)).map(|_| ()).map_err(|e| Error::file(path, format!("cannot read: {e}")))
}

/// The one decoder behind every entry (files and memory): the format is
/// sniffed from the contents, the header's size checked against
/// `max_pixels` before anything is allocated, then the pixels decoded.
fn decode_image<R: BufRead + Seek + Send>(path: &Path, src: &mut R, max_pixels: u64, decode_srgb: bool) -> Result<Image> {
    let head = sniff(path, src)?;
    if head[..4] == [0x76, 0x2f, 0x31, 0x01] {
        return decode_exr(path, src, max_pixels);
    }
    let known = head.starts_with(b"#?") || head.starts_with(b"\x89PNG") || head.starts_with(&[0xFF, 0xD8, 0xFF]);
    if !known {
        return Err(Error::file(path, "is not a Radiance HDR, OpenEXR, PNG or JPEG file (unrecognised contents)"));
    }
    fn reader<'a, R: BufRead + Seek>(path: &Path, src: &'a mut R) -> Result<image::ImageReader<&'a mut R>> {
        rewind(path, src)?;
        image::ImageReader::new(src).with_guessed_format().map_err(|e| Error::file(path, format!("cannot read: {e}")))
    }
    let format = reader(path, src)?.format().ok_or_else(|| {
        Error::file(path, "is not a Radiance HDR, OpenEXR, PNG or JPEG file (unrecognised contents)")
    })?;
    let (w, h) = reader(path, src)?
        .into_dimensions()
        .map_err(|e| Error::file(path, format!("bad {format:?} header: {e}")))?;
    check_size(path, w as u64, h as u64, max_pixels)?;
    let mut r = reader(path, src)?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(w);
    limits.max_image_height = Some(h);
    limits.max_alloc = Some((max_pixels * 32).max(1 << 20));
    r.limits(limits);
    // The decoders are dependencies: a panic of one on a hostile file is
    // this file's error, not msenv's crash (no half-written output follows).
    let decoded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| r.decode()))
        .map_err(|_| Error::file(path, format!("cannot decode {format:?}: the decoder failed on this file (corrupt or hostile data)")))?
        .map_err(|e| Error::file(path, format!("cannot decode {format:?}: {e}")))?;
    let srgb = decode_srgb && matches!(format, image::ImageFormat::Png | image::ImageFormat::Jpeg);
    let rgb = decoded.into_rgb32f();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let raw = rgb.into_raw();
    let data = raw
        .chunks_exact(3)
        .map(|c| if srgb { [c[0], c[1], c[2]].map(|v| srgb_eotf(v as f64) as f32) } else { [c[0], c[1], c[2]] })
        .collect();
    Ok(Image { width: w, height: h, data })
}

fn decode_exr<R: BufRead + Seek + Send>(path: &Path, src: &mut R, max_pixels: u64) -> Result<Image> {
    use exr::prelude::{read, Compression, ReadChannels, ReadLayers};
    let meta = exr::meta::MetaData::read_from_buffered(&mut *src, false)
        .map_err(|e| Error::file(path, format!("not a readable OpenEXR file: {e}")))?;
    let header = meta.headers.first().ok_or_else(|| Error::file(path, "OpenEXR file has no image part"))?;
    let size = header.layer_size;
    check_size(path, size.width() as u64, size.height() as u64, max_pixels)?;
    let compression = header.compression;
    if matches!(compression, Compression::DWAA(_) | Compression::DWAB(_)) {
        return Err(Error::file(
            path,
            format!(
                "uses {compression:?} compression, which this build's OpenEXR decoder does not support; \
                 convert it first, e.g. `oiiotool {0} --compression zip -o out.exr` or \
                 `exrmaketiled`/`exrenvmap` from OpenEXR, or save it from your HDR tool with ZIP or PIZ",
                path.display()
            )
            .replace("DWAA(None)", "DWAA")
            .replace("DWAB(None)", "DWAB"),
        ));
    }
    let names: Vec<String> = header.channels.list.iter().map(|c| c.name.to_string()).collect();
    if !["R", "G", "B"].iter().all(|c| names.iter().any(|n| n == c)) {
        return Err(Error::file(path, format!("OpenEXR file has channels {names:?}; an environment needs R, G and B")));
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |res, _| Image::new(res.width(), res.height()),
            |im: &mut Image, pos, (r, g, b): (f32, f32, f32)| im.set(pos.x(), pos.y(), [r, g, b]),
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered({
            rewind(path, src)?;
            src
        })
        .map_err(|e| Error::file(path, format!("cannot decode OpenEXR: {e}")))?;
    Ok(image.layer_data.channel_data.pixels)
}

/// Decodes an in-memory HDR/PNG/JPEG lat-long panorama (the embedded default).
pub fn load_embedded(name: &str, bytes: &[u8]) -> Result<Loaded> {
    load_environment_bytes(name, bytes, &LoadOptions { projection: Some(Projection::LatLong), ..Default::default() })
}

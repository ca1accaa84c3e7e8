//! Output files: written to a temporary file beside the target, then renamed,
//! so a reader never sees half a file and a failed write leaves nothing.

use crate::error::{Error, Result};
use msenv_core::image::Image;
use std::io::Write;
use std::path::{Path, PathBuf};

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Runs `write` on a temporary path beside `path`, then renames it into place.
pub fn atomic_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, format!("cannot create directory: {e}")))?;
    }
    let tmp = temp_path(path);
    let result = write(&tmp).and_then(|_| {
        std::fs::rename(&tmp, path).map_err(|e| Error::file(path, format!("cannot rename into place: {e}")))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes bytes atomically (fsync before the rename).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp).map_err(|e| Error::file(path, format!("cannot create: {e}")))?;
        f.write_all(bytes).and_then(|_| f.sync_all()).map_err(|e| Error::file(path, format!("cannot write: {e}")))
    })
}

/// Linear RGB as a 32-bit float OpenEXR file (ZIP-compressed).
pub fn write_exr(path: &Path, im: &Image) -> Result<()> {
    use exr::prelude::{Compression, Encoding, Layer, LayerAttributes, SpecificChannels, Vec2, WritableImage};
    atomic_with(path, |tmp| {
        let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
            let c = im.get(p.x(), p.y());
            (c[0], c[1], c[2])
        });
        let mut layer = Layer::new((im.width, im.height), LayerAttributes::default(), Encoding::SMALL_LOSSLESS, channels);
        layer.encoding.compression = Compression::ZIP16;
        exr::image::Image::from_layer(layer)
            .write()
            .to_file(tmp)
            .map_err(|e| Error::file(path, format!("cannot write EXR: {e}")))
    })
}

/// An 8-bit RGB PNG from raw bytes.
pub fn write_png_rgb8(path: &Path, width: usize, height: usize, rgb: &[u8]) -> Result<()> {
    atomic_with(path, |tmp| {
        image::save_buffer_with_format(tmp, rgb, width as u32, height as u32, image::ExtendedColorType::Rgb8, image::ImageFormat::Png)
            .map_err(|e| Error::file(path, format!("cannot write PNG: {e}")))
    })
}

/// 16-bit RGB PNG (values as given, big-endian in the file as PNG requires;
/// the encoder takes native-endian samples).
pub fn write_png_rgb16(path: &Path, width: usize, height: usize, rgb: &[u16]) -> Result<()> {
    let bytes: Vec<u8> = rgb.iter().flat_map(|v| v.to_ne_bytes()).collect();
    atomic_with(path, |tmp| {
        image::save_buffer_with_format(tmp, &bytes, width as u32, height as u32, image::ExtendedColorType::Rgb16, image::ImageFormat::Png)
            .map_err(|e| Error::file(path, format!("cannot write PNG: {e}")))
    })
}

/// Linear RGB as a Radiance HDR (RGBE) file.
pub fn write_hdr(path: &Path, im: &Image) -> Result<()> {
    atomic_with(path, |tmp| {
        let f = std::fs::File::create(tmp).map_err(|e| Error::file(path, format!("cannot create: {e}")))?;
        let mut w = std::io::BufWriter::new(f);
        let px: Vec<image::Rgb<f32>> = im.data.iter().map(|&c| image::Rgb(c.map(|v| v.max(0.0)))).collect();
        image::codecs::hdr::HdrEncoder::new(&mut w)
            .encode(&px, im.width, im.height)
            .map_err(|e| Error::file(path, format!("cannot write HDR: {e}")))?;
        w.flush().map_err(|e| Error::file(path, format!("cannot write: {e}")))
    })
}

//! A map's file: read (msenv's KTX2, with its metadata) and written.

use crate::error::Result;
use msenv_core::layout::Map;
use msenv_core::pixel::Format;
use msenv_io::meta::MapMeta;
use std::path::Path;

/// Reads an msenv map file (KTX2 with msenv metadata).
pub fn read(path: &Path) -> Result<(Map, MapMeta)> {
    Ok(msenv_io::ktx2::read_map(path)?)
}

/// Reads a map file, without its metadata.
pub fn read_map(path: &Path) -> Result<Map> {
    Ok(read(path)?.0)
}

/// The KTX2 bytes of a map in `format` with its metadata.
pub fn to_ktx2(map: &Map, format: Format, meta: &MapMeta) -> Vec<u8> {
    match map {
        Map::Cube(c) => msenv_io::ktx2::cube_bytes(c, format, meta),
        Map::Volume(v) => msenv_io::ktx2::volume_bytes(v, format, meta),
    }
}

/// Writes a map atomically (temporary file, fsync, rename).
pub fn save(map: &Map, path: &Path, format: Format, meta: &MapMeta) -> Result<()> {
    Ok(msenv_io::save::atomic_write(path, &to_ktx2(map, format, meta))?)
}

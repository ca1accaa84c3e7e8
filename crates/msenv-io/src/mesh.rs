//! Meshes from files: Wavefront OBJ (tobj) and glTF 2.0 (.gltf/.glb, the
//! `gltf` crate). Every mesh is validated (indices in range, finite
//! positions) and gets normals where it has none or bad ones.

use crate::error::{Error, Result};
use glam::{Mat4, Vec2, Vec3};
use msenv_core::image::Image;
use msenv_core::render::material::{Colour, MetallicRoughness, ShininessSource, Texture};
use msenv_core::render::mesh::Mesh;
use std::path::Path;

/// Refuse meshes beyond this many triangles before allocating for them:
/// an OBJ's faces are counted as its indices are checked, before tobj
/// reads it; a glTF's from its accessors, every node's instance included,
/// before a buffer is read (and an OBJ over ~600 MB by its size alone).
pub const MAX_TRIANGLES: usize = 50_000_000;

/// A loaded model: one mesh (all primitives merged in world space of the
/// file) and, for glTF, the first primitive's material.
pub struct Model {
    pub mesh: Mesh,
    pub material: Option<MetallicRoughness>,
    pub warnings: Vec<String>,
}

pub fn load_model(path: &Path) -> Result<Model> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let mut model = match ext.as_str() {
        "obj" => load_obj(path)?,
        "gltf" | "glb" => load_gltf(path)?,
        _ => return Err(Error::file(path, "unknown model format (expected .obj, .gltf or .glb)")),
    };
    model.mesh.validate().map_err(|e| Error::file(path, e))?;
    let fixed = model.mesh.repair_normals();
    let n = model.mesh.positions.len();
    if fixed > 0 && fixed < n {
        model.warnings.push(format!("{}: {fixed} of {n} normals were zero or not finite; recomputed from the faces", path.display()));
    }
    Ok(model)
}

fn load_obj(path: &Path) -> Result<Model> {
    let meta = std::fs::metadata(path).map_err(|e| Error::file(path, format!("cannot open: {e}")))?;
    // An OBJ face line is ≥ 6 bytes: a cheap bound before tobj allocates.
    if meta.len() / 6 > MAX_TRIANGLES as u64 * 2 {
        return Err(Error::file(path, "too large for a mesh"));
    }
    let text = std::fs::read(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    let triangles = check_obj_indices(&text).map_err(|m| Error::file(path, format!("not a valid OBJ file: {m}")))?;
    if triangles > MAX_TRIANGLES as u64 {
        return Err(Error::file(path, format!("too many triangles: {triangles}; the bound for a mesh is {MAX_TRIANGLES}")));
    }
    let opts = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    // Materials are not used (a scene gives them), so no `mtllib` is read:
    // it may name any file (`/dev/zero`: a read that never ends).
    let (models, _) = tobj::load_obj_buf(&mut &text[..], &opts, |_| Err(tobj::LoadError::OpenFileFailed))
        .map_err(|e| Error::file(path, format!("not a valid OBJ file: {e}")))?;
    let mut mesh = Mesh::default();
    let mut all_uv = true;
    for m in &models {
        let m = &m.mesh;
        let nv = m.positions.len() / 3;
        let mut part = Mesh {
            positions: m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])).collect(),
            normals: if m.normals.len() == 3 * nv { m.normals.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])).collect() } else { vec![] },
            // OBJ's v runs up the image; ours (and glTF's) down.
            uvs: if m.texcoords.len() == 2 * nv { m.texcoords.chunks_exact(2).map(|p| Vec2::new(p[0], 1.0 - p[1])).collect() } else { vec![] },
            indices: m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        };
        if part.normals.is_empty() {
            part.repair_normals();
        }
        all_uv &= part.uvs.len() == nv;
        mesh.append(&part);
    }
    if !all_uv {
        mesh.uvs.clear();
    }
    Ok(Model { mesh, material: None, warnings: vec![] })
}

/// Every face, line and point index in range, checked before tobj sees it:
/// tobj 4.0 resolves a negative index past the start, or one near
/// `isize::MAX`, to a wrapped `usize` and overflows multiplying it (a panic
/// with overflow checks on; found by the `obj` fuzz target). A negative
/// index counts back from the elements read so far, a positive one may name
/// any element of the file.
/// Returns the triangles the faces will make.
fn check_obj_indices(text: &[u8]) -> std::result::Result<u64, String> {
    const KINDS: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    let lines = || text.split(|&b| b == b'\n').map(|l| std::str::from_utf8(l).unwrap_or(""));
    let count = |kind: &str| lines().filter(|l| l.split_whitespace().next() == Some(kind)).count() as i64;
    let total = [count("v"), count("vt"), count("vn")];
    let mut seen = [0i64; 3];
    let mut triangles = 0u64;
    for (n, line) in lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => seen[0] += 1,
            Some("vt") => seen[1] += 1,
            Some("vn") => seen[2] += 1,
            Some(kind @ ("f" | "l" | "p")) => {
                let mut corners = 0u64;
                for word in words {
                    corners += 1;
                    for (k, ix) in word.split('/').enumerate().take(3) {
                        let Ok(i) = ix.parse::<i64>() else { continue };
                        if !(i > 0 && i <= total[k] || i < 0 && i.unsigned_abs() <= seen[k] as u64) {
                            return Err(format!(
                                "line {}: {} index {i} is out of range ({} so far, {} in the file)",
                                n + 1,
                                KINDS[k],
                                seen[k],
                                total[k]
                            ));
                        }
                    }
                }
                // tobj fans a face of k corners into k − 2 triangles.
                if kind == "f" {
                    triangles += corners.saturating_sub(2);
                }
            }
            _ => {}
        }
    }
    Ok(triangles)
}

fn image_to_texture(img: &gltf::image::Data, path: &Path) -> Result<Texture> {
    use gltf::image::Format;
    let (w, h) = (img.width as usize, img.height as usize);
    let ch = match img.format {
        Format::R8 => 1,
        Format::R8G8 => 2,
        Format::R8G8B8 => 3,
        Format::R8G8B8A8 => 4,
        f => return Err(Error::file(path, format!("texture format {f:?} is not supported (8-bit textures only)"))),
    };
    if img.pixels.len() != w * h * ch {
        return Err(Error::file(path, "texture size does not match its data"));
    }
    let data = img.pixels.chunks_exact(ch).map(|p| std::array::from_fn(|c| p[c.min(ch - 1)] as f32 / 255.0)).collect();
    Ok(Texture { width: w, height: h, data })
}

/// External buffers and images (a glTF URI) larger than this are refused
/// before reading.
pub const MAX_RESOURCE_BYTES: u64 = 1 << 30;

/// `gltf::import`, with the checks it lacks made first (some found by the
/// `gltf` fuzz target, the others reading gltf's code beside it): a GLB
/// length below its header underflows, gltf-json 1.4's validation indexes a primitive's
/// POSITION accessor before checking that it exists, its URI decoding
/// unwraps (`%FF` panics), an image's buffer view is sliced unchecked, and a
/// URI may name any file (`/dev/zero`: a read that never ends).
fn import_gltf(path: &Path) -> Result<(gltf::Document, Vec<gltf::buffer::Data>, Vec<gltf::image::Data>)> {
    let bad = |m: String| Error::file(path, format!("not a valid glTF file: {m}"));
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    // gltf subtracts the 12-byte header from the GLB's length unchecked.
    if let Some(h) = bytes.strip_prefix(b"glTF").and_then(|h| h.get(4..8)) {
        let length = u32::from_le_bytes(h.try_into().unwrap());
        if length < 12 {
            return Err(bad(format!("the GLB header gives a length of {length} bytes, less than the header's 12")));
        }
    }
    let gltf::Gltf { document, blob } = gltf::Gltf::from_slice_without_validation(&bytes).map_err(|e| bad(e.to_string()))?;
    let json = document.into_json();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, a) in &prim.attributes {
                if a.value() >= json.accessors.len() {
                    return Err(bad(format!(
                        "mesh {m} primitive {p}: attribute {semantic:?} names accessor {} of {}",
                        a.value(),
                        json.accessors.len()
                    )));
                }
            }
        }
    }
    // gltf's `Image::source` unwraps: a buffer view needs a MIME type, and
    // an image needs a buffer view or a URI (found by the `gltf` target).
    for (k, im) in json.images.iter().enumerate() {
        match (&im.buffer_view, &im.mime_type, &im.uri) {
            (Some(_), Some(_), _) | (None, _, Some(_)) => {}
            (Some(_), None, _) => return Err(bad(format!("image {k} has a bufferView but no mimeType"))),
            (None, _, None) => return Err(bad(format!("image {k} has neither a uri nor a bufferView"))),
        }
    }
    let document = gltf::Document::from_json(json).map_err(|e| bad(e.to_string()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let uris = document.buffers().filter_map(|b| match b.source() {
        gltf::buffer::Source::Uri(u) => Some(u),
        gltf::buffer::Source::Bin => None,
    });
    let image_uris = document.images().filter_map(|i| match i.source() {
        gltf::image::Source::Uri { uri, .. } => Some(uri),
        gltf::image::Source::View { .. } => None,
    });
    for uri in uris.chain(image_uris) {
        check_uri(base, uri).map_err(bad)?;
    }
    for (k, image) in document.images().enumerate() {
        if let gltf::image::Source::View { view, .. } = image.source()
            && view.offset().checked_add(view.length()).is_none_or(|end| end > view.buffer().length())
        {
            return Err(bad(format!("image {k}: its buffer view runs past buffer {}", view.buffer().index())));
        }
    }
    let buffers = gltf::import_buffers(&document, Some(base), blob).map_err(|e| bad(e.to_string()))?;
    let images = gltf::import_images(&document, Some(base), &buffers).map_err(|e| bad(e.to_string()))?;
    Ok((document, buffers, images))
}

/// The accessors msenv reads, checked before gltf's reader sees them (it
/// asserts the element type, subtracts 1 from the count and adds offsets
/// unchecked: panics, found by the `gltf` fuzz target): the type the
/// attribute needs, at least one element, a stride no smaller than an
/// element, every element inside its buffer view and the view inside its
/// buffer. Sparse accessors are refused.
fn check_accessors(prim: &gltf::Primitive) -> std::result::Result<(), String> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    use gltf::mesh::Semantic;
    let wanted: [(&str, Option<gltf::Accessor>, D, &[T]); 4] = [
        ("POSITION", prim.get(&Semantic::Positions), D::Vec3, &[T::F32]),
        ("NORMAL", prim.get(&Semantic::Normals), D::Vec3, &[T::F32]),
        ("TEXCOORD_0", prim.get(&Semantic::TexCoords(0)), D::Vec2, &[T::F32, T::U8, T::U16]),
        ("indices", prim.indices(), D::Scalar, &[T::U8, T::U16, T::U32]),
    ];
    for (what, a, dims, types) in wanted {
        let Some(a) = a else { continue };
        let bad = |m: String| Err(format!("primitive {}: {what} (accessor {}) {m}", prim.index(), a.index()));
        if a.dimensions() != dims || !types.contains(&a.data_type()) {
            return bad(format!("is {:?} {:?}; expected {dims:?} of {types:?}", a.dimensions(), a.data_type()));
        }
        if a.sparse().is_some() {
            return bad("is sparse, which msenv does not read".into());
        }
        if a.count() == 0 {
            return bad("has no elements".into());
        }
        let Some(view) = a.view() else { continue };
        let stride = view.stride().unwrap_or(a.size());
        if stride < a.size() {
            return bad(format!("has a stride of {stride} bytes for {}-byte elements", a.size()));
        }
        let end = stride.checked_mul(a.count() - 1).and_then(|x| x.checked_add(a.offset())).and_then(|x| x.checked_add(a.size()));
        if end.is_none_or(|e| e > view.length()) {
            return bad(format!("runs past its buffer view ({} bytes)", view.length()));
        }
        if view.offset().checked_add(view.length()).is_none_or(|e| e > view.buffer().length()) {
            return bad(format!("has a buffer view that runs past buffer {}", view.buffer().index()));
        }
    }
    Ok(())
}

/// A URI gltf would read: `data:` is in the file itself; `file:` and
/// relative ones (percent-decoded, as gltf decodes them) must name a
/// regular file of at most [`MAX_RESOURCE_BYTES`].
fn check_uri(base: &Path, uri: &str) -> std::result::Result<(), String> {
    let target = if uri.contains(':') {
        match uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
            Some(rest) => std::path::PathBuf::from(rest),
            None => return Ok(()), // data: (decoded in memory), or a scheme gltf refuses itself
        }
    } else {
        base.join(percent_decoded(uri).ok_or_else(|| format!("URI {uri:?} is not UTF-8 once percent-decoded"))?)
    };
    match std::fs::metadata(&target) {
        Ok(m) if m.is_file() && m.len() <= MAX_RESOURCE_BYTES => Ok(()),
        Ok(m) if m.is_file() => Err(format!("URI {uri:?}: {} is {} bytes, more than the limit of {MAX_RESOURCE_BYTES}", target.display(), m.len())),
        Ok(_) => Err(format!("URI {uri:?}: {} is not a regular file", target.display())),
        Err(e) => Err(format!("URI {uri:?}: cannot read {}: {e}", target.display())),
    }
}

/// `%XX` sequences decoded; None when the result is not UTF-8.
fn percent_decoded(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        match (b[i], b.get(i + 1).and_then(|&c| hex(c)), b.get(i + 2).and_then(|&c| hex(c))) {
            (b'%', Some(h), Some(l)) => {
                out.push((h * 16 + l) as u8);
                i += 3;
            }
            (c, _, _) => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

fn load_gltf(path: &Path) -> Result<Model> {
    let (doc, buffers, images) = import_gltf(path)?;
    let mut mesh = Mesh::default();
    let mut material = None;
    let scene = doc.default_scene().or_else(|| doc.scenes().next()).ok_or_else(|| Error::file(path, "glTF file has no scene"))?;
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    // The node hierarchy must be a forest: a node reached twice is a cycle
    // (children = [itself]: an endless walk, found by the `gltf` fuzz target)
    // or a shared child.
    let mut seen = vec![false; doc.nodes().len()];
    let mut instances: Vec<(gltf::Mesh, Mat4)> = vec![];
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut seen[node.index()], true) {
            return Err(Error::file(path, format!("not a valid glTF file: node {} is reached twice (its hierarchy has a cycle or a shared child)", node.index())));
        }
        let m = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        for c in node.children() {
            stack.push((c, m));
        }
        if let Some(gm) = node.mesh() {
            instances.push((gm, m));
        }
    }
    // Every node instancing a mesh adds its triangles again: count them all
    // from the accessors' declared counts, before any is read (a small file
    // whose nodes all name one large mesh would otherwise be an allocation
    // bomb).
    let triangles: u64 = instances
        .iter()
        .flat_map(|(gm, _)| gm.primitives())
        .filter(|p| p.mode() == gltf::mesh::Mode::Triangles)
        .map(|p| p.indices().or_else(|| p.get(&gltf::Semantic::Positions)).map_or(0, |a| a.count() as u64 / 3))
        .sum();
    if triangles > MAX_TRIANGLES as u64 {
        return Err(Error::file(path, format!("too many triangles: {triangles} with every node's instance counted; the bound for a mesh is {MAX_TRIANGLES}")));
    }
    for (gm, m) in instances {
        for prim in gm.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            check_accessors(&prim).map_err(|m| Error::file(path, m))?;
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| Error::file(path, "a primitive has no POSITION attribute"))?
                .map(Vec3::from)
                .collect();
            let n = positions.len();
            let normals: Vec<Vec3> = reader.read_normals().map(|it| it.map(Vec3::from).collect()).unwrap_or_default();
            let uvs: Vec<Vec2> = reader.read_tex_coords(0).map(|t| t.into_f32().map(Vec2::from).collect()).unwrap_or_default();
            let flat: Vec<u32> = match reader.read_indices() {
                Some(ix) => ix.into_u32().collect(),
                None => (0..n as u32).collect(),
            };
            if !flat.len().is_multiple_of(3) {
                return Err(Error::file(path, format!("a primitive has {} indices, not a multiple of 3", flat.len())));
            }
            let mut part = Mesh { positions, normals, uvs, indices: flat.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect() };
            part.validate().map_err(|e| Error::file(path, e))?;
            part.repair_normals();
            part.transform(m);
            mesh.append(&part);
            if material.is_none() {
                material = Some(gltf_material(&prim.material(), &images, path)?);
            }
        }
    }
    if mesh.indices.is_empty() {
        return Err(Error::file(path, "glTF file has no triangle meshes"));
    }
    Ok(Model { mesh, material, warnings: vec![] })
}

/// A glTF material as it is: base colour (`baseColorFactor` × the sRGB-decoded
/// `baseColorTexture`), metallic (`metallicFactor` × the blue channel of
/// `metallicRoughnessTexture`) and perceptual roughness (`roughnessFactor`
/// × its green channel). A Phong scene reads it through
/// `MetallicRoughness::material` with the roughness converted per sample by
/// the one roughness → shininess function; a GGX scene reads it as it is.
fn gltf_material(m: &gltf::Material, images: &[gltf::image::Data], path: &Path) -> Result<MetallicRoughness> {
    let pbr = m.pbr_metallic_roughness();
    let b = pbr.base_color_factor();
    let (mf, rf) = (pbr.metallic_factor(), pbr.roughness_factor());
    let mut mat = MetallicRoughness {
        base: Colour::Const([b[0], b[1], b[2]]),
        metallic: Colour::Const([mf; 3]),
        roughness: ShininessSource::roughness(rf as f64),
    };
    if let Some(info) = pbr.base_color_texture() {
        let img = images.get(info.texture().source().index()).ok_or_else(|| Error::file(path, "base colour texture image missing"))?;
        let t = image_to_texture(img, path)?;
        let lin = |v: f32| msenv_core::metrics::srgb_eotf(v as f64) as f32;
        mat.base = Colour::Texture(Texture { width: t.width, height: t.height, data: t.data.iter().map(|p| std::array::from_fn(|c| lin(p[c]) * b[c])).collect() });
    }
    if let Some(info) = pbr.metallic_roughness_texture() {
        let img = images.get(info.texture().source().index()).ok_or_else(|| Error::file(path, "metallic-roughness texture image missing"))?;
        let t = image_to_texture(img, path)?;
        let channel = |k: usize, f: f32| Texture { width: t.width, height: t.height, data: t.data.iter().map(|p| [p[k] * f; 3]).collect() };
        mat.roughness = ShininessSource::Roughness(channel(1, rf));
        mat.metallic = Colour::Texture(channel(2, mf));
    }
    Ok(mat)
}

/// `Image` → `Texture` (same layout).
pub fn texture_from_image(im: Image) -> Texture {
    Texture { width: im.width, height: im.height, data: im.data }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The triangles the faces make, counted as tobj will fan them (a
    /// quad is two, a pentagon three; lines and points none): the count
    /// the OBJ bound is checked on before tobj reads the file.
    #[test]
    fn obj_faces_are_counted_as_the_triangles_they_make() {
        let text = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 0\nf 1 2 3\nf 1 2 3 4\nf 1 2 3 4 5\nl 1 2\np 3\nf 1 2\n";
        assert_eq!(check_obj_indices(text), Ok(1 + 2 + 3));
        assert!(check_obj_indices(b"v 0 0 0\nf 1 2 9\n").is_err());
    }
}

//! glTF 2.0 binary (.glb) writing, for the web viewer: one mesh (positions,
//! normals, texture coordinates, u32 indices) per file, in the frame the
//! mesh is already in. Written by hand because the `gltf` crate reads only;
//! what it writes is read back by that crate in the tests (and by three.js's
//! GLTFLoader in the web tests).

use msenv_core::render::mesh::Mesh;
use serde_json::json;

const MAGIC: u32 = 0x4654_6C67; // "glTF"
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// The .glb bytes of `mesh`. A mesh without normals or texture coordinates
/// (one entry per position) is written without them.
pub fn mesh_glb(mesh: &Mesh, name: &str) -> Vec<u8> {
    let n = mesh.positions.len();
    let mut bin: Vec<u8> = vec![];
    let mut views = vec![];
    let mut push = |bytes: &[u8], target: u32| {
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target }));
        views.len() - 1
    };
    let f32s = |v: &mut Vec<u8>, xs: &[f32]| xs.iter().for_each(|x| v.extend_from_slice(&x.to_le_bytes()));
    let mut pos = vec![];
    for p in &mesh.positions {
        f32s(&mut pos, &p.to_array());
    }
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in &mesh.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if n == 0 {
        (lo, hi) = ([0.0; 3], [0.0; 3]);
    }
    let pv = push(&pos, ARRAY_BUFFER);
    let mut accessors = vec![json!({ "bufferView": pv, "componentType": FLOAT, "count": n, "type": "VEC3", "min": lo, "max": hi })];
    let mut attributes = serde_json::Map::new();
    attributes.insert("POSITION".into(), json!(0));
    if mesh.normals.len() == n && n > 0 {
        let mut b = vec![];
        for v in &mesh.normals {
            f32s(&mut b, &v.to_array());
        }
        let v = push(&b, ARRAY_BUFFER);
        accessors.push(json!({ "bufferView": v, "componentType": FLOAT, "count": n, "type": "VEC3" }));
        attributes.insert("NORMAL".into(), json!(accessors.len() - 1));
    }
    if mesh.uvs.len() == n && n > 0 {
        let mut b = vec![];
        for v in &mesh.uvs {
            f32s(&mut b, &v.to_array());
        }
        let v = push(&b, ARRAY_BUFFER);
        accessors.push(json!({ "bufferView": v, "componentType": FLOAT, "count": n, "type": "VEC2" }));
        attributes.insert("TEXCOORD_0".into(), json!(accessors.len() - 1));
    }
    let idx: Vec<u8> = mesh.indices.iter().flatten().flat_map(|i| i.to_le_bytes()).collect();
    let iv = push(&idx, ELEMENT_ARRAY_BUFFER);
    accessors.push(json!({ "bufferView": iv, "componentType": UNSIGNED_INT, "count": mesh.indices.len() * 3, "type": "SCALAR" }));
    let doc = json!({
        "asset": { "version": "2.0", "generator": concat!("msenv ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "name": name }],
        "meshes": [{ "name": name, "primitives": [{ "attributes": attributes, "indices": accessors.len() - 1, "mode": 4 }] }],
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": views,
        "accessors": accessors,
    });
    let mut js = serde_json::to_vec(&doc).expect("JSON of numbers and strings");
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    for w in [MAGIC, 2, total as u32, js.len() as u32, CHUNK_JSON] {
        out.extend_from_slice(&w.to_le_bytes());
    }
    out.extend_from_slice(&js);
    for w in [bin.len() as u32, CHUNK_BIN] {
        out.extend_from_slice(&w.to_le_bytes());
    }
    out.extend_from_slice(&bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What msenv writes, the `gltf` crate reads back to the same numbers.
    #[test]
    fn a_sphere_round_trips_through_the_gltf_crate() {
        let mut m = Mesh::sphere(24, 12);
        m.transform(msenv_core::render::mesh::model_matrix([0.5, 0.0, -1.0], [10.0, 20.0, 0.0], [2.0, 1.0, 1.0]));
        let bytes = mesh_glb(&m, "sphere");
        let (doc, buffers, _) = gltf::import_slice(&bytes).unwrap();
        let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
        let r = prim.reader(|b| Some(&buffers[b.index()]));
        let pos: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
        let nrm: Vec<[f32; 3]> = r.read_normals().unwrap().collect();
        let uv: Vec<[f32; 2]> = r.read_tex_coords(0).unwrap().into_f32().collect();
        let idx: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
        assert_eq!(pos, m.positions.iter().map(|p| p.to_array()).collect::<Vec<_>>());
        assert_eq!(nrm, m.normals.iter().map(|p| p.to_array()).collect::<Vec<_>>());
        assert_eq!(uv, m.uvs.iter().map(|p| p.to_array()).collect::<Vec<_>>());
        assert_eq!(idx, m.indices.iter().flatten().copied().collect::<Vec<_>>());
    }
}

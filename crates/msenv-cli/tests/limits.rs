//! The limits issue 15 states, as tests: the bake's peak memory within
//! 4 × (decoded input + output), and meshes beyond the triangle bound
//! (`msenv_io::mesh::MAX_TRIANGLES`) refused by name before they are
//! allocated — by an OBJ's size, and by a glTF's triangles counted over
//! every node that instances a mesh (a small file naming one mesh many
//! times would otherwise be an allocation bomb).

use std::path::Path;
use std::process::{Command, Output};
use std::time::Instant;

fn msenv(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_msenv")).args(args).env("MSENV_NO_PROGRESS", "1").output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn sky(path: &Path, w: usize, h: usize) {
    let im = msenv_core::image::Image::from_fn(w, h, |x, y| {
        let d = msenv_core::dir::latlong_texel_dir(x, y, w, h);
        let sun = if d.dot(glam::DVec3::new(0.3, 0.8, -0.5).normalize()) > 0.999 { 2000.0 } else { 0.0 };
        [(1.0 + d.y) as f32 + sun, 0.5 + 0.1 * ((x / 7 + y / 5) % 3) as f32, (1.0 - 0.5 * d.x) as f32]
    });
    msenv_io::save::write_hdr(path, &im).unwrap();
}

/// A 4096×2048 panorama (96 MiB decoded) baked at the defaults, both
/// layouts: `bake` reports its peak RSS (the high-water mark) against the
/// decoded input and the output, and it is within the bound. (The largest
/// the bounds allow, 16K, is measured by hand: docs/PERFORMANCE.md.)
#[test]
fn a_large_panorama_bakes_within_the_peak_memory_bound() {
    let tmp = tempfile::tempdir().unwrap();
    let pano = tmp.path().join("large.hdr");
    sky(&pano, 4096, 2048);
    let out = tmp.path().join("maps");
    let o = msenv(&["bake", pano.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    let Some(line) = e.lines().find(|l| l.contains("peak memory")) else {
        eprintln!("SKIPPED: no peak-RSS figure on this platform: {e}");
        return;
    };
    let ratio: f64 = line.split(" = ").nth(1).and_then(|r| r.split(' ').next()).and_then(|r| r.parse().ok()).unwrap_or_else(|| panic!("{line}"));
    eprintln!("{line}");
    assert!(ratio > 1.0 && ratio <= 4.0, "peak memory {ratio} × (decoded input + output), the bound is 4: {line}");
}

fn scene_with_mesh(dir: &Path, mesh: &Path) -> std::path::PathBuf {
    let env = dir.join("sky.hdr");
    sky(&env, 64, 32);
    let text = format!(
        "[camera]\nposition = [0, 0.3, 3]\nwidth = 24\nheight = 18\n[environment]\nfile = {:?}\n[[object]]\nmesh = {:?}\n[object.material]\nks = 0.8\nshininess = 50\n",
        env.to_str().unwrap(),
        mesh.to_str().unwrap()
    );
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// An OBJ too large for the bound (a sparse file: no disk is used) is
/// refused by its size before a byte is read.
#[test]
fn an_obj_beyond_the_triangle_bound_is_refused_before_reading() {
    let tmp = tempfile::tempdir().unwrap();
    let obj = tmp.path().join("huge.obj");
    let f = std::fs::File::create(&obj).unwrap();
    f.set_len(12 * msenv_io::mesh::MAX_TRIANGLES as u64 + 12).unwrap();
    drop(f);
    let s = scene_with_mesh(tmp.path(), &obj);
    let out = tmp.path().join("out.exr");
    let t = Instant::now();
    let o = msenv(&["render", s.to_str().unwrap(), "--device", "cpu", "-o", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(e.contains("huge.obj") && e.contains("too large for a mesh") && !e.contains("panicked"), "{e}");
    assert!(t.elapsed().as_secs_f64() < 10.0, "refused before reading: {:?}", t.elapsed());
    assert!(!out.exists());
}

/// A glTF of 36 KB whose 50 001 nodes all instance one 1000-triangle mesh:
/// 5.0001·10⁷ triangles once every instance is counted, over the bound; it
/// is refused naming the file, the count and the bound, before a triangle
/// is read.
#[test]
fn a_gltf_whose_instances_exceed_the_triangle_bound_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let tris = 1000usize;
    let nodes = msenv_io::mesh::MAX_TRIANGLES / tris + 1;
    // Positions only (no indices): three vertices per triangle.
    let mut bin = Vec::with_capacity(tris * 3 * 12);
    for t in 0..tris {
        for (x, y) in [(0.0f32, 0.0f32), (1.0, 0.0), (0.0, 1.0)] {
            for v in [x, y, t as f32 / tris as f32] {
                bin.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    std::fs::write(tmp.path().join("mesh.bin"), &bin).unwrap();
    let node_list: Vec<String> = (0..nodes).map(|_| "{\"mesh\":0}".to_string()).collect();
    let roots: Vec<String> = (0..nodes).map(|i| i.to_string()).collect();
    let json = format!(
        concat!(
            "{{\"asset\":{{\"version\":\"2.0\"}},\"scene\":0,\"scenes\":[{{\"nodes\":[{}]}}],\"nodes\":[{}],",
            "\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":0}}}}]}}],",
            "\"accessors\":[{{\"bufferView\":0,\"componentType\":5126,\"count\":{},\"type\":\"VEC3\",\"min\":[0,0,0],\"max\":[1,1,1]}}],",
            "\"bufferViews\":[{{\"buffer\":0,\"byteLength\":{}}}],\"buffers\":[{{\"uri\":\"mesh.bin\",\"byteLength\":{}}}]}}"
        ),
        roots.join(","),
        node_list.join(","),
        tris * 3,
        bin.len(),
        bin.len()
    );
    let gltf = tmp.path().join("instances.gltf");
    std::fs::write(&gltf, json).unwrap();
    let s = scene_with_mesh(tmp.path(), &gltf);
    let out = tmp.path().join("out.exr");
    let t = Instant::now();
    let o = msenv(&["render", s.to_str().unwrap(), "--device", "cpu", "-o", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    let want = format!("too many triangles: {} with every node's instance counted; the bound for a mesh is {}", nodes * tris, msenv_io::mesh::MAX_TRIANGLES);
    assert!(e.contains("instances.gltf") && e.contains(&want) && !e.contains("panicked"), "{e}");
    assert!(t.elapsed().as_secs_f64() < 20.0, "refused before reading the instances: {:?}", t.elapsed());
    assert!(!out.exists());
}

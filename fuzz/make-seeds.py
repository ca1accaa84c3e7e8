#!/usr/bin/env python3
"""Writes the hand-made seeds of fuzz/corpus/ (the copied ones are listed in
fuzz/corpus/README.md). Tiny on purpose: each a few hundred bytes at most,
so every execution is fast. Run from the repository root; idempotent."""
import json, os, struct, zlib

C = "fuzz/corpus"

def put(target, name, data):
    os.makedirs(f"{C}/{target}", exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(f"{C}/{target}/{name}", "wb") as f:
        f.write(data)

# --- Radiance HDR: flat and new-style run-length scanlines -----------------
def hdr_flat(w, h, texel=b"\x80\x40\x20\x81"):
    return b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y %d +X %d\n" % (h, w) + texel * (w * h)

def hdr_rle(w, h):
    out = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\nEXPOSURE=1.0\n\n-Y %d +X %d\n" % (h, w)
    for y in range(h):
        out += bytes([2, 2, w >> 8, w & 255])
        for c in range(4):
            # one run of w values (w <= 127), then nothing: the run-length form
            out += bytes([128 + w, (y * 16 + c * 40) & 255 if c < 3 else 129])
    return out

for (w, h) in [(1, 1), (2, 1), (3, 1), (8, 4), (4, 3), (3, 4)]:
    put("image_hdr", f"flat_{w}x{h}.hdr", hdr_flat(w, h))
put("image_hdr", "rle_16x8.hdr", hdr_rle(16, 8))
put("image_hdr", "rle_12x9.hdr", hdr_rle(12, 9))
put("image_hdr", "flipped_axes.hdr", b"#?RGBE\nFORMAT=32-bit_rle_rgbe\n\n+Y 1 -X 2\n" + b"\x10\x20\x30\x80" * 2)

# --- PNG: 8/16-bit, grey, RGB, RGBA, palette -----------------------------------
def png(w, h, colour_type, depth, rows, plte=None):
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    raw = b"".join(b"\x00" + r for r in rows)
    out = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour_type, 0, 0, 0))
    if plte:
        out += chunk(b"PLTE", plte)
    return out + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")

put("image_png_jpg", "rgb8_2x1.png", png(2, 1, 2, 8, [b"\xff\x00\x00\x00\x80\xff"]))
put("image_png_jpg", "rgb16_4x3.png", png(4, 3, 2, 16, [bytes(range(24))] * 3))
put("image_png_jpg", "grey8_8x4.png", png(8, 4, 0, 8, [bytes(range(0, 256, 32))] * 4))
put("image_png_jpg", "rgba8_3x4.png", png(3, 4, 6, 8, [bytes(range(12))] * 4))
put("image_png_jpg", "palette_2x1.png", png(2, 1, 3, 8, [b"\x00\x01"], plte=b"\x00\x00\x00\xff\xff\xff"))

# --- OBJ -----------------------------------------------------------------------
put("obj", "triangle.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
put("obj", "quad_normals_uvs.obj", "o quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "vn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n")
put("obj", "negative_indices_groups.obj", "g a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\ng b\nv 0 0 1\nf 1 2 -1\ns 1\n")
put("obj", "mtllib.obj", "mtllib m.mtl\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2//1 3//1\nvn 0 0 1\n")

# --- glTF / GLB: one triangle, JSON with a data: buffer, and binary ----------------
pos = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
idx = struct.pack("<3H", 0, 1, 2) + b"\x00\x00"
bin_ = pos + idx
def doc(uri):
    buf = {"byteLength": len(bin_)}
    if uri:
        buf["uri"] = uri
    return {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "translation": [0, 1, 0], "children": []}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 0.5, 0.2, 1], "metallicFactor": 0.3, "roughnessFactor": 0.6}}],
        "buffers": [buf],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}],
    }
import base64
put("gltf", "triangle_data_uri.gltf", json.dumps(doc("data:application/octet-stream;base64," + base64.b64encode(bin_).decode())))
put("gltf", "triangle_relative_uri.gltf", json.dumps(doc("Cube.bin")).replace('"byteLength": 44', '"byteLength": 44'))
js = json.dumps(doc(None)).encode()
js += b" " * (-len(js) % 4)
b2 = bin_ + b"\x00" * (-len(bin_) % 4)
glb = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(b2)) + struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(b2), 0x004E4942) + b2
put("gltf", "triangle.glb", glb)

# --- Scene TOML (the fuzz target's scratch directory has env.hdr, m.obj, tex.png, s.exr)
put("scene", "builtin_sphere.toml", """[camera]
position = [0, 0.5, 3]
width = 64
height = 48
[environment]
file = "env.hdr"
rotation_deg = 30
[[object]]
mesh = "sphere"
[object.material]
kd = 0.1
ks = [0.9, 0.9, 0.9]
shininess = 200
""")
put("scene", "obj_textures.toml", """[camera]
kind = "orthographic"
position = [0, 0, 5]
target = [0, 0, 0]
up = [0, 1, 0]
view_height = 2
width = 32
height = 32
[environment]
file = "env.hdr"
exposure = 1.5
[[object]]
mesh = "m.obj"
scale = [1, 2, 1]
rotate_deg = [10, 20, 30]
translate = [0, 0, -1]
[object.material]
kd = { file = "tex.png" }
shininess_map = { file = "tex.png", min = 1, max = 1024 }
[[object]]
mesh = "plane"
detail = 2
[object.material]
ks = { file = "s.exr" }
shininess_map = { file = "s.exr" }
""")
put("scene", "roughness_torus.toml", """[camera]
position = [1, 1, 1]
fov_y_deg = 60
[environment]
file = "env.hdr"
[[object]]
mesh = "torus"
scale = 0.5
[object.material]
roughness = 0.3
""")

# --- Journal lines (bake-seq's manifest.jsonl) -------------------------------------------
def entry(frame, file="0001.cube.ktx2", nbytes=9, sha="0" * 64):
    return json.dumps({"frame": frame, "source": f"{frame:04}.exr", "source_bytes": 100, "source_sha256": "ab" * 32,
                       "options": "cube64-l7-rgba16f", "outputs": [{"file": file, "bytes": nbytes, "sha256": sha}]},
                      separators=(",", ":"))
import hashlib
good = hashlib.sha256(b"frame one").hexdigest()
put("journal", "two_frames.jsonl", entry(1, nbytes=9, sha=good) + "\n" + entry(2) + "\n")
put("journal", "torn_last_line.jsonl", entry(1, nbytes=9, sha=good) + "\n" + entry(2)[:40])
put("journal", "corrupt_middle.jsonl", entry(1) + "\n{not json}\n" + entry(3, sha=good) + "\n\n")
put("journal", "empty.jsonl", "")

# --- Sequence patterns (pattern, NUL, a file name to match) --------------------------------
for i, s in enumerate(["%04d.hdr\x000001.hdr", "####.hdr\x000010.hdr", "shot_%d.exr\x00shot_7.exr", "*.hdr", "[ab].png",
                       "b%dc3.jpg\x00b12c3.jpg", "f%018d.png\x00f000000000000000001.png", "%d\x000", "x/y/%03d.exr\x00012.exr", "?.png"]):
    put("seq_pattern", f"p{i:02}", s)

# --- Bake: shape byte, flags byte, sizes byte, then texels (0xF0|k: special value k) -------
for i, b in enumerate([
    bytes([0x00, 0x01, 0x00, 0x00]) + bytes([0xF1] * 3),                  # 1×1, sanitised, cube 1
    bytes([0x01, 0x03, 0x21, 0x01]) + bytes([0xF2, 0xF3, 0xF4, 0xF5, 0xF7, 0xF8]),  # 2×1, NaN/Inf/denormal/1e38
    bytes([0x02, 0x0B, 0x4A, 0x02]) + bytes([0xF7] * 9),                  # 3×1 of 1e38, rows
    bytes([0x05, 0x11, 0x9C, 0x03]) + bytes([0xF5, 0xF6, 0xFB] * 4),       # 2×2 denormals, domes
    bytes([0x81, 0x00, 0xE4, 0x00]) + bytes([0xF8, 0xF1, 0xF9]) * 24,      # cube 2², f32::MAX, -1, unsanitised
    bytes([0x0F, 0x05, 0x04, 0x01]) + struct.pack("<12f", *([1e-30, 3.0, 7e37] * 4)),
]):
    put("bake", f"b{i:02}", b)
print("seeds written to", C)

# --- KTX2 as msenv writes it (ktx2.rs `build`): a 2² cube with 2 levels, a 2³ volume, a 2-D table
def ktx2(vk, texel, w, h, depth, faces, levels, meta):
    dfd = struct.pack("<I", 28) + bytes(24)
    def kv(key, val):
        e = key.encode() + b"\0" + val
        return struct.pack("<I", len(e)) + e + b"\0" * (-len(e) % 4)
    kvd = kv("KTXorientation", b"rd\0") + kv("KTXwriter", b"msenv fuzz-seed\0") + kv("msenv", json.dumps(meta).encode() + b"\0")
    n = len(levels)
    index_len = 80 + 24 * n
    out = bytearray()
    out += bytes([0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A])
    out += struct.pack("<9I", vk, texel if vk != 123 else 4, w, h, depth, 0, faces, n, 0)
    out += struct.pack("<4I", index_len, len(dfd), index_len + len(dfd), len(kvd)) + struct.pack("<QQ", 0, 0)
    out += bytes(24 * n) + dfd + kvd
    offs = [0] * n
    for k in reversed(range(n)):
        out += bytes(-len(out) % 8)
        offs[k] = len(out)
        out += levels[k]
    for k in range(n):
        struct.pack_into("<QQQ", out, 80 + 24 * k, offs[k], len(levels[k]), len(levels[k]))
    return bytes(out)

def meta(layout, shininess):
    return {"msenv": "0.1.0", "layout": layout, "quantity": "", "directions": "", "shininess": shininess, "source": "seed",
            "source_size": [4, 2], "format": "rgba16f", "quality": "default", "energy_dropped": 0.001, "texels_per_sigma": 2.5,
            "evaluation": "texel"}
half_one = struct.pack("<4e", 1.0, 0.5, 0.25, 1.0)
cube = meta("cube", {"function": "x = ln(s_max/s)/ln(ratio); k = floor(x); lod = clamp(k + (sqrt(s_max/ratio^k/s) - 1)/(sqrt(ratio) - 1), 0, levels - 1)",
                     "s_max": 64.0, "ratio": 8.0, "levels": 2, "level_shininess": [64.0, 8.0]})
put("ktx2", "msenv_cube2_2levels.ktx2", ktx2(97, 2, 2, 2, 0, 6, [half_one * 24, half_one * 6], cube))
vol = meta("volume", {"function": "rho = rho_min + (1 - rho_min) * g(clamp(s, 1, s_max))", "g": "sqrt", "s_max": 2048.0, "rho_min": 0.1})
put("ktx2", "msenv_volume2.ktx2", ktx2(97, 2, 2, 2, 2, 1, [half_one * 8], vol))
put("ktx2", "msenv_volume2_rgba32f.ktx2", ktx2(109, 4, 2, 2, 2, 1, [struct.pack("<4f", 1, 2, 3, 1) * 8], vol))
put("ktx2", "msenv_cube1_rgb9e5.ktx2", ktx2(123, 4, 1, 1, 0, 6, [b"\x00\x00\x00\x80" * 6],
    meta("cube", dict(cube, s_max=2.0, ratio=2.0, levels=1, level_shininess=[2.0]))))
put("ktx2", "table_4x2_b10g11r11.ktx2", ktx2(122, 4, 4, 2, 0, 1, [b"\x00\x3c\x00\x3c" * 8], {"table": "dfg"}))
print("ktx2 seeds written")

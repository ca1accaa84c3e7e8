#!/usr/bin/env python3
"""Writes assets/shininess_waves.png: the demo's shininess texture.

Grey 8-bit, 512x256, value g in [0, 1] means s = min*(max/min)^g (README,
"Scenes"). Wavy bands from rough (g = 0) to mirror-like (g = 1), so one
object shows the whole shininess range. Made for msenv; MIT OR Apache-2.0.
Standard library only (zlib + struct), so it runs anywhere.
"""
import math, struct, zlib, sys

W, H = 512, 256
rows = []
for y in range(H):
    v = (y + 0.5) / H
    row = bytearray([0])  # filter type: none
    for x in range(W):
        u = (x + 0.5) / W
        t = 0.5 + 0.5 * math.sin(2 * math.pi * (6 * u) + 2.5 * math.sin(2 * math.pi * 2 * v))
        # Sharpen towards plateaus so both ends of the range get area.
        g = min(1.0, max(0.0, 0.5 + 1.5 * (t - 0.5)))
        row.append(round(255 * g))
    rows.append(bytes(row))
raw = b"".join(rows)

def chunk(kind, data):
    c = struct.pack(">I", len(data)) + kind + data
    return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", W, H, 8, 0, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
out = sys.argv[1] if len(sys.argv) > 1 else "assets/shininess_waves.png"
open(out, "wb").write(png)
print(f"wrote {out}")

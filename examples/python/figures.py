"""The paper's Figures 1-3 from Python, small enough for CI (seconds).

    python examples/python/figures.py OUT_DIR [--width 96 --height 72] [--env PANO.hdr]

Writes OUT_DIR/figure1_maps.png (the multi-scale map: the source, then the
cube levels and the volume at the same shininess values, unwrapped to
lat-long), OUT_DIR/figure2_render.png (the fast path, both layouts, beside
the brute-force references) and OUT_DIR/figure3_heatmap.png (8-bit
differences, fast path against the exact reference, inside the object).
Needs matplotlib (Agg backend, no display).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import msenv  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def display(img, exposure):
    """Linear radiance → sRGB display values in [0, 1] (msenv's display curve)."""
    x = np.clip(np.asarray(img, np.float64) * exposure, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def unwrap(m: msenv.Map, s: float, w: int = 128, h: int = 64):
    """The map at shininess s, sampled at every texel of a w×h lat-long image."""
    d = msenv.latlong_dirs(w, h).reshape(-1, 3)
    return m.sample(d, s).reshape(h, w, 3)


def figure1(env, out: Path, exposure: float):
    cube, volume = msenv.bake(env, cube_size=64, levels=6, volume_size=48)
    shininess = cube.level_shininess
    fig, axes = plt.subplots(3, len(shininess), figsize=(2.0 * len(shininess), 3.3), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    axes[0, 0].imshow(display(env, exposure))
    axes[0, 0].set_title("source", fontsize=8)
    for k, s in enumerate(shininess):
        axes[1, k].imshow(display(unwrap(cube, s), exposure))
        axes[1, k].set_title(f"cube level {k}, s = {s:.3g}", fontsize=7)
        axes[2, k].imshow(display(unwrap(volume, s), exposure))
        axes[2, k].set_title(f"volume, s = {s:.3g}", fontsize=7)
    fig.suptitle("Figure 1: S(d, s), one map for every shininess", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "figure1_maps.png", dpi=110)
    plt.close(fig)
    return cube, volume


def bunny_scene(env, width, height):
    mesh = msenv.Mesh.load(REPO / "assets" / "bunny.obj")
    # Shininess in bands, rough to mirror-like (the demo's waves texture, made here).
    u = np.linspace(0, 1, 256, endpoint=False)
    g = (0.5 + 0.5 * np.sin(2 * math.pi * 6 * u))[None, :].repeat(128, 0).astype(np.float32)
    material = msenv.Material(kd=0.04, ks=0.85, shininess_map=g, shininess_min=1, shininess_max=1024)
    return msenv.Scene(
        camera=msenv.Camera(position=(0, 0.62, 2.2), target=(0, 0.42, 0), fov_y_deg=30, width=width, height=height),
        environment=env,
        objects=[msenv.Object(mesh, material, scale=0.1)],
        env_rotation_deg=200,
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--width", type=int, default=96)
    ap.add_argument("--height", type=int, default=72)
    ap.add_argument("--env", default=None, help="a lat-long panorama (default: the embedded sunset)")
    ap.add_argument("--downsample", type=int, default=4, help="panorama downsampling for speed (1: full size)")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)

    full = msenv.read_environment(a.env)
    if full.ndim != 3:
        raise SystemExit("--env: figures need a lat-long panorama")
    k = a.downsample
    h, w = full.shape[0] // k * k, full.shape[1] // k * k
    env = full[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3)).astype(np.float32)
    exposure = msenv.auto_exposure(env)

    cube, volume = figure1(env, a.out, exposure)

    # Figure 2: the fast path (one fetch per term) with each layout beside the
    # brute-force references over every texel of the same panorama.
    scene = bunny_scene(env, a.width, a.height)
    refs = {m: msenv.reference(scene, model=m) for m in ("exact", "phong", "modified")}
    ref_img, gb = msenv.reference(scene, model="exact", gbuffer=True)
    fast = {}
    for m in (volume, cube):
        scene.environment = m
        fast[m.layout] = msenv.render(scene, samples=1)
    scene.environment = env
    mask = gb["mask"] > 0.5
    panels = [("fast path, volume", fast["volume"]), ("fast path, cube", fast["cube"])] + [(f"reference: {k}", v) for k, v in refs.items()]
    fig, axes = plt.subplots(1, len(panels), figsize=(2.4 * len(panels), 2.4))
    for ax, (title, img) in zip(axes, panels):
        ax.imshow(display(np.where(mask[..., None], img, ref_img), exposure))
        ax.set_title(title, fontsize=8)
        ax.axis("off")
    fig.suptitle("Figure 2: kd·S(N,1) + ks·S(R,s) from the map, and by brute force", fontsize=9)
    fig.tight_layout()
    fig.savefig(a.out / "figure2_render.png", dpi=110)
    plt.close(fig)

    # Figure 3: where the fast path differs from the exact reference (8-bit).
    fig, axes = plt.subplots(1, 2, figsize=(5.2, 2.6))
    for ax, layout in zip(axes, ("volume", "cube")):
        c = msenv.compare(fast[layout], ref_img, mask=gb["mask"], exposure=exposure, heatmap=True)
        ax.imshow(c["heatmap"])
        ax.set_title(f"{layout}: mean {np.mean(c['mean_8bit']):.2f}, max {max(c['max_8bit'])}", fontsize=8)
        ax.axis("off")
        print(f"{layout}: mean 8-bit difference {c['mean_8bit']}, p99 {c['p99_8bit']}, PSNR {c['psnr_db']}, FLIP {c['flip_mean']:.4f}")
    fig.suptitle("Figure 3: |fast − exact reference| (8-bit; 8 at the top of the scale)", fontsize=9)
    fig.tight_layout()
    fig.savefig(a.out / "figure3_heatmap.png", dpi=110)
    plt.close(fig)
    print(f"wrote {', '.join(str(a.out / f) for f in ('figure1_maps.png', 'figure2_render.png', 'figure3_heatmap.png'))}")


if __name__ == "__main__":
    main()

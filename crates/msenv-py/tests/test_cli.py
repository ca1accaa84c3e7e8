"""The package against the msenv CLI on the same inputs: the same bytes,
the same samples, the same pixels."""

import os
import subprocess

import numpy as np
import pytest

import msenv

SMALL = ["--cube-size", "64", "--volume-size", "32", "--levels", "6"]


def cli(msenv_bin, *args, cwd=None):
    # The GPU the package sees is the CLI's too: the same backend (CI picks
    # GL), drivers and display.
    keep = ("WGPU_", "VK_", "MESA_", "LIBGL_", "GALLIUM_", "LP_")
    gpu = {k: v for k, v in os.environ.items()
           if k.startswith(keep) or k in ("DISPLAY", "WAYLAND_DISPLAY", "XDG_RUNTIME_DIR", "LD_LIBRARY_PATH")}
    r = subprocess.run([msenv_bin, *map(str, args)], capture_output=True, text=True, cwd=cwd,
                       env={"MSENV_NO_PROGRESS": "1", "PATH": "/usr/bin:/bin", **gpu})
    assert r.returncode == 0, f"msenv {' '.join(map(str, args))} failed:\n{r.stderr}"
    return r


def test_bake_is_byte_identical_to_the_cli(msenv_bin, data, tmp_path):
    pano = data / "env" / "sunset.hdr"
    cli(msenv_bin, "bake", pano, *SMALL, "-o", tmp_path / "cli")
    cli(msenv_bin, "bake", pano, *SMALL, "-o", tmp_path / "cli2", "--dump", tmp_path / "dump_cli")
    maps = msenv.bake(pano, cube_size=64, volume_size=32, levels=6, out=tmp_path / "out", dump=tmp_path / "dump_py")
    names = sorted(p.name for p in (tmp_path / "dump_cli").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "dump_py").iterdir()) and "contact_sheet.png" in names
    for n in names:
        assert (tmp_path / "dump_py" / n).read_bytes() == (tmp_path / "dump_cli" / n).read_bytes(), n
    for m in maps:
        want = (tmp_path / f"cli.{m.layout}.ktx2").read_bytes()
        m.save(tmp_path / f"py.{m.layout}.ktx2")
        assert (tmp_path / f"py.{m.layout}.ktx2").read_bytes() == want, m.layout
        assert (tmp_path / f"out.{m.layout}.ktx2").read_bytes() == want, m.layout
        assert m.to_bytes() == want
    # Another format and a single layout, with the option names of the CLI.
    cli(msenv_bin, "bake", pano, "--layout", "volume", "--size", "24", "--format", "rgb9e5", "--radius", "sqrt",
        "--rho-min", "0.2", "--quality", "draft", "-o", tmp_path / "v.ktx2")
    v = msenv.bake(pano, layout="volume", size=24, format="rgb9e5", radius="sqrt", rho_min=0.2, quality="draft")
    assert v.to_bytes() == (tmp_path / "v.ktx2").read_bytes()


def read_csv(path):
    return np.loadtxt(path, delimiter=",", skiprows=1)


def test_sample_equals_probe_on_the_same_rows(msenv_bin, data, tmp_path):
    pano = data / "env" / "studio.hdr"
    cli(msenv_bin, "bake", pano, *SMALL, "-o", tmp_path / "m")
    rng = np.random.default_rng(5)
    d = rng.normal(size=(3000, 3))
    s = np.exp(rng.uniform(np.log(0.5), np.log(4096.0), size=3000))
    s[:10] = [0, 1, 2048, 1024, 1e6, 0.25, 3, 7, 100, 1]
    q = np.column_stack([d, s])
    np.savetxt(tmp_path / "q.csv", q, delimiter=",", header="dx,dy,dz,s", comments="", fmt="%.17g")
    for layout in ("cube", "volume"):
        path = tmp_path / f"m.{layout}.ktx2"
        cli(msenv_bin, "probe", path, "--queries", tmp_path / "q.csv", "--out", tmp_path / "s.csv")
        want = read_csv(tmp_path / "s.csv")[:, 4:7]
        got = msenv.open(path).sample(d, s)
        assert got.dtype == np.float32 and got.shape == (3000, 3)
        np.testing.assert_array_equal(got.astype(np.float64), want, err_msg=layout)
        # The map a bake returns holds what its file holds.
        baked = msenv.bake(pano, layout=layout, size=64 if layout == "cube" else 32, levels=6 if layout == "cube" else None)
        np.testing.assert_array_equal(baked.sample(d, s), got)


def test_exact_equals_probe_exact(msenv_bin, data, tmp_path):
    pano = data / "env" / "forest.hdr"
    rng = np.random.default_rng(9)
    d = rng.normal(size=(64, 3))
    s = np.exp(rng.uniform(0.0, np.log(2000.0), size=64))
    np.savetxt(tmp_path / "q.csv", np.column_stack([d, s]), delimiter=",", fmt="%.17g")
    cli(msenv_bin, "probe", "--exact", pano, "--queries", tmp_path / "q.csv", "--out", tmp_path / "e.csv")
    want = read_csv(tmp_path / "e.csv")[:, 4:7]
    np.testing.assert_array_equal(msenv.exact(pano, d, s), want)


def test_exact_lobes_equal_probe_exact_lobe(msenv_bin, data, tmp_path):
    """msenv.exact(..., lobe=...) is `msenv probe --exact --lobe` (the exact
    prefilter integral of the microfacet lobes), value for value; a
    roughness outside (0, 1] is a ValueError naming it."""
    pano = data / "env" / "forest.hdr"
    rng = np.random.default_rng(10)
    d = rng.normal(size=(16, 3))
    r = rng.uniform(0.05, 1.0, size=16)
    np.savetxt(tmp_path / "q.csv", np.column_stack([d, r]), delimiter=",", fmt="%.17g")
    for lobe in ("ggx", "charlie", "lambertian"):
        cli(msenv_bin, "probe", "--exact", pano, "--lobe", lobe, "--queries", tmp_path / "q.csv", "--out", tmp_path / "e.csv")
        want = read_csv(tmp_path / "e.csv")[:, 4:7]
        np.testing.assert_array_equal(msenv.exact(pano, d, r, lobe=lobe), want, err_msg=lobe)
    with pytest.raises(ValueError, match="roughness"):
        msenv.exact(pano, d[:1], 0.0, lobe="ggx")
    with pytest.raises(ValueError, match="lobe='blinn'"):
        msenv.exact(pano, d[:1], 0.5, lobe="blinn")


def test_render_is_identical_to_msenv_render(msenv_bin, repo, tmp_path):
    scene = repo / "assets" / "scenes" / "bunny.toml"
    for layout, samples in (("cube", 4), ("volume", 1)):
        out = tmp_path / f"{layout}.exr"
        cli(msenv_bin, "render", scene, "--width", "80", "--height", "60", "--device", "cpu", "--layout", layout,
            "--samples", samples, "-o", out, "--gbuffer", tmp_path / "gb")
        img, gb = msenv.render(scene, width=80, height=60, layout=layout, samples=samples, gbuffer=True)
        assert img.shape == (60, 80, 3) and img.dtype == np.float32
        np.testing.assert_array_equal(img, msenv.read_image(out), err_msg=layout)
    np.testing.assert_array_equal(gb["mask"], msenv.read_image(tmp_path / "gb" / "mask.exr")[..., 0])
    np.testing.assert_array_equal(gb["n"], msenv.read_image(tmp_path / "gb" / "N.exr"))
    np.testing.assert_array_equal(gb["shininess"], msenv.read_image(tmp_path / "gb" / "shininess.exr")[..., 0])


def test_reference_and_compare_equal_the_cli(msenv_bin, repo, tmp_path):
    # A small scene so the brute force takes a moment: a sphere under a
    # 128×64 panorama.
    pano = tmp_path / "env.exr"
    msenv.write_image(pano, msenv.read_image(repo / "assets" / "sunset.hdr")[::8, ::8])
    (tmp_path / "s.toml").write_text(
        '[camera]\nposition = [0, 0, 3]\nfov_y_deg = 30\nwidth = 48\nheight = 36\n'
        '[environment]\nfile = "env.exr"\nrotation_deg = 30\n'
        '[[object]]\nmesh = "sphere"\ndetail = 0\n[object.material]\nkd = 0.1\nks = 0.8\nshininess = 40\n')
    scene = tmp_path / "s.toml"
    for model in ("exact", "phong", "modified"):
        cli(msenv_bin, "reference", scene, "--model", model, "-o", tmp_path / f"ref_{model}.exr")
        ref = msenv.reference(scene, model=model)
        np.testing.assert_array_equal(ref, msenv.read_image(tmp_path / f"ref_{model}.exr"), err_msg=model)
    cli(msenv_bin, "render", scene, "--device", "cpu", "-o", tmp_path / "fast.exr", "--gbuffer", tmp_path / "gb")
    args = [tmp_path / "fast.exr", tmp_path / "ref_exact.exr", "--mask", tmp_path / "gb" / "mask.exr", "--exposure", "0.7"]
    import json
    want = json.loads(cli(msenv_bin, "compare", *args, "--json", "--heatmap", tmp_path / "h_cli.png").stdout)
    got = msenv.compare(tmp_path / "fast.exr", tmp_path / "ref_exact.exr", mask=tmp_path / "gb" / "mask.exr", exposure=0.7,
                        heatmap=tmp_path / "h_py.png")
    assert got == want
    assert (tmp_path / "h_py.png").read_bytes() == (tmp_path / "h_cli.png").read_bytes()
    # Arrays give the same numbers as the files they were read from.
    fast = msenv.render(scene)
    got2 = msenv.compare(fast, msenv.reference(scene), mask=msenv.read_image(tmp_path / "gb" / "mask.exr"), exposure=0.7)
    assert got2 == want


def test_gpu_render_agrees_with_the_cpu_and_with_msenv_render(msenv_bin, repo, tmp_path):
    """render(device='gpu') is msenv render --device gpu: the same GPU image
    bit for bit, and within 0.1 of an 8-bit level of the CPU's on average
    (the bound the CLI's own GPU test holds), 3 at most. Skipped without a GPU adapter unless
    MSENV_REQUIRE_GPU=1 (CI: Mesa's llvmpipe through wgpu's GL backend)."""
    import os
    scene = repo / "assets" / "scenes" / "bunny.toml"
    args = dict(width=80, height=60, layout="cube", eval="rows")
    try:
        gpu = msenv.render(scene, device="gpu", **args)
    except RuntimeError as e:
        assert os.environ.get("MSENV_REQUIRE_GPU") != "1", f"MSENV_REQUIRE_GPU=1 but: {e}"
        assert "GPU" in str(e)
        pytest.skip(f"no GPU adapter: {e}")
    cli(msenv_bin, "render", scene, "--width", "80", "--height", "60", "--layout", "cube", "--eval", "rows",
        "--device", "gpu", "-o", tmp_path / "gpu.exr")
    np.testing.assert_array_equal(gpu, msenv.read_image(tmp_path / "gpu.exr"))
    # One sample a pixel, so both rasterisers shade the same points (with 4,
    # their MSAA coverage differs along silhouettes: up to 50 levels there).
    # Measured on llvmpipe: mean 0.05, max 2 levels.
    one = dict(args, samples=1)
    c = msenv.compare(msenv.render(scene, device="gpu", **one), msenv.render(scene, device="cpu", **one))
    assert max(c["mean_8bit"]) <= 0.1 and max(c["max_8bit"]) <= 3, c
    with pytest.raises(ValueError, match="device"):
        msenv.render(scene, device="tpu", **args)

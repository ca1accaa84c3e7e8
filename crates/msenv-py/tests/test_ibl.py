"""Microfacet maps from Python (issue 12): bake(lobe=...) against `msenv bake
--lobe`, IblMap.sample against `msenv probe --roughness`, the white furnace,
the errors, and msenv.open of the files msenv writes. Small maps of a small
synthetic sky keep it quick (a default GGX chain is ~3 s, the volume ~25 s)."""

import json

import numpy as np
import pytest

import msenv

from test_cli import cli, read_csv

# A GGX chain of 4 levels of 32² and a 24³ GGX volume, as the CLI spells them.
SMALL = dict(cube_size=32, levels=4, volume_size=24)
SMALL_CLI = ["--cube-size", "32", "--levels", "4", "--volume-size", "24"]


@pytest.fixture(scope="module")
def sky(tmp_path_factory):
    """A 128×64 lat-long: a gradient with a small bright sun, as EXR (float32,
    so the CLI and the package read the same texels)."""
    h, w = 64, 128
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    img = np.stack([0.2 + y / h, 0.5 + 0 * x, 0.1 + x / w], axis=-1).astype(np.float32)
    img[18:22, 40:44] = 60.0
    path = tmp_path_factory.mktemp("sky") / "sky.exr"
    msenv.write_image(path, img)
    return path


def test_ggx_chain_and_volume_are_byte_identical_to_the_cli(msenv_bin, sky, tmp_path):
    cli(msenv_bin, "bake", sky, "--lobe", "ggx", "--layout", "both", *SMALL_CLI, "-o", tmp_path / "cli",
        "--dump", tmp_path / "dump_cli")
    cube, volume = msenv.bake(sky, lobe="ggx", layout="both", **SMALL, out=tmp_path / "py", dump=tmp_path / "dump_py")
    assert isinstance(cube, msenv.IblMap) and isinstance(volume, msenv.IblMap)
    assert (cube.layout, volume.layout, cube.lobe, volume.lobe) == ("cube", "volume", "ggx", "ggx")
    for m, name in ((cube, "ggx"), (volume, "ggx-volume")):
        want = (tmp_path / f"cli.{name}.ktx2").read_bytes()
        assert (tmp_path / f"py.{name}.ktx2").read_bytes() == want, name
        assert m.to_bytes() == want, name
        m.save(tmp_path / f"saved.{name}.ktx2")
        assert (tmp_path / f"saved.{name}.ktx2").read_bytes() == want, name
    names = sorted(p.name for p in (tmp_path / "dump_cli").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "dump_py").iterdir()) and "contact_sheet.png" in names
    assert any(n.startswith("ggx_level_3_") for n in names) and any(n.startswith("ggx_volume_r") for n in names)
    for n in names:
        assert (tmp_path / "dump_py" / n).read_bytes() == (tmp_path / "dump_cli" / n).read_bytes(), n
    # The other lobes and options, one layout each (OUT is the file itself).
    for args, kw in (
        (["--lobe", "charlie", "--size", "16", "--levels", "3", "--roughness-mapping", "filament", "--format", "rgba32f"],
         dict(lobe="charlie", size=16, levels=3, roughness_mapping="filament", format="rgba32f")),
        (["--layout", "irradiance", "--size", "8"], dict(layout="irradiance", size=8)),
        (["--lobe", "ggx", "--layout", "volume", "--size", "12", "--roughness-min", "0.3", "--rho-min", "0.2", "--quality", "draft"],
         dict(lobe="ggx", layout="volume", size=12, roughness_min=0.3, rho_min=0.2, quality="draft")),
    ):
        cli(msenv_bin, "bake", sky, *args, "-o", tmp_path / "one.ktx2")
        m = msenv.bake(sky, **kw, out=tmp_path / "one_py.ktx2")
        assert m.to_bytes() == (tmp_path / "one.ktx2").read_bytes() == (tmp_path / "one_py.ktx2").read_bytes(), kw
    assert m.roughness_min == 0.3 and m.rho_min == 0.2 and m.radius == "linear"


def test_sample_equals_probe_roughness_on_the_same_rows(msenv_bin, sky, tmp_path):
    cli(msenv_bin, "bake", sky, "--lobe", "ggx", "--layout", "both", *SMALL_CLI, "-o", tmp_path / "m")
    rng = np.random.default_rng(12)
    n = 2000
    d = rng.normal(size=(n, 3))
    r = rng.uniform(0, 1, size=n)
    r[:8] = [0, 1, 0.18, 0.1, 1 / 3, 2 / 3, 0.5, 0.999]
    np.savetxt(tmp_path / "q.csv", np.column_stack([d, r]), delimiter=",", header="dx,dy,dz,roughness", comments="",
               fmt="%.17g")
    for name in ("ggx", "ggx-volume"):
        path = tmp_path / f"m.{name}.ktx2"
        cli(msenv_bin, "probe", path, "--queries", tmp_path / "q.csv", "--out", tmp_path / "s.csv")
        want = read_csv(tmp_path / "s.csv")[:, 4:7]
        m = msenv.open(path)
        got = m.sample(d, r)
        assert got.dtype == np.float32 and got.shape == (n, 3)
        np.testing.assert_array_equal(got.astype(np.float64), want, err_msg=name)
        # One number for every row, float32 input: the same as the per-row call.
        np.testing.assert_array_equal(m.sample(d.astype(np.float32), 0.4), m.sample(d.astype(np.float32), np.full(n, 0.4)))
        # The single-query probe prints the same value.
        p = cli(msenv_bin, "probe", path, "--dir", "0.3,0.8,-0.5", "--roughness", "0.6").stdout.splitlines()
        one = np.array([float(v) for v in p[1].split(",")[4:7]])
        np.testing.assert_array_equal(m.sample([0.3, 0.8, -0.5], 0.6)[0].astype(np.float64), one, err_msg=name)


def test_white_furnace_is_one_at_every_roughness():
    """A constant environment L = 1: every kernel is normalised over the
    sphere (GGX and Charlie by their N(alpha), the truncated Charlie and
    Lambert kernels renormalised over what they keep), so every texel is 1 up
    to the f32 rounding of the filter's sums, and every fetch is a convex
    blend of texels. Measured: 1.8e-7 (1.5 ulp of 1.0) in rgba32f, exactly 1
    in rgba16f (within a half-ulp, 2.4e-4, 1 rounds to 1). 1e-6 is 8 ulp:
    room for another summation order, far below any kernel or
    normalisation error (a lobe missing 1e-3 of its energy fails it)."""
    ones = np.ones((64, 128, 3), np.float32)
    rng = np.random.default_rng(3)
    d = rng.normal(size=(4000, 3))
    r = rng.uniform(0, 1, size=4000)
    for fmt in ("rgba32f", "rgba16f"):
        cube, volume = msenv.bake(ones, lobe="ggx", layout="both", cube_size=16, levels=5, volume_size=16, format=fmt)
        irr = msenv.bake(ones, layout="irradiance", size=8, format=fmt)
        charlie = msenv.bake(ones, lobe="charlie", size=16, levels=5, format=fmt)
        for m in (cube, volume, irr, charlie):
            for rough in (r, 0.0, 0.05, 0.5, 1.0):
                err = np.abs(m.sample(d, rough).astype(np.float64) - 1).max()
                assert err <= 1e-6, (repr(m), rough if np.isscalar(rough) else "random", err)
        for level in (*cube.levels, *charlie.levels):
            assert np.abs(level - 1).max() <= 1e-6


def test_bad_lobe_roughness_and_options_name_the_argument():
    ones = np.ones((16, 32, 3), np.float32)
    with pytest.raises(ValueError, match=r"^lobe='blinn': must be"):
        msenv.bake(ones, lobe="blinn")
    with pytest.raises(ValueError, match=r"^roughness_mapping='linear': must be 'gltf' or 'filament'"):
        msenv.bake(ones, lobe="ggx", roughness_mapping="linear")
    for bad in (0.0, 1.0, 1.5, float("nan")):
        with pytest.raises(ValueError, match=r"^roughness_min="):
            msenv.bake(ones, lobe="ggx", layout="volume", size=8, roughness_min=bad)
    with pytest.raises(ValueError, match=r"^roughness_min is for the GGX volume \(layout=volume or both\)"):
        msenv.bake(ones, lobe="ggx", layout="cube", size=8, roughness_min=0.2)
    with pytest.raises(ValueError, match=r"^roughness_min is for the GGX volume"):
        msenv.bake(ones, layout="cube", size=8, roughness_min=0.2)
    with pytest.raises(ValueError, match=r"^lobe=charlie: only GGX has a volume"):
        msenv.bake(ones, lobe="charlie", layout="volume", size=8)
    with pytest.raises(ValueError, match=r"^lobe=lambertian makes the irradiance cube"):
        msenv.bake(ones, lobe="lambertian", layout="both")
    with pytest.raises(ValueError, match=r"^layout=irradiance is the Lambertian cube; it cannot hold lobe=ggx"):
        msenv.bake(ones, lobe="ggx", layout="irradiance")
    with pytest.raises(ValueError, match=r"^layout='sphere': must be"):
        msenv.bake(ones, lobe="ggx", layout="sphere")
    with pytest.raises(ValueError, match=r"^shininess_max is for the Phong lobe"):
        msenv.bake(ones, lobe="ggx", size=8, shininess_max=100)
    with pytest.raises(ValueError, match=r"^device=gpu evaluates at texel centres; eval=rows is CPU-only"):
        msenv.bake(ones, lobe="ggx", size=8, device="gpu", eval="rows")
    m = msenv.bake(ones, lobe="ggx", size=8, levels=2)
    d = np.ones((3, 3))
    with pytest.raises(ValueError, match=r"^roughness=1.5: must be in \[0, 1\]"):
        m.sample(d, 1.5)
    with pytest.raises(ValueError, match=r"^roughness=-0.1: must be in \[0, 1\]"):
        m.sample(d, -0.1)
    with pytest.raises(ValueError, match=r"^roughness: NaN at index 1: must be in \[0, 1\]"):
        m.sample(d, np.array([0.2, np.nan, 0.3]))
    with pytest.raises(ValueError, match=r"^roughness: shape \[2\], expected \(3,\)"):
        m.sample(d, np.array([0.2, 0.3]))
    with pytest.raises(ValueError, match=r"^dirs: row 2 is"):
        m.sample(np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 0]]), 0.5)
    with pytest.raises(AttributeError, match="a volume's"):
        m.voxels
    with pytest.raises(AttributeError, match="a volume's"):
        m.roughness_min


def test_open_round_trips_the_microfacet_files(msenv_bin, sky, tmp_path):
    cli(msenv_bin, "bake", sky, "--lobe", "ggx", "--layout", "both", *SMALL_CLI, "-o", tmp_path / "m")
    cli(msenv_bin, "bake", sky, "--layout", "irradiance", "--size", "8", "-o", tmp_path / "e.irradiance.ktx2")
    cli(msenv_bin, "bake", sky, "--lobe", "charlie", "--size", "16", "--levels", "3", "-o", tmp_path / "s.charlie.ktx2")
    cube, volume = msenv.bake(sky, lobe="ggx", layout="both", **SMALL)
    rng = np.random.default_rng(1)
    d, r = rng.normal(size=(500, 3)), rng.uniform(0, 1, size=500)
    for name, baked in (("m.ggx", cube), ("m.ggx-volume", volume), ("e.irradiance", None), ("s.charlie", None)):
        path = tmp_path / f"{name}.ktx2"
        m = msenv.open(path)
        assert isinstance(m, msenv.IblMap), name
        assert m.to_bytes() == path.read_bytes(), name
        m.save(tmp_path / "again.ktx2")
        assert (tmp_path / "again.ktx2").read_bytes() == path.read_bytes(), name
        meta = m.metadata
        assert meta["layout"] == m.layout and m.lobe in json.dumps(meta["shininess"]), (name, meta)
        assert repr(m).startswith(f"<msenv.IblMap {m.lobe} {m.layout} {m.size}")
        if baked is not None:
            np.testing.assert_array_equal(m.sample(d, r), baked.sample(d, r), err_msg=name)
            assert (m.layout, m.size) == (baked.layout, baked.size)
        # Re-quantised to another format and read back: the same map at that precision.
        m.save(tmp_path / "f32.ktx2", format="rgba32f")
        back = msenv.open(tmp_path / "f32.ktx2")
        assert back.format == "rgba32f" and back.metadata["format"] == "rgba32f"
        np.testing.assert_array_equal(back.sample(d, r), m.sample(d, r))
    assert cube.level_roughness == pytest.approx([0, 1 / 3, 2 / 3, 1]) and cube.roughness_mapping == "gltf"
    assert [lv.shape for lv in cube.levels] == [(6, 32 >> k, 32 >> k, 3) for k in range(4)]
    assert volume.voxels.shape == (24, 24, 24, 3) and volume.roughness_min == 0.1486
    for a in (*cube.levels, volume.voxels):
        assert a.dtype == np.float32 and not a.flags.writeable and not a.flags.owndata
    assert cube.coordinate(0.5) == pytest.approx(1.5) and volume.coordinate(1.0) == pytest.approx(volume.rho_min)
    # The voxel at the centre of shell ρ(r) is what a fetch there returns.
    np.testing.assert_array_equal(cube.levels[2][0, 3, 5], msenv.open(tmp_path / "m.ggx.ktx2").levels[2][0, 3, 5])
    # A Phong map still opens as a Map.
    cli(msenv_bin, "bake", sky, "--layout", "cube", "--size", "8", "--levels", "2", "-o", tmp_path / "p.ktx2")
    assert isinstance(msenv.open(tmp_path / "p.ktx2"), msenv.Map)


def test_gpu_microfacet_bake_agrees_with_the_cpu():
    """bake(lobe='ggx', device='gpu') evaluates at texel centres in WGSL as
    eval='texel' does on the CPU: median relative difference <= 1e-3 per
    level (measured ~1e-7 on llvmpipe). Skipped without a GPU adapter
    unless MSENV_REQUIRE_GPU=1."""
    import os
    sky = np.zeros((64, 128, 3), np.float32)
    v = np.linspace(0, np.pi, 64)[:, None]
    u = np.linspace(0, 2 * np.pi, 128)[None, :]
    sky[..., 0] = 1.5 + np.cos(v) + 0.3 * np.sin(3 * u)
    sky[..., 1] = 1.2 + 0.5 * np.sin(2 * u) * np.sin(v)
    sky[..., 2] = 0.8 + 0.2 * np.cos(5 * v)
    try:
        gpu = msenv.bake(sky, lobe="ggx", layout="both", cube_size=16, levels=4, volume_size=12, device="gpu", format="rgba32f")
    except RuntimeError as e:
        assert os.environ.get("MSENV_REQUIRE_GPU") != "1", f"MSENV_REQUIRE_GPU=1 but: {e}"
        pytest.skip(f"no GPU adapter: {e}")
    cpu = msenv.bake(sky, lobe="ggx", layout="both", cube_size=16, levels=4, volume_size=12, eval="texel", format="rgba32f")
    rng = np.random.default_rng(7)
    d = rng.normal(size=(500, 3))
    for r in (0.1, 0.3, 0.6, 1.0):
        for g, c in ((gpu.cube, cpu.cube), (gpu.volume, cpu.volume)):
            a, b = g.sample(d, r), c.sample(d, r)
            rel = np.abs(a - b) / np.maximum(np.abs(b), 1e-3)
            assert np.median(rel) <= 1e-3, (r, np.median(rel))
    # The GPU's f32 sums differ from the CPU's in the last bits (kept by
    # rgba32f; rgba16f would round them away): equal maps would mean the
    # bake never reached the GPU.
    assert not np.array_equal(gpu.cube.sample(d, 0.5), cpu.cube.sample(d, 0.5))

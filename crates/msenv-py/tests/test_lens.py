"""The CLI's input options the package takes as keywords: the lens of a
disk projection (fov, lens_center, lens_radius, view_dir) and `sh` (the
SH9 irradiance file), against the CLI on the same inputs and against
closed forms."""

import json
import math
import subprocess

import numpy as np
import pytest

import msenv


def cli(msenv_bin, *args):
    r = subprocess.run([msenv_bin, *map(str, args)], capture_output=True, text=True,
                       env={"MSENV_NO_PROGRESS": "1", "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, f"msenv {' '.join(map(str, args))} failed:\n{r.stderr}"
    return r


SMALL = ["--layout", "cube", "--cube-size", "32", "--levels", "5", "--quality", "draft"]


def test_a_fisheye_with_its_lens_bakes_and_integrates_as_the_cli(msenv_bin, tmp_path):
    # A 200° fisheye looking along +X, its circle off-centre: drawn by the CLI
    # from the embedded default, then read back with the same lens by both.
    lens = ["--fov", "200", "--lens-center", "70,62", "--lens-radius", "58", "--view-dir", "1,0,0"]
    fish = tmp_path / "fish.exr"
    cli(msenv_bin, "project", "--to", "fisheye", "--size", "128", *lens, "-o", fish)
    kw = dict(projection="fisheye", fov=200, lens_center=(70, 62), lens_radius=58, view_dir=(1, 0, 0))
    cli(msenv_bin, "bake", fish, "--projection", "fisheye", *lens, *SMALL, "-o", tmp_path / "cli.ktx2")
    with pytest.warns(RuntimeWarning, match="covers"):
        m = msenv.bake(fish, layout="cube", cube_size=32, levels=5, quality="draft", **kw)
    assert m.to_bytes() == (tmp_path / "cli.ktx2").read_bytes()
    # The exact reference integrates the fisheye's own pixels: probe --exact's numbers.
    rng = np.random.default_rng(3)
    d = rng.normal(size=(200, 3))
    d[0] = (1, 0, 0)
    s = np.exp(rng.uniform(0, np.log(500.0), size=200))
    np.savetxt(tmp_path / "q.csv", np.column_stack([d, s]), delimiter=",", header="dx,dy,dz,s", comments="", fmt="%.17g")
    cli(msenv_bin, "probe", "--exact", fish, "--projection", "fisheye", *lens, "--queries", tmp_path / "q.csv", "--out", tmp_path / "e.csv")
    want = np.loadtxt(tmp_path / "e.csv", delimiter=",", skiprows=1)[:, 4:7]
    with pytest.warns(RuntimeWarning):
        got = msenv.exact(fish, d, s, **kw)
    np.testing.assert_array_equal(got, want)
    assert got[0].min() > 0  # +X is inside the lens: lit
    # The source image as read: the fisheye itself.
    with pytest.warns(RuntimeWarning):
        im = msenv.read_environment(fish, **kw)
    assert im.shape == (128, 128, 3)


def test_lens_keywords_are_checked_and_named():
    fish = np.ones((64, 64, 3), np.float32)
    for kw, name in [(dict(fov="wide"), "fov"), (dict(fov=[]), "fov"), (dict(fov=float("nan")), "fov"),
                     (dict(lens_center=(1, 2, 3)), "lens_center"), (dict(view_dir=(1, 0)), "view_dir"),
                     (dict(lens_radius=(1, "x")), "lens_radius"), (dict(fov=400), "fov")]:
        with pytest.raises(ValueError, match=name):
            msenv.bake(fish, projection="fisheye", layout="cube", size=16, levels=3, quality="draft", **kw)
    # A lens for a projection without one is an error that names the keywords.
    with pytest.raises(ValueError, match="fov"):
        msenv.bake(np.ones((32, 64, 3), np.float32), fov=180, layout="cube", size=16, levels=3)


def test_sh_file_is_the_clis_and_a_constant_sky_has_the_closed_form(msenv_bin, data, tmp_path):
    pano = data / "env" / "sunset.hdr"
    cli(msenv_bin, "bake", pano, *SMALL, "--sh", "-o", tmp_path / "cli.ktx2")
    msenv.bake(pano, layout="cube", cube_size=32, levels=5, quality="draft", sh=True, out=tmp_path / "py.ktx2")
    a = json.loads((tmp_path / "cli.sh.json").read_text())
    b = json.loads((tmp_path / "py.sh.json").read_text())
    assert a == b
    c = msenv.irradiance_sh(pano)
    assert c.shape == (9, 3) and c.dtype == np.float64
    assert np.allclose(c, np.array(a["irradianceCoefficients"]), rtol=1e-6, atol=1e-9)
    with pytest.raises(ValueError, match="out"):
        msenv.bake(pano, layout="cube", size=16, levels=3, sh=True)
    # L = 1 everywhere: E(n) = π, so c_00 = π / Y_00 = 2π^1.5 (exact: the
    # texels' solid angles are exact) and the rest 0 up to the quadrature of
    # the band-2 functions at texel centres, which falls as the rows' height
    # squared: 4× smaller at twice the rows.
    err = []
    for h in (64, 128):
        c = msenv.irradiance_sh(np.ones((h, 2 * h, 3), np.float32))
        assert abs(c[0, 0] - 2 * math.pi ** 1.5) < 1e-9 * 2 * math.pi ** 1.5
        assert np.abs(c[1:4]).max() < 1e-9  # band 1: odd, cancels exactly
        err.append(np.abs(c[4:]).max())
    assert err[0] < 1e-4 * c[0, 0] and 3.5 < err[0] / err[1] < 4.5, err

"""The package against truths that do not come from its implementation."""

import math

import numpy as np
import pytest

import msenv

C = np.array([0.7, 1.3, 2.9], dtype=np.float32)


def random_queries(n, seed, s_lo=1.0, s_hi=512.0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    s = np.exp(rng.uniform(math.log(s_lo), math.log(s_hi), size=n))
    return d, s


def test_white_furnace_from_python_arrays():
    # A constant environment gives that constant for every direction and
    # shininess, at every level of both layouts (rgba32f: no quantisation).
    env = np.broadcast_to(C, (32, 64, 3)).copy()
    for ev in ("auto", "texel", "rows"):
        maps = msenv.bake(env, cube_size=16, levels=5, volume_size=12, shininess_max=512, format="rgba32f", eval=ev)
        d, s = random_queries(500, 7)
        for m in maps:
            got = m.sample(d, s)
            np.testing.assert_allclose(got, np.broadcast_to(C, got.shape), rtol=1e-5, err_msg=f"{m.layout} eval={ev}")
        for level in maps.cube.levels:
            np.testing.assert_allclose(level, np.broadcast_to(C, level.shape), rtol=1e-5)
    # Faces and a cross hold the same constant.
    faces = np.broadcast_to(C, (6, 8, 8, 3)).copy()
    cube = msenv.bake(faces, layout="cube", size=8, levels=4, format="rgba32f")
    np.testing.assert_allclose(cube.sample(d, s), np.broadcast_to(C, (500, 3)), rtol=1e-5)
    # The exact reference of a constant environment is that constant, up to
    # the discretisation of the lobe's integral (tiny for broad lobes).
    env = np.broadcast_to(C, (128, 256, 3)).copy()
    for s in (0.0, 1.0, 10.0):
        v = msenv.exact(env, [[0.3, -0.5, 0.8]], s)
        np.testing.assert_allclose(v[0], C, rtol=2e-3)
    # … and so for the microfacet lobes, normalised over the sphere.
    for lobe in ("ggx", "charlie", "lambertian"):
        for r in (0.4, 0.7, 1.0):
            v = msenv.exact(env, [[0.3, -0.5, 0.8]], r, lobe=lobe)
            np.testing.assert_allclose(v[0], C, rtol=2e-3, err_msg=f"{lobe} r={r}")


def latlong_texel(x, y, w, h):
    """The README's convention, written out independently of the package."""
    u, v = (x + 0.5) / w, (y + 0.5) / h
    th, ph = math.pi * v, 2 * math.pi * (u - 0.5)
    d = np.array([math.sin(th) * math.sin(ph), math.cos(th), -math.sin(th) * math.cos(ph)])
    solid = 2 * math.pi / w * (math.cos(math.pi * y / h) - math.cos(math.pi * (y + 1) / h))
    return d, solid


def test_single_texel_environment_matches_the_closed_form():
    # S(d, s) = L0 ΔΩ (s+1)/(2π) max(0, d·ω0)^s.
    w, h, x0, y0 = 64, 32, 40, 9
    l0 = np.array([5.0, 2.0, 1.0])
    env = np.zeros((h, w, 3), np.float32)
    env[y0, x0] = l0
    w0, da = latlong_texel(x0, y0, w, h)
    d, s = random_queries(200, 3, 0.5, 300.0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    want = (s + 1) / (2 * math.pi) * np.maximum(0.0, d @ w0) ** s * da
    got = msenv.exact(env, d, s)
    np.testing.assert_allclose(got, want[:, None] * l0[None, :], rtol=1e-10, atol=1e-300)
    # The latlong_dirs helper follows the same convention.
    dirs = msenv.latlong_dirs(w, h)
    np.testing.assert_allclose(dirs[y0, x0], w0, atol=1e-12)


def test_single_texel_bake_near_the_closed_form():
    # The fast filter and the layouts, near the texel, against the closed form:
    # loose (interpolation and quantisation), but a wrong convention or
    # normalisation is off by far more.
    w, h, x0, y0 = 256, 128, 100, 50
    env = np.zeros((h, w, 3), np.float32)
    env[y0, x0] = 1000.0
    w0, da = latlong_texel(x0, y0, w, h)
    s = 20.0
    vol = msenv.bake(env, layout="volume", size=64, shininess_max=64, quality="high", format="rgba32f")
    want = (s + 1) / (2 * math.pi) * 1000.0 * da
    got = vol.sample(w0[None, :], s)[0]
    np.testing.assert_allclose(got, [want] * 3, rtol=0.1)

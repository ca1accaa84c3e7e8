"""The package's own promises: errors, zero-copy views, the GIL, Ctrl-C,
scenes built in Python, files other tools wrote."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
import warnings

import numpy as np
import pytest

import msenv

ENV = np.broadcast_to(np.float32([0.5, 1.0, 2.0]), (32, 64, 3)).copy()


@pytest.fixture(scope="module")
def maps():
    return msenv.bake(ENV, cube_size=16, levels=5, volume_size=12)


def test_bad_arguments_are_value_errors_naming_the_argument(maps):
    cube = maps.cube
    d = np.zeros((4, 3)) + [0, 1, 0]
    cases = [
        (lambda: cube.sample(d.astype(np.int64), 1.0), "dirs: dtype int64"),
        (lambda: cube.sample(np.zeros((4, 2)), 1.0), "dirs: shape [4, 2]"),
        (lambda: cube.sample(np.zeros((4, 3)), 1.0), "dirs: row 0"),
        (lambda: cube.sample(d + [np.nan, 0, 0], 1.0), "dirs: row 0"),
        (lambda: cube.sample(d, np.ones(3)), "shininess: shape [3]"),
        (lambda: cube.sample(d, [1, 2, -1, 4]), "shininess: -1"),
        (lambda: cube.sample(d, [1, 2, np.inf, 4]), "shininess: inf"),
        (lambda: cube.sample(d, 1.0, threads=0), "threads=0"),
        (lambda: msenv.bake(ENV, size=64), "size is ambiguous with layout=both: use cube_size and volume_size"),
        (lambda: msenv.bake(ENV, layout="cube", levels=20), "levels=20"),
        (lambda: msenv.bake(ENV, shininess_max=0.5), "shininess_max=0.5"),
        (lambda: msenv.bake(ENV, rho_min=0.95), "rho_min=0.95"),
        (lambda: msenv.bake(ENV, quality="best"), "quality='best'"),
        (lambda: msenv.bake(ENV, format="rgb8"), "format='rgb8'"),
        (lambda: msenv.bake(ENV, layout="sphere"), "layout='sphere'"),
        (lambda: msenv.bake(ENV, device="gpu", eval="rows"), "device=gpu evaluates at texel centres; eval=rows is CPU-only"),
        (lambda: msenv.bake(ENV, device="gpu", eval="harmonics"), "device=gpu evaluates at texel centres; eval=harmonics is CPU-only"),
        (lambda: msenv.bake(ENV, eval="fourier"), "eval='fourier'"),
        (lambda: msenv.bake(ENV[:, :50]), "fits no environment layout"),
        (lambda: msenv.bake(ENV.astype(np.float16)), "dtype float16"),
        (lambda: msenv.bake(ENV * np.nan), "source: non-finite"),
        (lambda: msenv.bake(-ENV), "source: negative"),
        (lambda: msenv.bake(np.zeros((6, 4, 5, 3), np.float32)), "square"),
        (lambda: msenv.bake(ENV, projection="octahedral"), "projection='octahedral'"),
        (lambda: msenv.render("x.toml", samples=2), "samples=2"),
        (lambda: msenv.write_image("x.tif", ENV), "must end in .exr"),
        (lambda: msenv.compare(ENV, ENV[:16]), "a is 64×32 but b is 64×16"),
    ]
    for call, msg in cases:
        with pytest.raises(ValueError) as e:
            call()
        assert msg in str(e.value), (msg, str(e.value))


def test_non_contiguous_input_is_copied(maps):
    rng = np.random.default_rng(1)
    d = rng.normal(size=(100, 6))[:, ::2]  # strided view
    s = rng.uniform(1, 500, size=200)[::2]
    assert not d.flags.c_contiguous
    for m in maps:
        np.testing.assert_array_equal(m.sample(d, s), m.sample(np.ascontiguousarray(d), s.copy()))
        np.testing.assert_array_equal(m.sample(d.astype(np.float32), s), m.sample(d.astype(np.float32).copy(), s))
        np.testing.assert_array_equal(m.sample(d.tolist(), s.tolist()), m.sample(d, s))
        np.testing.assert_array_equal(m.sample(d, s, threads=1), m.sample(d, s))
    # Fortran-ordered and reversed environments give the same bake as C-ordered ones.
    env = np.asfortranarray(np.random.default_rng(2).uniform(0, 1, (32, 64, 3)).astype(np.float32))
    a = msenv.bake(env, layout="cube", size=8, levels=3).to_bytes()
    assert a == msenv.bake(np.ascontiguousarray(env), layout="cube", size=8, levels=3).to_bytes()


def test_levels_and_voxels_are_read_only_views_of_the_map(maps):
    cube, vol = maps
    levels = cube.levels
    assert [lv.shape for lv in levels] == [(6, 16 >> k, 16 >> k, 3) for k in range(5)]
    assert all(lv.dtype == np.float32 and not lv.flags.writeable for lv in levels)
    assert levels[0].base is cube or levels[0].base.base is cube
    assert np.shares_memory(levels[0], cube.levels[0])
    with pytest.raises(ValueError):
        levels[0][0, 0, 0, 0] = 1.0
    v = vol.voxels
    assert v.shape == (12, 12, 12, 3) and not v.flags.writeable and np.shares_memory(v, vol.voxels)
    with pytest.raises(AttributeError):
        vol.levels
    with pytest.raises(AttributeError):
        cube.voxels
    # The views outlive every other reference to the map.
    m = msenv.bake(ENV, layout="volume", size=4)
    vox = m.voxels
    del m
    assert np.isfinite(vox).all()


def test_metadata_save_open_round_trip(maps, tmp_path):
    for m in maps:
        meta = m.metadata
        assert meta["layout"] == m.layout and meta["format"] == "rgba16f" and meta["source"] == "array"
        m.save(tmp_path / "m.ktx2")
        back = msenv.open(tmp_path / "m.ktx2")
        assert back.metadata == meta
        d = np.random.default_rng(3).normal(size=(50, 3))
        np.testing.assert_array_equal(back.sample(d, 30.0), m.sample(d, 30.0))
        m.save(tmp_path / "m32.ktx2", format="rgba32f")
        assert msenv.open(tmp_path / "m32.ktx2").metadata["format"] == "rgba32f"
    assert maps.volume.coordinate(1.0) == pytest.approx(0.15)
    assert maps.cube.coordinate(np.array([1e9]))[0] == 0.0


def test_files_another_tool_wrote(data):
    f = data / "ktx2" / "libktx_cube_rgba16f_7mips.ktx2"
    with pytest.raises(ValueError, match="no msenv metadata.*s_max= and ratio="):
        msenv.open(f)
    m = msenv.open(f, s_max=1024.0, ratio=2.0)
    assert m.layout == "cube" and m.size == 64 and len(m.levels) == 7
    assert m.level_shininess[:3] == [1024.0, 512.0, 256.0]
    # At a level's own shininess the sample is the bilinear fetch of that level.
    assert m.sample([[1, 0, 0]], 1024.0).shape == (1, 3)


def test_file_errors_are_os_errors_naming_the_file(tmp_path):
    missing = tmp_path / "nope.hdr"
    for call in (lambda: msenv.read_image(missing), lambda: msenv.bake(missing), lambda: msenv.exact(missing, [[0, 1, 0]], 1.0),
                 lambda: msenv.open(tmp_path / "nope.ktx2"), lambda: msenv.render(tmp_path / "nope.toml"),
                 lambda: msenv.load_mesh(tmp_path / "nope.obj")):
        with pytest.raises(OSError) as e:
            call()
        assert "nope." in str(e.value)
    with pytest.raises(OSError, match="header says"):
        msenv.bake(missing.parent / "x.hdr" if False else _huge(tmp_path), max_pixels=10)


def _huge(tmp_path):
    p = tmp_path / "small.hdr"
    msenv.write_image(p, ENV)
    return p


BAD_ENV = {
    "truncated.hdr": "truncated.hdr",
    "huge_dims.hdr": "2000000×1000000",
    "not_an_image.hdr": "not a Radiance HDR",
    "empty.exr": "empty",
    "courtyard_dwab.exr": "DWAB",
    "wrong_aspect_1000x300.hdr": "accepted shapes are 2:1",
}


def test_every_bad_input_raises_the_right_exception(data):
    bad = data / "bad"
    seen = set()
    for name, msg in BAD_ENV.items():
        for call in (msenv.read_environment, msenv.bake):
            with pytest.raises(OSError) as e:
                call(bad / name)
            assert msg in str(e.value) and name in str(e.value), str(e.value)
        seen.add(name)
    with pytest.warns(RuntimeWarning, match="NaN, ±Inf or negative"):
        env = msenv.read_environment(bad / "nan_inf_negative.exr")
    assert np.isfinite(env).all() and (env >= 0).all()
    seen.add("nan_inf_negative.exr")
    # The malformed meshes: an OSError naming the file, or a documented
    # repair with a warning; never another exception, never a crash.
    for p in sorted(bad.rglob("*")):
        if p.suffix not in (".obj", ".gltf", ".glb"):
            continue
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always")
            try:
                m = msenv.load_mesh(p)
                assert np.isfinite(m["positions"]).all() and np.isfinite(m["normals"]).all(), p
            except OSError as e:
                assert p.name in str(e), str(e)
        seen.add(p.relative_to(bad).parts[0])
    for name in ("index_out_of_range.obj", "truncated.obj"):
        with pytest.raises(OSError, match=name):
            msenv.load_mesh(bad / name)
    assert seen >= {p.name for p in bad.iterdir()}, {p.name for p in bad.iterdir()} - seen


def test_a_second_python_thread_runs_during_a_bake():
    env = np.random.default_rng(4).uniform(0, 2, (256, 512, 3)).astype(np.float32)
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.05)
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < 0.5:  # bakes for at least half a second
        msenv.bake(env, layout="volume", size=48, eval="texel")
    t1 = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if t0 < x < t1]
    assert t1 - t0 > 0.2, "the bake is too short to tell"
    # With the GIL held the thread could not tick at all during the bake.
    assert len(during) > 0.3 * (t1 - t0) / 0.0011, (len(during), t1 - t0)


def test_ctrl_c_interrupts_a_long_call_cleanly():
    script = textwrap.dedent("""
        import signal, sys, time, numpy as np, msenv
        # A child of a non-interactive shell may start with SIGINT ignored.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        env = np.random.default_rng(0).uniform(0, 1, (512, 1024, 3)).astype(np.float32)
        d = np.random.default_rng(1).normal(size=(200000, 3))
        print("start", flush=True)
        t = time.perf_counter()
        try:
            msenv.exact(env, d, 50.0)
            print("finished", flush=True)
        except KeyboardInterrupt:
            print("interrupted %.3f" % (time.perf_counter() - t), flush=True)
        # The package still works after the interrupt.
        print(msenv.bake(env[::8, ::8], layout="cube", size=8, levels=3).size, flush=True)
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "start"
    time.sleep(0.5)
    t = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    lines = out.split()
    assert lines[0] == "interrupted", out + err
    assert time.perf_counter() - t < 5.0
    assert lines[-1] == "8"
    assert "panicked" not in err, err


def sphere_arrays(n=24):
    th, ph = np.meshgrid(np.linspace(0, np.pi, n), np.linspace(0, 2 * np.pi, 2 * n), indexing="ij")
    pos = np.stack([np.sin(th) * np.sin(ph), np.cos(th), -np.sin(th) * np.cos(ph)], -1).reshape(-1, 3)
    idx = []
    for i in range(n - 1):
        for j in range(2 * n - 1):
            a, b, c, d = i * 2 * n + j, i * 2 * n + j + 1, (i + 1) * 2 * n + j, (i + 1) * 2 * n + j + 1
            idx += [[a, c, b], [b, c, d]]
    return pos, np.array(idx)


def test_white_furnace_render_of_a_scene_built_in_python():
    # A constant environment, kd + ks = 1: every pixel, object or background,
    # is the constant (the prefilterable model; a Python mesh and textures).
    c = np.float32([0.5, 1.0, 2.0])
    pos, idx = sphere_arrays()
    kd_tex = np.full((8, 16, 3), 0.25, np.float32)
    g = np.random.default_rng(0).uniform(0, 1, (8, 16)).astype(np.float32)
    scene = msenv.Scene(
        camera=msenv.Camera(position=(0, 0.3, 3), width=40, height=30),
        environment=np.broadcast_to(c, (128, 256, 3)).copy(),
        objects=[msenv.Object(msenv.Mesh(pos, idx), msenv.Material(kd=kd_tex, ks=0.75, shininess_map=g, shininess_max=500), scale=0.8),
                 msenv.Object("torus", msenv.Material(kd=[0.5, 0.5, 0.5], ks=0.5, roughness=0.3), translate=(0.8, 0, 0), scale=0.3)],
    )
    # One sample per pixel: with 4 (MSAA) a pixel centre outside the covering
    # triangle extrapolates its attributes, as a GPU does, and a sphere's
    # degenerate pole triangles then give a zero normal.
    for layout in ("volume", "cube"):
        img, gb = msenv.render(scene, layout=layout, gbuffer=True, samples=1)
        assert img.shape == (30, 40, 3) and gb["mask"].sum() > 100
        np.testing.assert_allclose(img, np.broadcast_to(c, img.shape), rtol=2e-5)
    ref = msenv.reference(scene, model="exact")
    np.testing.assert_allclose(ref, np.broadcast_to(c, ref.shape), rtol=1e-2)
    # A baked Map as the environment.
    scene.environment = msenv.bake(scene.environment, layout="cube", size=16, levels=5, format="rgba32f")
    np.testing.assert_allclose(msenv.render(scene, samples=1), np.broadcast_to(c, img.shape), rtol=2e-5)
    with pytest.raises(ValueError, match="a baked map cannot stand in"):
        msenv.reference(scene)


def test_ggx_scene_built_in_python_is_shaded_by_the_split_sum():
    # glTF metallic-roughness under a constant sky: the split sum is exact
    # there (its DFG table the only approximation), so the fast path, the
    # split-sum reference and the full GGX integral all give the constant
    # times c_diff + F0·A + B; a metal (base 1, metallic 1) reflects F0 = 1.
    c = 0.8
    pos, idx = sphere_arrays()
    rough = np.linspace(0.3, 0.9, 16, dtype=np.float32)[None, :].repeat(4, 0)
    scene = msenv.Scene(
        camera=msenv.Camera(position=(0, 0.3, 3), width=40, height=30),
        environment=np.full((64, 128, 3), c, np.float32),
        objects=[msenv.Object(msenv.Mesh(pos, idx), msenv.Material(base_color=1.0, metallic=1.0, roughness=rough), scale=0.8)],
        brdf="ggx",
    )
    img, gb = msenv.render(scene, layout="cube", gbuffer=True, samples=1)
    m = gb["mask"] > 0.5
    assert m.sum() > 100
    ss = msenv.reference(scene, model="split-sum")
    truth = msenv.reference(scene)  # the full GGX integral, the default for such a scene
    np.testing.assert_allclose(img[m], ss[m], rtol=5e-3)
    np.testing.assert_allclose(truth[m], ss[m], rtol=5e-3)
    # The specular albedo is below 1 (single scattering loses energy: most
    # at high roughness and grazing views, down to ~0.6 here).
    assert (img[m] < c * 1.0001).all() and (img[m] > 0.5 * c).any() and img[m].min() > 0.25 * c
    # The materials' rules: Phong keys are refused in a GGX scene, and the
    # brdf is named.
    scene.objects[0].material = msenv.Material(kd=0.5)
    with pytest.raises(ValueError, match="base_color, metallic and roughness"):
        msenv.render(scene)
    scene.brdf = "blinn"
    with pytest.raises(ValueError, match="must be 'phong' or 'ggx'"):
        msenv.render(scene)


def test_help_explains_every_bake_argument():
    doc = msenv.bake.__doc__
    for kw in ("source", "layout", "size", "cube_size", "volume_size", "levels", "shininess_max", "quality", "format",
               "eval", "device", "radius", "rho_min", "projection", "max_pixels", "out", "dump", "threads", "lobe",
               "roughness_mapping", "roughness_min"):
        assert f"  {kw}:" in doc, kw
    for f in (msenv.exact, msenv.render, msenv.reference, msenv.compare, msenv.open, msenv.read_image,
              msenv.read_environment, msenv.write_image, msenv.Map.sample, msenv.Map.save, msenv.IblMap,
              msenv.IblMap.sample, msenv.IblMap.save):
        assert f.__doc__ and len(f.__doc__) > 80, f


def test_keyword_defaults_are_the_measured_defaults():
    import inspect

    sig = inspect.signature(msenv.bake).parameters
    # rho_min: each lobe's own default (volume_rho_min for Phong, ggx_volume_rho_min for GGX).
    assert sig["rho_min"].default is None
    ones = np.ones((8, 16, 3), np.float32)
    assert msenv.bake(ones, layout="volume", size=8).coordinate(1.0) == pytest.approx(msenv.DEFAULTS["volume_rho_min"])
    assert msenv.bake(ones, lobe="ggx", layout="volume", size=8).rho_min == msenv.DEFAULTS["ggx_volume_rho_min"]
    assert sig["max_pixels"].default == msenv.DEFAULTS["max_pixels"]
    assert sig["format"].default == "rgba16f" and sig["quality"].default == "default"
    # The CLI's: --layout both for phong, the cube chain for a microfacet lobe; --lobe phong; --roughness-mapping gltf.
    assert sig["layout"].default is None and sig["lobe"].default == "phong"
    assert sig["roughness_mapping"].default == "gltf" and sig["roughness_min"].default is None

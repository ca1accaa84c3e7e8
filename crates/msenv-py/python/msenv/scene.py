"""Scenes built in Python, the counterpart of a scene TOML file.

``msenv.render`` and ``msenv.reference`` take either a TOML path or a
:class:`Scene`. Every field mirrors the scene file's key of the same name
(README, "Scenes"); arrays are numpy arrays, textures linear float.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional, Sequence, Union


Vec3 = Sequence[float]


@dataclass
class Camera:
    """A pinhole (``fov_y_deg``) or, with ``view_height`` set, orthographic camera.

    position, target, up: world coordinates (+Y up); the camera looks from
    position towards target. width, height: the image size in pixels.
    """

    position: Vec3 = (0.0, 0.5, 3.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_y_deg: float = 40.0
    view_height: Optional[float] = None
    width: int = 640
    height: int = 480


@dataclass
class Mesh:
    """An indexed triangle mesh in object space.

    positions: (V, 3) float; indices: (T, 3) integers into positions;
    normals: (V, 3) or None (computed, area-weighted); uvs: (V, 2) or None
    (spherical ones are made when a material uses a texture). UV (0, 0) is
    the top-left corner of a texture image.
    """

    positions: Any
    indices: Any
    normals: Any = None
    uvs: Any = None

    @staticmethod
    def load(path: str) -> "Mesh":
        """Reads an .obj / .gltf / .glb file (``msenv.load_mesh``)."""
        from ._msenv import load_mesh

        d = load_mesh(path)
        return Mesh(d["positions"], d["indices"], d["normals"], d["uvs"])


@dataclass
class Material:
    """The prefilterable model's material: ``kd·S(N,1) + ks·S(R,s)``.

    kd, ks: a grey number, an RGB triple, or an (H, W, 3) / (H, W) linear
    float texture. The shininess comes from at most one of: ``shininess`` (a
    number, or a texture holding s itself), ``shininess_map`` (a texture of
    g in [0, 1] meaning s = shininess_min·(shininess_max/shininess_min)^g, as
    a PNG shininess map in a scene file) or ``roughness`` (glTF perceptual
    roughness, a number or a texture). None everywhere: kd 0.05, ks 0.9,
    s 200 (the scene file's defaults).

    In a ``Scene(brdf="ggx")`` the material is glTF metallic-roughness,
    shaded by the GGX split sum: ``base_color`` (grey, RGB or texture; glTF's
    default 1), ``metallic`` and ``roughness`` (numbers in [0, 1] or (H, W)
    textures; default 1); kd, ks and the shininess keys are refused there.
    """

    kd: Any = None
    ks: Any = None
    shininess: Any = None
    shininess_map: Any = None
    shininess_min: float = 1.0
    shininess_max: float = 2048.0
    roughness: Any = None
    base_color: Any = None
    metallic: Any = None


@dataclass
class Object:
    """A mesh placed in the world: scaled, then rotated about X, Y, Z
    (degrees), then translated. ``mesh`` is a :class:`Mesh`, a builtin name
    ('sphere', 'plane', 'torus', tessellated by ``detail``) or a mesh file
    path. ``material`` None takes the file's (glTF) or the default."""

    mesh: Union[Mesh, str]
    material: Optional[Material] = None
    translate: Vec3 = (0.0, 0.0, 0.0)
    rotate_deg: Vec3 = (0.0, 0.0, 0.0)
    scale: Union[float, Vec3] = 1.0
    detail: int = 1


@dataclass
class Scene:
    """A camera, an environment and objects.

    environment: a panorama path, a list of six face paths, an environment
    array ((H, W, 3) lat-long or cross, (6, n, n, 3) faces), a
    :class:`msenv.Map` (rendered with as it is; the background is its
    sharpest level), or None for the embedded sunset. env_rotation_deg turns
    the environment about +Y. exposure: the display exposure (None:
    automatic from the environment). brdf: "phong" (the materials are the
    prefilterable model's) or "ggx" (glTF metallic-roughness, the split sum;
    the environment must then be a panorama).
    """

    camera: Camera = field(default_factory=Camera)
    environment: Any = None
    objects: Sequence[Object] = field(default_factory=list)
    env_rotation_deg: float = 0.0
    exposure: Optional[float] = None
    brdf: str = "phong"


__all__ = ["Camera", "Material", "Mesh", "Object", "Scene"]

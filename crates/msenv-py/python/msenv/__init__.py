"""msenv: multi-scale environment maps on numpy arrays.

Prefilter captured HDR light with the normalised Phong lobe at every
shininess, store it as a cube mip chain or a 3-D volume, sample it exactly as
a GPU reads the file, and check it against the exact reference; render
glossy objects whose shininess varies over the surface and compare them with
brute-force references.

    import msenv
    cube, volume = msenv.bake("studio.hdr")          # the CLI's defaults
    rgb = volume.sample(dirs, shininess)             # (N, 3) float32, S(d, s)
    ref = msenv.exact("studio.hdr", dirs, shininess) # (N, 3) float64
    volume.save("studio.volume.ktx2")
    ggx = msenv.bake("studio.hdr", lobe="ggx")       # an IblMap: the GGX chain, by roughness
    rgb = ggx.sample(dirs, roughness)                # (N, 3) float32, P(d, r)

The Phong maps' quantity is

    S(d, s) = (s + 1)/(2π) ∫_{d·ω>0} L(ω) (d·ω)^s dω

in linear radiance, directions in a right-handed world frame with +Y up;
the microfacet maps (``lobe='ggx' | 'charlie' | 'lambertian'``) hold the
split sum's prefiltered radiance P(d, r) at perceptual roughness r (their
metadata states the kernel).
Long calls release the GIL, run on all cores (``threads=`` limits them) and
stop on Ctrl-C with KeyboardInterrupt. Bad arguments raise ValueError naming
the argument; unreadable files raise OSError naming the file.
"""

from __future__ import annotations

from typing import NamedTuple, Union

from . import _msenv
from ._msenv import (
    DEFAULT_ENV_NAME,
    DEFAULTS,
    IblMap,
    Map,
    __version__,
    auto_exposure,
    bake,
    compare,
    exact,
    irradiance_sh,
    latlong_dirs,
    load_mesh,
    open,
    read_environment,
    read_image,
    reference,
    render,
    write_image,
)
from .scene import Camera, Material, Mesh, Object, Scene


class Maps(NamedTuple):
    """Both layouts of one bake (``bake(layout='both')``): unpack it as
    ``cube, volume = msenv.bake(...)``. Two Map objects for the Phong lobe,
    two IblMap objects (the GGX chain and the GGX volume) for
    ``lobe='ggx'``."""

    cube: Union[Map, IblMap]
    volume: Union[Map, IblMap]


__all__ = [
    "DEFAULTS",
    "DEFAULT_ENV_NAME",
    "Camera",
    "IblMap",
    "Map",
    "Maps",
    "Material",
    "Mesh",
    "Object",
    "Scene",
    "__version__",
    "auto_exposure",
    "bake",
    "compare",
    "exact",
    "irradiance_sh",
    "latlong_dirs",
    "load_mesh",
    "open",
    "read_environment",
    "read_image",
    "reference",
    "render",
    "write_image",
]

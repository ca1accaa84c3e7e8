"""Type stubs of the msenv extension module (re-exported by ``msenv``)."""

from __future__ import annotations

import os
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

from . import Maps
from .scene import Scene

PathLike = Union[str, "os.PathLike[str]"]
#: A path, six face paths (+X -X +Y -Y +Z -Z), an environment array, or None (the embedded sunset).
Source = Union[PathLike, Sequence[PathLike], npt.ArrayLike, None]
Floats = npt.NDArray[np.float32]
Layout = Literal["both", "cube", "volume"]
Lobe = Literal["phong", "ggx", "charlie", "lambertian"]
RoughnessMapping = Literal["gltf", "filament"]
Quality = Literal["draft", "default", "high"]
Format = Literal["rgba16f", "rgba32f", "rgb9e5", "b10g11r11"]
Eval = Literal["auto", "texel", "rows", "domes", "harmonics"]
Projection = Literal["latlong", "hcross", "vcross", "faces", "angular", "mirrorball", "fisheye", "dual-fisheye"]
Numbers = Union[float, Sequence[float]]

__version__: str
DEFAULTS: Dict[str, Any]
DEFAULT_ENV_NAME: str

class Map:
    """A multi-scale environment map (cube mip chain or volume), immutable."""

    @property
    def layout(self) -> Literal["cube", "volume"]: ...
    @property
    def size(self) -> int: ...
    @property
    def format(self) -> Format: ...
    @property
    def s_max(self) -> float: ...
    @property
    def level_shininess(self) -> List[float]:
        """Cube only: the shininess of each level."""
    @property
    def levels(self) -> List[Floats]:
        """Cube only: read-only (6, n, n, 3) views, [face, row, column]."""
    @property
    def voxels(self) -> Floats:
        """Volume only: a read-only (N, N, N, 3) view, [k, j, i]."""
    @property
    def metadata(self) -> Dict[str, Any]: ...
    def coordinate(self, shininess: Union[float, npt.ArrayLike]) -> Union[float, npt.NDArray[np.float64]]:
        """Volume: the radius rho(s); cube: the mip level lod(s)."""
    def sample(self, dirs: npt.ArrayLike, shininess: Union[float, npt.ArrayLike], *, threads: Optional[int] = None) -> Floats:
        """S(d, s) as a GPU reads this map: dirs (N, 3), shininess (N,) or a number → (N, 3) float32."""
    def save(self, path: PathLike, format: Optional[Format] = None) -> None: ...
    def to_bytes(self, format: Optional[Format] = None) -> bytes: ...

class IblMap:
    """A microfacet map indexed by perceptual roughness (GGX / Charlie cube chain, the irradiance cube, or the GGX volume), immutable."""

    @property
    def layout(self) -> Literal["cube", "volume"]: ...
    @property
    def lobe(self) -> Literal["ggx", "charlie", "lambertian"]: ...
    @property
    def size(self) -> int: ...
    @property
    def format(self) -> Format: ...
    @property
    def level_roughness(self) -> List[float]:
        """Cube only: the roughness r_k of each level (level 0: r = 0, the source)."""
    @property
    def roughness_mapping(self) -> RoughnessMapping:
        """Cube only: roughness <-> mip level."""
    @property
    def roughness_min(self) -> float:
        """Volume only: the smallest roughness stored (the outer shell)."""
    @property
    def rho_min(self) -> float:
        """Volume only: the radius of r = 1."""
    @property
    def radius(self) -> Literal["log", "linear"]:
        """Volume only: the roughness-to-radius function."""
    @property
    def levels(self) -> List[Floats]:
        """Cube only: read-only (6, n, n, 3) views, [face, row, column]."""
    @property
    def voxels(self) -> Floats:
        """Volume only: a read-only (N, N, N, 3) view, [k, j, i]."""
    @property
    def metadata(self) -> Dict[str, Any]: ...
    def coordinate(self, roughness: Union[float, npt.ArrayLike]) -> Union[float, npt.NDArray[np.float64]]:
        """Cube: the mip level lod(r); volume: the radius rho(r)."""
    def sample(self, dirs: npt.ArrayLike, roughness: Union[float, npt.ArrayLike], *, threads: Optional[int] = None) -> Floats:
        """P(d, r) as a GPU reads this map: dirs (N, 3), roughness in [0, 1], (N,) or a number → (N, 3) float32."""
    def save(self, path: PathLike, format: Optional[Format] = None) -> None: ...
    def to_bytes(self, format: Optional[Format] = None) -> bytes: ...

@overload
def bake(
    source: Source = None, *, layout: Optional[Literal["both"]] = None, lobe: Literal["phong"] = "phong",
    roughness_mapping: RoughnessMapping = "gltf", roughness_min: Optional[float] = None, size: Optional[int] = None, cube_size: Optional[int] = None,
    volume_size: Optional[int] = None, levels: Optional[int] = None, shininess_max: Optional[float] = None,
    quality: Quality = "default", format: Format = "rgba16f", eval: Eval = "auto", device: Literal["cpu", "gpu"] = "cpu",
    radius: Literal["log", "sqrt"] = "log", rho_min: Optional[float] = None, projection: Optional[Projection] = None,
    fov: Optional[Numbers] = None, lens_center: Optional[Sequence[float]] = None, lens_radius: Optional[Numbers] = None,
    view_dir: Optional[Sequence[float]] = None,
    max_pixels: int = 134217728, out: Optional[PathLike] = None, dump: Optional[PathLike] = None, sh: bool = False,
    threads: Optional[int] = None,
) -> Maps: ...
@overload
def bake(
    source: Source = None, *, layout: Literal["cube", "volume"], lobe: Literal["phong"] = "phong",
    roughness_mapping: RoughnessMapping = "gltf", roughness_min: Optional[float] = None, size: Optional[int] = None, cube_size: Optional[int] = None,
    volume_size: Optional[int] = None, levels: Optional[int] = None, shininess_max: Optional[float] = None,
    quality: Quality = "default", format: Format = "rgba16f", eval: Eval = "auto", device: Literal["cpu", "gpu"] = "cpu",
    radius: Literal["log", "sqrt"] = "log", rho_min: Optional[float] = None, projection: Optional[Projection] = None,
    fov: Optional[Numbers] = None, lens_center: Optional[Sequence[float]] = None, lens_radius: Optional[Numbers] = None,
    view_dir: Optional[Sequence[float]] = None,
    max_pixels: int = 134217728, out: Optional[PathLike] = None, dump: Optional[PathLike] = None, sh: bool = False,
    threads: Optional[int] = None,
) -> Map: ...
@overload
def bake(
    source: Source = None, *, layout: Literal["both"], lobe: Literal["ggx"],
    roughness_mapping: RoughnessMapping = "gltf", roughness_min: Optional[float] = None, size: Optional[int] = None, cube_size: Optional[int] = None,
    volume_size: Optional[int] = None, levels: Optional[int] = None, shininess_max: Optional[float] = None,
    quality: Quality = "default", format: Format = "rgba16f", eval: Eval = "auto", device: Literal["cpu", "gpu"] = "cpu",
    radius: Literal["log", "sqrt"] = "log", rho_min: Optional[float] = None, projection: Optional[Projection] = None,
    fov: Optional[Numbers] = None, lens_center: Optional[Sequence[float]] = None, lens_radius: Optional[Numbers] = None,
    view_dir: Optional[Sequence[float]] = None,
    max_pixels: int = 134217728, out: Optional[PathLike] = None, dump: Optional[PathLike] = None, sh: bool = False,
    threads: Optional[int] = None,
) -> Maps: ...
@overload
def bake(
    source: Source = None, *, layout: Optional[Literal["cube", "volume", "irradiance"]] = None, lobe: Literal["ggx", "charlie", "lambertian"],
    roughness_mapping: RoughnessMapping = "gltf", roughness_min: Optional[float] = None, size: Optional[int] = None, cube_size: Optional[int] = None,
    volume_size: Optional[int] = None, levels: Optional[int] = None, shininess_max: Optional[float] = None,
    quality: Quality = "default", format: Format = "rgba16f", eval: Eval = "auto", device: Literal["cpu", "gpu"] = "cpu",
    radius: Literal["log", "sqrt"] = "log", rho_min: Optional[float] = None, projection: Optional[Projection] = None,
    fov: Optional[Numbers] = None, lens_center: Optional[Sequence[float]] = None, lens_radius: Optional[Numbers] = None,
    view_dir: Optional[Sequence[float]] = None,
    max_pixels: int = 134217728, out: Optional[PathLike] = None, dump: Optional[PathLike] = None, sh: bool = False,
    threads: Optional[int] = None,
) -> IblMap: ...
@overload
def bake(
    source: Source = None, *, layout: Literal["irradiance"], lobe: Literal["phong", "lambertian"] = "phong",
    roughness_mapping: RoughnessMapping = "gltf", roughness_min: Optional[float] = None, size: Optional[int] = None, cube_size: Optional[int] = None,
    volume_size: Optional[int] = None, levels: Optional[int] = None, shininess_max: Optional[float] = None,
    quality: Quality = "default", format: Format = "rgba16f", eval: Eval = "auto", device: Literal["cpu", "gpu"] = "cpu",
    radius: Literal["log", "sqrt"] = "log", rho_min: Optional[float] = None, projection: Optional[Projection] = None,
    fov: Optional[Numbers] = None, lens_center: Optional[Sequence[float]] = None, lens_radius: Optional[Numbers] = None,
    view_dir: Optional[Sequence[float]] = None,
    max_pixels: int = 134217728, out: Optional[PathLike] = None, dump: Optional[PathLike] = None, sh: bool = False,
    threads: Optional[int] = None,
) -> IblMap: ...
def open(path: PathLike, *, s_max: Optional[float] = None, ratio: Optional[float] = None) -> Union[Map, IblMap]:
    """A Phong map as a Map; a microfacet one (.ggx / .ggx-volume / .charlie / .irradiance .ktx2) as an IblMap."""
def exact(
    source: Source, dirs: npt.ArrayLike, shininess: Union[float, npt.ArrayLike], *,
    lobe: Literal["phong", "ggx", "charlie", "lambertian"] = "phong", projection: Optional[Projection] = None,
    fov: Optional[Numbers] = None, lens_center: Optional[Sequence[float]] = None, lens_radius: Optional[Numbers] = None,
    view_dir: Optional[Sequence[float]] = None, max_pixels: int = 134217728, threads: Optional[int] = None,
) -> npt.NDArray[np.float64]: ...
def read_image(path: PathLike, *, max_pixels: int = 134217728) -> Floats: ...
def read_environment(
    source: Source, *, projection: Optional[Projection] = None, fov: Optional[Numbers] = None,
    lens_center: Optional[Sequence[float]] = None, lens_radius: Optional[Numbers] = None,
    view_dir: Optional[Sequence[float]] = None, max_pixels: int = 134217728,
) -> Floats: ...
def irradiance_sh(
    source: Source, *, projection: Optional[Projection] = None, fov: Optional[Numbers] = None,
    lens_center: Optional[Sequence[float]] = None, lens_radius: Optional[Numbers] = None,
    view_dir: Optional[Sequence[float]] = None, max_pixels: int = 134217728,
) -> npt.NDArray[np.float64]:
    """SH9 irradiance coefficients (9, 3), EXT_lights_image_based order: E(n) = sum c_i Y_i(n)."""
def write_image(path: PathLike, image: npt.ArrayLike, *, exposure: float = 1.0) -> None: ...
def auto_exposure(source: Source, *, projection: Optional[Projection] = None) -> float: ...
def latlong_dirs(width: int, height: int) -> npt.NDArray[np.float64]: ...
def load_mesh(path: PathLike) -> Dict[str, Any]: ...
def render(
    scene: Union[PathLike, Scene], *, layout: Literal["volume", "cube"] = "volume", eval: Eval = "auto", samples: Literal[1, 4] = 4,
    model: Literal["prefiltered", "phong", "modified"] = "prefiltered", width: Optional[int] = None, height: Optional[int] = None,
    exposure: Optional[float] = None, gbuffer: bool = False, threads: Optional[int] = None,
) -> Union[Floats, Tuple[Floats, Dict[str, Floats]]]: ...
def reference(
    scene: Union[PathLike, Scene], *, model: Optional[Literal["exact", "phong", "modified", "ggx", "split-sum"]] = None, width: Optional[int] = None,
    height: Optional[int] = None, gbuffer: bool = False, threads: Optional[int] = None,
) -> Union[Floats, Tuple[Floats, Dict[str, Floats]]]: ...
def compare(
    a: Union[PathLike, npt.ArrayLike], b: Union[PathLike, npt.ArrayLike], *, mask: Union[PathLike, npt.ArrayLike, None] = None,
    exposure: float = 1.0, heatmap: Union[PathLike, bool, None] = None, heat_scale: float = 8.0,
) -> Dict[str, Any]: ...

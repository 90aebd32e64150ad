"""phongref: the reference ray caster for the Phong and Blinn-Phong models,
its rasterizer and its image oracle.

Images are numpy arrays of shape (H, W, 4), float32: R, G, B and coverage,
row 0 at the top. Dicts are what the command line prints with --json.
See docs/python.md.
"""

import os
from typing import Any, Dict, Literal, Mapping, Optional, Sequence, Tuple, Union, final, overload

import numpy as np
import numpy.typing as npt

__version__: str
__all__ = [
    "__version__",
    "Scene",
    "load_scene",
    "render",
    "raster",
    "compare",
    "read_image",
    "write_exr",
    "write_png",
    "InputError",
    "SceneError",
]

_Image = npt.NDArray[np.float32]
"""An (H, W, 4) float32 array: R, G, B, coverage."""

_ImageLike = Union[str, "os.PathLike[str]", npt.ArrayLike]
"""A path to an EXR or PNG file, or an (H, W, 3) or (H, W, 4) array."""

_Limits = Union[Mapping[str, float], str, Sequence[str]]
"""{"rmse": 0.01}, "rmse=0.01" or ["rmse=0.01", "mae=0.001"]."""

class InputError(ValueError):
    """An input phongref cannot use: a scene, mesh or image file, or scene
    text. `file`, `line` and `key` say where (None when unknown)."""

    file: Optional[str]
    line: Optional[int]
    key: Optional[str]
    message: str

class SceneError(InputError):
    """A scene (or a mesh it names) that phongref cannot use."""

@final
class Scene:
    """A validated scene: every default applied, every mesh loaded."""

    @staticmethod
    def from_toml(text: str, base_dir: Optional[Union[str, "os.PathLike[str]"]] = None) -> "Scene":
        """Parses and validates scene TOML; mesh paths are relative to
        `base_dir` (default: the current folder). Errors name the text
        `<string>`."""
    def to_dict(self) -> Dict[str, Any]:
        """The resolved scene as `phongref scene --json` prints it."""
    @property
    def path(self) -> str:
        """The scene file (`<string>` for text)."""
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def sha256(self) -> str:
        """SHA-256 of the scene text, hex."""

def load_scene(path: Union[str, "os.PathLike[str]"]) -> Scene:
    """Reads and validates a scene file (.toml or .json) and its meshes.
    Raises SceneError (file, line, key) or OSError."""

@overload
def render(
    scene: Scene,
    *,
    spp: Optional[int] = None,
    light_samples: Optional[int] = None,
    shadows: Optional[bool] = None,
    precision: Literal["f64", "f32"] = "f64",
    threads: Optional[int] = None,
    tessellate: bool = False,
    return_stats: Literal[False] = False,
) -> _Image: ...
@overload
def render(
    scene: Scene,
    *,
    spp: Optional[int] = None,
    light_samples: Optional[int] = None,
    shadows: Optional[bool] = None,
    precision: Literal["f64", "f32"] = "f64",
    threads: Optional[int] = None,
    tessellate: bool = False,
    return_stats: Literal[True],
) -> Tuple[_Image, Dict[str, Any]]:
    """Ray-casts the scene: the reference image, bit for bit the EXR
    `phongref render` writes. None keeps the scene's setting. With
    `return_stats`, also the dict `render --json` prints (render_s,
    primary_rays, shadow_rays, mrays, threads, ...). Runs without the GIL;
    Ctrl-C stops it and raises KeyboardInterrupt; work that cannot fit in
    memory raises MemoryError before it allocates."""

def raster(
    scene: Scene,
    mode: Literal["flat", "gouraud", "phong"] = "phong",
    backend: Literal["cpu"] = "cpu",
    *,
    threads: Optional[int] = None,
) -> _Image:
    """The CPU rasterizer in a shading mode: bit for bit the EXR
    `phongref raster` writes. Ctrl-C stops it (KeyboardInterrupt); work
    that cannot fit in memory raises MemoryError."""

def compare(
    reference: _ImageLike,
    image: _ImageLike,
    *,
    mask: Union[None, Literal["coverage", "interior"], str, "os.PathLike[str]", npt.ArrayLike] = None,
    srgb: bool = False,
    fail: Optional[float] = None,
    failpercent: Optional[float] = None,
    hardfail: Optional[float] = None,
    allowfailures: Optional[int] = None,
    warn: Optional[float] = None,
    warnpercent: Optional[float] = None,
    hardwarn: Optional[float] = None,
    fail_above: Optional[_Limits] = None,
    fail_below: Optional[_Limits] = None,
    flip_ppd: float = 67.0,
    heatmap: Optional[Union[str, "os.PathLike[str]"]] = None,
    heatmap_max: Optional[float] = None,
) -> Dict[str, Any]:
    """`phongref compare --json` as a dict (an infinite PSNR is
    float('inf')): rmse, mae, max_abs, max_at, psnr, mean_rel, flip_mean,
    pixels, over_fail, over_warn, verdict. A `heatmap` that is one of the
    images or the mask (through any link) raises ValueError."""

def read_image(path: Union[str, "os.PathLike[str]"], *, srgb: bool = False) -> _Image:
    """An EXR or PNG as (H, W, 4) float32 (coverage 1 where the file has
    none)."""

def write_exr(
    path: Union[str, "os.PathLike[str]"],
    image: npt.ArrayLike,
    *,
    attributes: Optional[Sequence[Tuple[str, str]]] = None,
) -> None:
    """Writes an (H, W, 3|4) array as phongref's EXR (f32 R, G, B, A)."""

def write_png(
    path: Union[str, "os.PathLike[str]"], image: npt.ArrayLike, *, srgb: bool = False
) -> None:
    """Writes the R, G, B channels as an 8-bit PNG, phongref's way."""

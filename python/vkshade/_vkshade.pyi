# Type stubs of the extension module (python/src/lib.rs).
import os
from pathlib import Path
from typing import Any, Dict, List, Literal, Mapping, Optional, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str

StrPath = Union[str, "os.PathLike[str]"]
FloatArray = npt.NDArray[np.float32]
UIntArray = npt.NDArray[np.uint32]

class Frame(TypedDict):
    """A frame with its AOVs, as `Context.render(..., aovs=True)` gives it."""

    rgba: FloatArray  # (H, W, 4)
    ambient: FloatArray  # (H, W, 3)
    diffuse: FloatArray  # (H, W, 3)
    specular: FloatArray  # (H, W, 3)
    light_count: UIntArray  # (H, W)

Image = Union[FloatArray, Frame]
Culling = Literal["auto", "host", "device", "off"]

class CompareReport(TypedDict):
    """`vkshade compare --json`'s report."""

    width: int
    height: int
    rtol: float
    atol: float
    max_exponent: float
    mean_abs_error: float
    rms_error: float
    psnr_db: float
    max_abs_error: float
    max_error_at: Tuple[int, int, str]
    max_error_band_nm: Optional[float]
    bands_compared: int
    covered_pixels: int
    failing_pixels: int
    allowed_failing_pixels: int
    nonfinite_test: int
    nonfinite_reference: int
    emptiness_mismatches: int
    matches: bool

# The frame's timings and counts: the library's FrameStats, with the keys
# `vkshade render --json` gives them (device_time_ns, cull_method, bands,
# light_evaluations, ...).
FrameStats = Dict[str, Any]
# A device as `vkshade devices --json` lists it, and `default`.
DeviceInfo = Dict[str, Any]

class Scene:
    """A validated scene (docs/scene-format.md)."""

    @staticmethod
    def load(path: StrPath) -> Scene:
        """Reads and validates a scene file; relative paths resolve against its folder."""
    @staticmethod
    def from_json(
        text: str, base_dir: Optional[StrPath] = None, label: str = "<json>"
    ) -> Scene:
        """Parses and validates scene JSON; relative paths resolve against `base_dir` (default '.')."""
    @staticmethod
    def from_dict(
        d: Mapping[str, Any], base_dir: Optional[StrPath] = None, label: str = "<dict>"
    ) -> Scene:
        """Validates a scene given as the dict its JSON would be (numpy values allowed)."""
    def to_dict(self) -> Dict[str, Any]:
        """The scene with every light explicit and every default filled in."""
    def to_json(self) -> str:
        """The same as JSON text."""
    @property
    def label(self) -> str: ...
    @property
    def light_count(self) -> int: ...
    @property
    def material_count(self) -> int: ...
    @property
    def max_exponent(self) -> float:
        """n_max of the precision rule."""
    @property
    def spectral(self) -> bool: ...

class GBuffer:
    """Per pixel: world position, normal, material ID, optional colours."""

    def __init__(
        self,
        position: FloatArray,
        normal: FloatArray,
        material: UIntArray,
        albedo: Optional[FloatArray] = None,
        gloss: Optional[FloatArray] = None,
    ) -> None:
        """From C-contiguous (H, W, 3) float32 and (H, W) uint32 arrays, each copied once."""
    @staticmethod
    def read_exr(path: StrPath, layer: Optional[str] = None) -> GBuffer:
        """vkshade's canonical channels, or with `layer` that Blender view layer's passes."""
    @staticmethod
    def for_scene(scene: Scene) -> GBuffer:
        """The G-buffer a scene names (an EXR file or a procedural preset)."""
    def check(self, scene: Scene) -> None:
        """Raises InputError where a render of it with `scene` would."""
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def shape(self) -> Tuple[int, int]:
        """(H, W)."""
    @property
    def position(self) -> FloatArray:
        """A copy."""
    @property
    def normal(self) -> FloatArray:
        """A copy."""
    @property
    def material(self) -> UIntArray:
        """A copy."""
    @property
    def albedo(self) -> Optional[FloatArray]:
        """A copy, or None."""
    @property
    def gloss(self) -> Optional[FloatArray]:
        """A copy, or None."""

class Context:
    """An open Vulkan device and its shading pipelines."""

    def __init__(
        self, device: Union[int, str, None] = None, validation: bool = False
    ) -> None:
        """`device`: an index from devices() or part of a name; validation also by VKSHADE_VALIDATION=1."""
    def render(
        self,
        scene: Scene,
        gbuffer: GBuffer,
        aovs: bool = False,
        culling: Culling = "auto",
    ) -> Tuple[Any, FrameStats]:
        """(image, stats): an (H, W, 4) float32 array, or with aovs=True a Frame dict."""
    def check_validation(self) -> None:
        """Raises ValidationError if the validation layer reported anything."""
    @property
    def device(self) -> DeviceInfo: ...
    @property
    def device_name(self) -> str: ...
    @property
    def validation_messages(self) -> int: ...
    @property
    def validation_log(self) -> List[str]: ...

def devices() -> List[DeviceInfo]:
    """Every Vulkan device; `default` marks the one Context() opens."""

def render_oracle(
    scene: Scene, gbuffer: GBuffer, aovs: bool = False
) -> Tuple[Any, FrameStats]:
    """The CPU reference in f64: (image, stats) as Context.render."""

def compare(
    test: Image,
    reference: Image,
    scene: Optional[Scene] = None,
    *,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    fail_percent: Optional[float] = None,
) -> CompareReport:
    """`test` against `reference` under the precision rule, n_max from `scene`."""

def write_exr(
    path: StrPath,
    image: Image,
    scene: Optional[Scene] = None,
    *,
    device: str = "unknown",
    half: bool = False,
    compression: Literal["zip", "zips", "piz", "rle", "none"] = "zip",
) -> Path:
    """Writes an EXR (RGBA, and the AOVs of a Frame dict) atomically."""

def write_png(
    path: StrPath,
    image: Image,
    exposure: float = 0.0,
    tonemap: Literal["aces", "reinhard", "clamp"] = "aces",
) -> Path:
    """Writes a tone-mapped 8-bit sRGB preview."""

def read_exr(path: StrPath) -> FloatArray:
    """The colour of an EXR file: (H, W, 4) float32, alpha 1 where it has none."""

def build_info() -> Dict[str, str]:
    """version, commit and glslang of this build."""

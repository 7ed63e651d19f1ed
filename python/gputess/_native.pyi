"""Type stubs of the native module (``gputess._native``, PyO3). Use the
``gputess`` package, which checks shapes and dtypes and calls these with
flat C-contiguous float64 arrays."""

from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

MAX_DEGREE: int
MAX_DIMENSION: int
MAX_PATCH_DEGREE: int
GPU_MAX_DEGREE: int

class DeviceError(RuntimeError):
    """The GPU adapter could not be opened, or the device failed."""

Flat = npt.NDArray[np.float64]
Counts = npt.NDArray[np.uint64]

class Engine:
    def __init__(self, backend: str = "auto", precision: Optional[str] = None) -> None: ...
    def info(self) -> Dict[str, Any]: ...
    def evaluate_flat(
        self,
        coords: Flat,
        dimension: int,
        curves: Optional[int] = None,
        points_per_curve: Optional[int] = None,
        counts: Optional[Counts] = None,
        weights: Optional[Flat] = None,
        samples: Optional[int] = None,
        params: Optional[Flat] = None,
        param_counts: Optional[Counts] = None,
        method: str = "de-casteljau",
        derivatives: bool = False,
        max_output_bytes: Optional[int] = None,
        specialise_from_work: Optional[int] = None,
    ) -> Tuple[np.ndarray, Optional[np.ndarray]]: ...
    def evaluate_flat_into(
        self,
        out: np.ndarray,
        derivatives_out: Optional[np.ndarray],
        coords: Flat,
        dimension: int,
        curves: Optional[int] = None,
        points_per_curve: Optional[int] = None,
        counts: Optional[Counts] = None,
        weights: Optional[Flat] = None,
        samples: Optional[int] = None,
        params: Optional[Flat] = None,
        param_counts: Optional[Counts] = None,
        method: str = "de-casteljau",
        specialise_from_work: Optional[int] = None,
        names: Tuple[str, str] = ("out", "derivatives_out"),
    ) -> None: ...
    def arclength(
        self,
        coords: Flat,
        dimension: int,
        curves: Optional[int] = None,
        points_per_curve: Optional[int] = None,
        counts: Optional[Counts] = None,
        weights: Optional[Flat] = None,
        accuracy: float = 1e-12,
    ) -> np.ndarray: ...
    def flatten(
        self,
        coords: Flat,
        dimension: int,
        curves: Optional[int] = None,
        points_per_curve: Optional[int] = None,
        counts: Optional[Counts] = None,
        weights: Optional[Flat] = None,
        tolerance: float = 1e-3,
        max_segments: Optional[int] = None,
    ) -> Tuple[np.ndarray, np.ndarray, npt.NDArray[np.uint64]]: ...
    def tessellate(
        self,
        coords: Flat,
        patches: int,
        degree_u: int,
        degree_v: int,
        weights: Optional[Flat] = None,
        grid: Optional[Tuple[int, int]] = None,
        tolerance: Optional[float] = None,
        max_output_bytes: Optional[int] = None,
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, npt.NDArray[np.uint32], Counts, Counts]: ...
    def implicit(
        self,
        expression: str,
        bounds: Tuple[float, float, float, float],
        resolution: int = 512,
        max_crossings: Optional[int] = None,
    ) -> Tuple[List[Tuple[Flat, bool]], int]: ...
    def render(
        self,
        scene_json: Optional[str] = None,
        scene_path: Optional[str] = None,
        width: int = 800,
        height: int = 600,
        png_path: Optional[str] = None,
    ) -> Optional[npt.NDArray[np.uint8]]: ...

def error_bounds(
    coords: Flat,
    dimension: int,
    curves: int,
    points_per_curve: int,
    params: Flat,
    weights: Optional[Flat] = None,
    kind: str = "f32",
) -> Tuple[Flat, Flat]: ...
def kernel_parameters(samples: int, f64: bool = False, max_output_bytes: Optional[int] = None) -> Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]: ...

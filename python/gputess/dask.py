"""Scale-out over Dask: the same evaluation, block by block, on workers.

``evaluate(array, samples=64)`` maps a Dask array of control points of
shape (curves, points, dimension), chunked along the curve axis, to a Dask
array of samples of shape (curves, samples, dimension) with
``map_blocks``. Each worker process opens one engine at its first block
and keeps it (:func:`gputess.default_engine`), so a device is opened once
per process, not once per task.

The result's dtype is fixed up front by ``precision``, so the graph does
not depend on which hardware a worker has: on a machine whose only
adapter is a software rasteriser ``backend="auto"`` runs the fast CPU
backend in f32, on a real GPU the kernels. Each block is evaluated exactly
as a single-process call on the same curves would be, so a cluster of
identical machines reproduces the single-process result bit for bit.
Errors name the curve by its index in the whole array.
"""

from __future__ import annotations

import re
from typing import Any, Optional

import numpy as np

from . import BACKENDS, _method, _sample_count, default_engine


def _block(
    points: np.ndarray,
    weights: Optional[np.ndarray] = None,
    *,
    samples: int,
    backend: str,
    precision: Optional[str],
    method: str,
    block_info: Optional[dict] = None,
) -> np.ndarray:
    engine = default_engine(backend, precision)
    try:
        return engine.evaluate(points, weights, samples=samples, method=method)
    except ValueError as e:
        # The engine numbers curves within the block; say where in the array.
        first = block_info[0]["array-location"][0][0] if block_info else 0
        message = re.sub(r"^curve (\d+)", lambda m: f"curve {int(m.group(1)) + first}", str(e), count=1)
        raise ValueError(message) from None


def _weighted_block(
    points: np.ndarray, weights: np.ndarray, block_info: Optional[dict] = None, **options: Any
) -> np.ndarray:
    return _block(points, weights[..., 0], block_info=block_info, **options)


def evaluate(
    array: Any,
    samples: int = 64,
    *,
    weights: Any = None,
    backend: str = "auto",
    precision: Optional[str] = None,
    method: str = "de-casteljau",
):
    """A Dask array of shape (curves, samples, dimension): every block of
    ``array`` (curves, points, dimension) evaluated on a worker by
    :meth:`gputess.Engine.evaluate`. ``weights`` (curves, points), a Dask
    or numpy array, are chunked like ``array``. Points and dimension are
    gathered into one chunk each (a curve is never split between
    workers); the curve axis keeps its chunks.

    ``precision``: ``"f32"`` or ``"f64"`` (on the GPU, f64 needs an adapter
    with SHADER_F64); ``None`` means f32, or f64 for ``backend="cpu-reference"`` (which computes in
    f64 only). It is fixed here, not by the workers, so the declared dtype
    is the computed one.
    """
    import dask.array as da

    n = _sample_count(samples)
    method = _method(method)
    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    if precision is None:
        precision = "f64" if backend == "cpu-reference" else "f32"
    if precision not in ("f32", "f64"):
        raise ValueError(f"precision {precision!r}: expected None, 'f32' or 'f64'")
    if backend == "cpu-reference" and precision == "f32":
        raise ValueError('precision "f32": the reference computes in f64; use backend="cpu" for f32')
    # The reference takes no precision of its own (f64 is all it computes).
    engine_precision = None if backend == "cpu-reference" else precision
    points = da.asarray(array)
    if points.ndim != 3:
        raise ValueError(f"array must have shape (curves, points, dimension); got shape {points.shape}")
    points = points.rechunk({1: -1, 2: -1})
    dtype = np.float64 if precision == "f64" else np.float32
    chunks = (points.chunks[0], (n,), (points.shape[2],))
    options = dict(
        samples=n, backend=backend, precision=engine_precision, method=method, dtype=dtype, chunks=chunks
    )
    if weights is None:
        return da.map_blocks(_block, points, **options)
    w = da.asarray(weights)
    if w.shape != points.shape[:2]:
        raise ValueError(
            f"weights must have shape (curves, points) = {points.shape[:2]}, one per control point; got {w.shape}"
        )
    w = w.rechunk((points.chunks[0], -1))
    # A trailing axis gives the weights the points' rank, so that Dask
    # pairs block k of one with block k of the other.
    return da.map_blocks(_weighted_block, points, w[..., np.newaxis], **options)

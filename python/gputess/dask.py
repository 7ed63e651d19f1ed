"""Scale-out over Dask: the same evaluation, block by block, on workers.

``evaluate(array, samples=64)`` maps a Dask array of control points of
shape (curves, points, dimension), chunked along the curve axis, to a Dask
array of samples of shape (curves, samples, dimension) with
``map_blocks``. Each worker process opens one engine at its first block
and keeps it (:func:`gputess.default_engine`), so a device is opened once
per process, not once per task.

The result's dtype is fixed up front by ``precision`` (f32 by default),
so the graph does not depend on which hardware a worker has: on a machine
whose only adapter is a software rasteriser ``backend="auto"`` runs the
fast CPU backend in f32, on a real GPU the kernels. Each block is
evaluated exactly as a single-process call on the same curves would be,
so a cluster of identical machines reproduces the single-process result
bit for bit.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from . import default_engine, _method, _sample_count


def _block(
    points: np.ndarray,
    weights: Optional[np.ndarray] = None,
    *,
    samples: int,
    backend: str,
    precision: Optional[str],
    method: str,
) -> np.ndarray:
    engine = default_engine(backend, precision)
    return engine.evaluate(points, weights, samples=samples, method=method)


def evaluate(
    array: Any,
    samples: int = 64,
    *,
    weights: Any = None,
    backend: str = "auto",
    precision: Optional[str] = "f32",
    method: str = "de-casteljau",
):
    """A Dask array of shape (curves, samples, dimension): every block of
    ``array`` (curves, points, dimension) evaluated on a worker by
    :meth:`gputess.Engine.evaluate`. ``weights`` (curves, points), a Dask
    or numpy array, are chunked like ``array``. Points and dimension are
    gathered into one chunk each (a curve is never split between
    workers); the curve axis keeps its chunks.

    ``precision``: "f32" (default) or "f64" (CPU backends only); ``None``
    lets each worker's engine choose, in which case the declared dtype is
    f32 and a CPU worker's f64 blocks would disagree with it, so prefer an
    explicit precision.
    """
    import dask.array as da

    n = _sample_count(samples)
    method = _method(method)
    points = da.asarray(array)
    if points.ndim != 3:
        raise ValueError(f"array must have shape (curves, points, dimension); got shape {points.shape}")
    points = points.rechunk({1: -1, 2: -1})
    if backend == "cpu-reference":
        # The reference computes in f64 only.
        precision = None if precision in (None, "f64") else precision
    dtype = np.float64 if precision == "f64" or backend == "cpu-reference" else np.float32
    chunks = (points.chunks[0], (n,), (points.shape[2],))
    options = dict(samples=n, backend=backend, precision=precision, method=method, dtype=dtype, chunks=chunks)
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


def _weighted_block(points: np.ndarray, weights: np.ndarray, **options: Any) -> np.ndarray:
    return _block(points, weights[..., 0], **options)

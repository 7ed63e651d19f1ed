"""gputess: batched Bézier evaluation and tessellation, numpy in and out.

The engine evaluates ``C(t) = sum_i P_i B_i,n(t)`` (and rational curves
``sum w_i P_i B_i / sum w_i B_i``) for many curves at once, on the GPU
(wgpu compute shaders, f32) or on every CPU core (f64 by default), and
tessellates tensor-product patches ``S(u, v) = sum P_ij B_i,n(u) B_j,m(v)``.

>>> import numpy as np, gputess
>>> cubics = np.array([[[0, 0], [1, 2], [3, 3], [4, 0]]], dtype=float)
>>> engine = gputess.Engine(backend="cpu")
>>> engine.evaluate(cubics, samples=3)[0]
array([[0.   , 0.   ],
       [2.   , 1.875],
       [4.   , 0.   ]])

An ``Engine`` is opened once and reused; it is safe to share between
threads, and the GIL is released while it works. Bad input raises
``ValueError`` with a message that names the offending curve or patch; a
device failure raises ``gputess.DeviceError``.
"""

from __future__ import annotations

import os
import stat
import threading
from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import (
    GPU_MAX_DEGREE,
    MAX_DEGREE,
    MAX_DIMENSION,
    MAX_PATCH_DEGREE,
    DeviceError,
)

__all__ = [
    "Engine",
    "DeviceError",
    "Ragged",
    "Mesh",
    "Polylines",
    "Contour",
    "evaluate",
    "tessellate",
    "arclength",
    "flatten",
    "implicit",
    "render",
    "error_bounds",
    "kernel_parameters",
    "default_engine",
    "MAX_DEGREE",
    "MAX_DIMENSION",
    "MAX_PATCH_DEGREE",
    "GPU_MAX_DEGREE",
]

__version__ = "0.1.0"

BACKENDS = ("auto", "gpu", "cpu", "cpu-reference")
METHODS = ("de-casteljau", "bernstein", "compensated-de-casteljau")
DEFAULT_SAMPLES = 64


class Ragged(NamedTuple):
    """The samples of a ragged batch: curve ``k``'s samples are
    ``positions[offsets[k]:offsets[k + 1]]`` (and the same rows of
    ``derivatives``, when they were asked for)."""

    positions: np.ndarray
    offsets: np.ndarray
    derivatives: Optional[np.ndarray] = None


class Mesh(NamedTuple):
    """A triangle mesh of patches: per-vertex ``positions`` (V, 3), unit
    ``normals`` (V, 3) and the patch's own ``uvs`` (V, 2); ``indices``
    (T, 3) counter-clockwise seen from the normal's side; patch ``p`` owns
    vertices ``vertex_offsets[p]:vertex_offsets[p + 1]`` and triangles
    ``triangle_offsets[p]:triangle_offsets[p + 1]``."""

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    indices: np.ndarray
    vertex_offsets: np.ndarray
    triangle_offsets: np.ndarray


class Polylines(NamedTuple):
    """Flattened curves: curve ``k``'s vertices are
    ``vertices[offsets[k]:offsets[k + 1]]``, at curve parameters
    ``params[offsets[k]:offsets[k + 1]]``."""

    vertices: np.ndarray
    params: np.ndarray
    offsets: np.ndarray


class Contour(NamedTuple):
    """One piece of an implicit curve: ``points`` (k, 2) in order; when
    ``closed`` the last point joins the first."""

    points: np.ndarray
    closed: bool


# --------------------------------------------------------------------------
# Input checking: ranks, shapes and dtypes, converted where that is exact.


def _float_array(value: Any, name: str, expected: str) -> np.ndarray:
    """``value`` as a C-contiguous float64 array (no copy when it already
    is one). Integers and narrower floats convert exactly; booleans,
    complex numbers, strings and objects are refused."""
    if isinstance(value, (str, bytes, dict, set)) or value is None:
        raise ValueError(f"{name} must be an array of numbers of {expected}; got {type(value).__name__}")
    if isinstance(value, np.ma.MaskedArray):
        if np.ma.is_masked(value):
            raise ValueError(f"{name} has masked entries; fill them (array.filled(...)) or drop those curves")
        value = value.data
    try:
        array = np.asarray(value)
    except (ValueError, TypeError) as e:
        raise ValueError(f"{name} must be an array of numbers of {expected}: {e}") from None
    kind = array.dtype.kind
    if kind == "b" or kind not in "iuf" or not np.can_cast(array.dtype, np.float64, "safe"):
        what = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes", "O": "Python objects"}
        raise ValueError(
            f"{name} must be an array of real numbers of {expected}; got dtype {array.dtype}"
            + (f" ({what[kind]})" if kind in what else "")
        )
    # Aligned too: the native module reads float64s in place.
    converted = np.require(array, dtype=np.float64, requirements=["C_CONTIGUOUS", "ALIGNED"])
    if kind in "iu" and array.dtype.itemsize >= 8:
        _check_exact_integers(array, converted, name)
    return converted


def _check_exact_integers(integers: np.ndarray, floats: np.ndarray, name: str) -> None:
    """Refuses 64-bit integers that float64 does not hold exactly (past
    2^53, those with more than 53 significant bits), naming the first:
    numpy's cast rounds them without a word."""
    limit = 2.0**63 if integers.dtype.kind == "i" else 2.0**64
    # A float at the limit came from a value just below it that rounded up,
    # and has no integer of this dtype to compare with.
    in_range = floats.reshape(integers.shape) < limit
    back = np.where(in_range, floats.reshape(integers.shape), 0.0).astype(integers.dtype)
    inexact = ~in_range | (back != integers)
    if inexact.any():
        index = tuple(int(i) for i in np.argwhere(inexact)[0])
        raise ValueError(
            f"{name}: entry {list(index)} is {int(integers[index])}, an integer that float64 "
            "cannot hold exactly (more than 53 significant bits); pass floats if rounding it is intended"
        )


def _check_rank(array: np.ndarray, rank: int, name: str, expected: str) -> None:
    if array.ndim != rank:
        raise ValueError(f"{name} must have shape {expected}; got shape {array.shape}")


def _check_dimension(dimension: int, name: str, expected: str) -> None:
    if not 1 <= dimension <= MAX_DIMENSION:
        raise ValueError(
            f"{name} must have shape {expected} with dimension 1 to {MAX_DIMENSION}; got dimension {dimension}"
        )


def _sample_count(samples: Any) -> int:
    if isinstance(samples, (bool, np.bool_)) or not isinstance(samples, (int, np.integer)):
        raise ValueError(f"samples must be an integer from 1 to {2**32 - 1}; got {samples!r}")
    if not 1 <= int(samples) <= 2**32 - 1:
        raise ValueError(f"samples must be from 1 to {2**32 - 1}; got {int(samples)}")
    return int(samples)


class _Curves(NamedTuple):
    """A batch flattened for the native module."""

    coords: np.ndarray
    dimension: int
    layout: Dict[str, Any]
    weights: Optional[np.ndarray]
    ragged: bool


_POINTS_SHAPE = "(curves, points, dimension)"
_RAGGED_SHAPE = "(points, dimension)"


def _curves(points: Any, weights: Any) -> _Curves:
    """A uniform batch from an array of shape (curves, points, dimension)
    (any array-like that is not a list or tuple), or a ragged one from a
    list or tuple of (points, dimension) arrays."""
    if isinstance(points, (list, tuple)):
        return _ragged_curves(points, weights)
    array = _float_array(points, "points", f"shape {_POINTS_SHAPE}")
    _check_rank(array, 3, "points", _POINTS_SHAPE)
    curves, per_curve, dimension = array.shape
    _check_dimension(dimension, "points", _POINTS_SHAPE)
    w = None
    if weights is not None:
        w = _float_array(weights, "weights", f"shape (curves, points) = ({curves}, {per_curve})")
        if w.shape != (curves, per_curve):
            raise ValueError(
                f"weights must have shape (curves, points) = ({curves}, {per_curve}), "
                f"one per control point; got shape {w.shape}"
            )
        w = w.reshape(-1)
    layout = {"curves": curves, "points_per_curve": per_curve}
    return _Curves(array.reshape(-1), dimension, layout, w, False)


def _ragged_curves(points: Sequence[Any], weights: Any) -> _Curves:
    arrays: List[np.ndarray] = []
    dimension = None
    for k, item in enumerate(points):
        a = _float_array(item, f"curve {k}", f"shape {_RAGGED_SHAPE}")
        _check_rank(a, 2, f"curve {k}", _RAGGED_SHAPE)
        if dimension is None:
            dimension = a.shape[1]
            _check_dimension(dimension, f"curve {k}", _RAGGED_SHAPE)
        elif a.shape[1] != dimension:
            raise ValueError(
                f"curve {k}: dimension {a.shape[1]} differs from curve 0's {dimension}; "
                "the curves of one ragged batch share their dimension"
            )
        arrays.append(a)
    counts = np.array([a.shape[0] for a in arrays], dtype=np.uint64)
    coords = np.concatenate([a.reshape(-1) for a in arrays]) if arrays else np.zeros(0)
    w = None
    if weights is not None:
        if not isinstance(weights, (list, tuple)) or len(weights) != len(arrays):
            raise ValueError(
                f"weights of a ragged batch must be a list of {len(arrays)} one-dimensional arrays, "
                "one weight per control point of each curve"
            )
        ws = []
        for k, (item, a) in enumerate(zip(weights, arrays)):
            wk = _float_array(item, f"weights of curve {k}", f"shape ({a.shape[0]},)")
            if wk.shape != (a.shape[0],):
                raise ValueError(
                    f"weights of curve {k} must have shape ({a.shape[0]},), one per control point; "
                    f"got shape {wk.shape}"
                )
            ws.append(wk)
        w = np.concatenate(ws) if ws else np.zeros(0)
    return _Curves(coords, dimension or 1, {"counts": counts}, w, True)


def _sampling(curves: _Curves, samples: Any, params: Any) -> Tuple[Dict[str, Any], np.ndarray]:
    """The native sampling arguments and the sample count of each curve."""
    count = len(curves.layout["counts"]) if curves.ragged else curves.layout["curves"]
    if params is None:
        n = _sample_count(DEFAULT_SAMPLES if samples is None else samples)
        return {"samples": n}, np.full(count, n, dtype=np.int64)
    if samples is not None:
        raise ValueError("give samples or params, not both")
    if curves.ragged and isinstance(params, (list, tuple)) and not all(np.ndim(p) == 0 for p in params):
        if len(params) != count:
            raise ValueError(f"params must be one array or a list of {count} arrays, one per curve; got {len(params)}")
        lists = [_float_array(p, f"params of curve {k}", "shape (samples,)") for k, p in enumerate(params)]
        for k, p in enumerate(lists):
            _check_rank(p, 1, f"params of curve {k}", "(samples,)")
        flat = np.concatenate(lists) if lists else np.zeros(0)
        lengths = np.array([len(p) for p in lists], dtype=np.uint64)
        return {"params": flat, "param_counts": lengths}, lengths.astype(np.int64)
    p = _float_array(params, "params", "shape (samples,) or (curves, samples)")
    if p.ndim == 1:
        return {"params": p}, np.full(count, len(p), dtype=np.int64)
    if p.ndim == 2 and not curves.ragged:
        if p.shape[0] != count:
            raise ValueError(f"params of shape (curves, samples) need {count} rows; got shape {p.shape}")
        lengths = np.full(count, p.shape[1], dtype=np.uint64)
        return {"params": p.reshape(-1), "param_counts": lengths}, lengths.astype(np.int64)
    raise ValueError(
        "params must have shape (samples,) (the same for every curve), (curves, samples) for a uniform "
        f"batch, or be a list of one-dimensional arrays for a ragged one; got shape {p.shape}"
    )


def _integer(value: Any, name: str, low: int, high: int) -> int:
    """An integer argument in [low, high] (numpy integers included;
    booleans, floats and strings refused)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer from {low} to {high}; got {value!r}")
    if not low <= int(value) <= high:
        raise ValueError(f"{name} must be from {low} to {high}; got {int(value)}")
    return int(value)


def _optional_integer(value: Any, name: str, low: int, high: int) -> Optional[int]:
    return None if value is None else _integer(value, name, low, high)


def _real(value: Any, name: str) -> float:
    """A real-number argument (its range is the engine's to check)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number; got {value!r}")
    return float(value)


def _flag(value: Any, name: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False; got {value!r}")
    return bool(value)


U32_MAX = 2**32 - 1
U64_MAX = 2**64 - 1


def _method(method: str) -> str:
    if not isinstance(method, str) or method.replace("_", "-") not in METHODS:
        raise ValueError(f"method {method!r}: expected one of {', '.join(METHODS)}")
    return method.replace("_", "-")


def _patches(patches: Any, weights: Any) -> Tuple[np.ndarray, int, int, int, Optional[np.ndarray]]:
    """Patches of shape (patches, n + 1, m + 1, 3), ``P[p, i, j]`` with
    ``i`` along ``u``, flattened with ``u`` running fastest for the native
    module."""
    shape = "(patches, degree_u + 1, degree_v + 1, 3)"
    array = _float_array(patches, "patches", f"shape {shape}")
    if array.ndim == 3:
        array = array[np.newaxis]
    _check_rank(array, 4, "patches", shape)
    count, rows, columns, dimension = array.shape
    if dimension != 3:
        raise ValueError(f"patches must have shape {shape} (3D control points); got shape {array.shape}")
    if rows == 0 or columns == 0:
        raise ValueError(f"patches need at least one control point along u and v; got shape {array.shape}")
    flat = np.ascontiguousarray(array.transpose(0, 2, 1, 3)).reshape(-1)
    w = None
    if weights is not None:
        w = _float_array(weights, "weights", f"shape (patches, {rows}, {columns})")
        given = w.shape
        if w.ndim == 2:
            w = w[np.newaxis]
        if w.shape != (count, rows, columns):
            raise ValueError(
                f"weights must have shape (patches, degree_u + 1, degree_v + 1) = ({count}, {rows}, {columns}); "
                f"got shape {given}"
            )
        w = np.ascontiguousarray(w.transpose(0, 2, 1)).reshape(-1)
    return flat, count, rows - 1, columns - 1, w


def _offsets(counts: np.ndarray) -> np.ndarray:
    out = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=out[1:])
    return out


# --------------------------------------------------------------------------
# The engine.


class Engine:
    """An engine opened once and reused for many calls.

    ``backend``: ``"auto"`` (the GPU on a hardware adapter, else every CPU
    core; :meth:`info` says which and why), ``"gpu"`` (the f32 WGSL
    kernels on whatever adapter wgpu finds, software ones included; the
    f64 kernels with ``precision="f64"`` where the adapter has
    SHADER_F64),
    ``"cpu"`` (the fast multi-threaded CPU backend, f64 unless
    ``precision="f32"``) or ``"cpu-reference"`` (the plain f64 reference,
    one thread). ``precision``: ``None`` (the backend's own: f32 on the
    GPU, f64 on the CPU), ``"f32"`` or ``"f64"``. ``max_pipelines``: how
    many compute pipelines the GPU engine keeps (``None``: 128); past
    that the least recently used is dropped and rebuilt when needed again
    (a specialised curve shape builds one, about 2.5-5 MB on lavapipe).

    Tessellation, arc length, flattening and implicit curves run on the
    GPU when the engine has one (f32 results), else on the f64 reference
    (f64 results, whatever ``precision`` says); rendering always needs a
    GPU adapter (Mesa's lavapipe will do).

    >>> engine = Engine(backend="cpu", precision="f32")
    >>> engine.info()["backend"]
    'cpu'
    """

    def __init__(
        self, backend: str = "auto", precision: Optional[str] = None, max_pipelines: Optional[int] = None
    ) -> None:
        if not isinstance(backend, str) or backend not in BACKENDS:
            raise ValueError(f"backend {backend!r}: expected one of {', '.join(BACKENDS)}")
        if precision is not None and (not isinstance(precision, str) or precision not in ("f32", "f64")):
            raise ValueError(f"precision {precision!r}: expected None, 'f32' or 'f64'")
        cap = _optional_integer(max_pipelines, "max_pipelines", 1, U32_MAX)
        self._native = _native.Engine(backend, precision, cap)
        # The dtype of every result, fixed when the engine opens.
        self._dtype = np.dtype(np.float32 if self._native.info()["precision"] == "f32" else np.float64)

    def info(self) -> Dict[str, Any]:
        """``backend`` (never ``"auto"``), ``precision``, ``reason`` (one
        sentence: why this backend), ``adapter`` (name, backend,
        device_type, driver of the GPU, or ``None`` when none is open) and
        ``pipelines_built`` (the compute pipelines the GPU engine has built
        so far, one per kernel and curve shape it specialised to, counted
        again when one dropped from its cache of at most ``max_pipelines``
        is rebuilt) and ``pipelines_kept`` (those the cache holds now);
        both ``None`` without a GPU."""
        info = self._native.info()
        if info["reason"].startswith("--backend"):
            # The engine words it for the command line.
            info["reason"] = f"backend={info['backend']!r} was asked for"
        return info

    def __repr__(self) -> str:
        info = self.info()
        adapter = f", adapter={info['adapter']['name']!r}" if info["adapter"] else ""
        return f"gputess.Engine(backend={info['backend']!r}, precision={info['precision']!r}{adapter})"

    def evaluate(
        self,
        points: Any,
        weights: Any = None,
        *,
        samples: Optional[int] = None,
        params: Any = None,
        method: str = "de-casteljau",
        derivatives: bool = False,
        max_output_bytes: Optional[int] = None,
        out: Any = None,
        specialise_from_work: Optional[int] = None,
    ) -> Union[np.ndarray, Tuple[np.ndarray, np.ndarray], Ragged]:
        """Evaluates every curve at its parameters.

        ``points``: an array of shape (curves, points, dimension) for a
        uniform batch (dimension 1 to 4, up to ``MAX_DEGREE + 1`` points),
        or a list of (points, dimension) arrays for a ragged one.
        ``weights``: (curves, points) (a list of 1-D arrays when ragged),
        all positive, for rational curves. Sampling: ``samples`` uniform
        parameters ``t_j = j / (samples - 1)`` (64 by default), or
        ``params`` in [0, 1]: one 1-D array for every curve, (curves, k)
        for one row per curve, or a list of 1-D arrays when ragged.

        Returns, for a uniform batch, an array of shape (curves, samples,
        dimension), or ``(positions, derivatives)`` when ``derivatives``;
        for a ragged one, a :class:`Ragged`. The dtype is the engine's
        precision. The arrays are the buffers the engine wrote into,
        handed over without a copy (their ``base`` is the small object
        that owns that memory, so ``flags.owndata`` is False); each is
        writeable and shares memory with no other array.

        ``out``: arrays to write the result into instead of new ones. An
        array reused from call to call spares the host the fresh pages of
        a new result, the fastest way to evaluate many batches. It must
        have the result's shape (``(total samples, dimension)`` for a
        ragged batch) and the engine's dtype, and be C-contiguous and
        writeable; with ``derivatives``, give a pair ``(positions,
        derivatives)`` of such arrays. They are what the call returns
        (wrapped in a :class:`Ragged` for a ragged batch), and
        ``max_output_bytes`` does not apply to them. While a call writes
        into an array, no other call may take it as ``out``, nor as an
        input that the engine reads in place (float64, C-contiguous): both
        are refused. An input that must first be converted (another dtype
        or layout) is copied as it stands, so do not pass one that another
        call is writing into.

        ``specialise_from_work``: on the GPU, the work from which a batch
        (or its part in one degree tier) whose curves share one shape runs
        a pipeline specialised to that shape, built at first use and kept
        by the engine; the work is ``curves x samples x (degree + 1)^2``
        for de Casteljau (see the README's "Kernels specialised to one
        curve shape"). ``None`` is the engine's default (2^28); ``0``
        specialises every such batch, worth it for an engine that
        evaluates batches of one shape again and again. The CPU backends
        ignore it.

        >>> engine = Engine(backend="cpu")
        >>> buffer = np.empty((1, 3, 1))
        >>> engine.evaluate(np.array([[[0.0], [2.0]]]), samples=3, out=buffer) is buffer
        True
        >>> buffer.ravel().tolist()
        [0.0, 1.0, 2.0]
        """
        curves = _curves(points, weights)
        sampling, counts = _sampling(curves, samples, params)
        work = _optional_integer(specialise_from_work, "specialise_from_work", 0, U64_MAX)
        if out is not None:
            return self._evaluate_into(curves, sampling, counts, method, _flag(derivatives, "derivatives"), out, work)
        positions, slopes = self._native.evaluate_flat(
            curves.coords,
            curves.dimension,
            weights=curves.weights,
            method=_method(method),
            derivatives=_flag(derivatives, "derivatives"),
            max_output_bytes=_optional_integer(max_output_bytes, "max_output_bytes", 0, U64_MAX),
            specialise_from_work=work,
            **curves.layout,
            **sampling,
        )
        d = curves.dimension
        if curves.ragged:
            return Ragged(positions.reshape(-1, d), _offsets(counts), None if slopes is None else slopes.reshape(-1, d))
        shape = (curves.layout["curves"], int(counts[0]) if len(counts) else _samples_of(sampling), d)
        positions = positions.reshape(shape)
        if derivatives:
            return positions, slopes.reshape(shape)
        return positions

    def _evaluate_into(
        self,
        curves: _Curves,
        sampling: Dict[str, Any],
        counts: np.ndarray,
        method: str,
        derivatives: bool,
        out: Any,
        specialise_from_work: Optional[int],
    ) -> Union[np.ndarray, Tuple[np.ndarray, np.ndarray], Ragged]:
        """:meth:`evaluate` into ``out``, checked here so that the native
        call gets flat views of exactly these arrays."""
        d = curves.dimension
        if curves.ragged:
            shape = (int(counts.sum()), d)
        else:
            shape = (curves.layout["curves"], int(counts[0]) if len(counts) else _samples_of(sampling), d)
        if derivatives:
            if not isinstance(out, (tuple, list)) or len(out) != 2:
                raise ValueError("with derivatives=True, out must be a pair (positions, derivatives) of arrays")
            named = [("out[0]", out[0]), ("out[1]", out[1])]
        else:
            named = [("out", out)]
        dtype = self._dtype
        for name, array in named:
            if not isinstance(array, np.ndarray):
                raise ValueError(f"{name} must be a numpy array; got {type(array).__name__}")
            if array.dtype != dtype:
                raise ValueError(f"{name} has dtype {array.dtype}; this engine writes {dtype}")
            if array.shape != shape:
                raise ValueError(f"{name} has shape {array.shape}; the result has shape {shape}")
            if not array.flags.c_contiguous:
                raise ValueError(f"{name} must be C-contiguous")
            if not array.flags.aligned:
                raise ValueError(f"{name} must be aligned to its dtype")
            if not array.flags.writeable:
                raise ValueError(f"{name} must be writeable")
        arrays = [array for _, array in named]
        if derivatives and np.shares_memory(arrays[0], arrays[1]):
            raise ValueError("out[0] and out[1] share memory")
        self._native.evaluate_flat_into(
            arrays[0].reshape(-1),
            arrays[1].reshape(-1) if derivatives else None,
            curves.coords,
            curves.dimension,
            weights=curves.weights,
            method=_method(method),
            specialise_from_work=specialise_from_work,
            names=(named[0][0], named[-1][0]),
            **curves.layout,
            **sampling,
        )
        if curves.ragged:
            return Ragged(arrays[0], _offsets(counts), arrays[1] if derivatives else None)
        return (arrays[0], arrays[1]) if derivatives else arrays[0]

    def tessellate(
        self,
        patches: Any,
        weights: Any = None,
        *,
        grid: Union[int, Tuple[int, int], None] = None,
        tolerance: Optional[float] = None,
        max_output_bytes: Optional[int] = None,
    ) -> Mesh:
        """Tessellates tensor-product Bézier patches.

        ``patches``: shape (patches, n + 1, m + 1, 3) with ``P[p, i, j]``
        the point of ``B_i,n(u) B_j,m(v)`` (one patch may drop the first
        axis); ``weights`` (patches, n + 1, m + 1) for rational patches.
        Either ``grid`` (``k`` or ``(ku, kv)`` segments per patch; 16 when
        neither is given) or ``tolerance`` (the largest distance from mesh
        to surface; the segment counts follow from bounds on the second
        derivatives, per patch, watertight between neighbours).
        """
        flat, count, degree_u, degree_v, w = _patches(patches, weights)
        if grid is not None and tolerance is not None:
            raise ValueError("give grid or tolerance, not both")
        native_grid = None
        if tolerance is None:
            native_grid = _grid(16 if grid is None else grid)
        positions, normals, uvs, indices, vertex_counts, index_counts = self._native.tessellate(
            flat,
            count,
            degree_u,
            degree_v,
            weights=w,
            grid=native_grid,
            tolerance=None if tolerance is None else _real(tolerance, "tolerance"),
            max_output_bytes=_optional_integer(max_output_bytes, "max_output_bytes", 0, U64_MAX),
        )
        return Mesh(
            positions.reshape(-1, 3),
            normals.reshape(-1, 3),
            uvs.reshape(-1, 2),
            indices.reshape(-1, 3),
            _offsets(vertex_counts),
            _offsets(index_counts // 3),
        )

    def arclength(self, points: Any, weights: Any = None, *, accuracy: float = 1e-12) -> np.ndarray:
        """The arc length ``s(1) = integral_0^1 |C'(t)| dt`` of every curve
        (same ``points``/``weights`` forms as :meth:`evaluate`), to a
        relative ``accuracy`` (by default ``1e-12``, as the CLI's) on the
        CPU reference; the GPU computes it in f32 by fixed-order
        Gauss-Legendre pieces."""
        curves = _curves(points, weights)
        return self._native.arclength(
            curves.coords,
            curves.dimension,
            weights=curves.weights,
            accuracy=_real(accuracy, "accuracy"),
            **curves.layout,
        )

    def flatten(
        self, points: Any, weights: Any = None, *, tolerance: float = 1e-3, max_segments: Optional[int] = None
    ) -> Polylines:
        """Polylines within ``tolerance`` of every curve (the distance from
        each chord to the curve piece it replaces), with as few segments as
        the curvature bound allows."""
        curves = _curves(points, weights)
        vertices, params, counts = self._native.flatten(
            curves.coords,
            curves.dimension,
            weights=curves.weights,
            tolerance=_real(tolerance, "tolerance"),
            max_segments=_optional_integer(max_segments, "max_segments", 0, U64_MAX),
            **curves.layout,
        )
        return Polylines(vertices.reshape(-1, curves.dimension), params, _offsets(counts))

    def implicit(
        self,
        expression: str,
        bounds: Tuple[float, float, float, float],
        *,
        resolution: int = 512,
        max_crossings: Optional[int] = None,
    ) -> List[Contour]:
        """The curve ``f(x, y) = 0`` for an expression such as
        ``"x^2 + y^2 - 1"`` over ``bounds = (xmin, ymin, xmax, ymax)``,
        traced cell by cell (chain coding) on a grid with ``resolution``
        cells along the longer side; crossings refined to f64 on the CPU,
        f32 on the GPU."""
        if not isinstance(expression, str):
            raise ValueError(f"expression must be a string such as 'x^2 + y^2 - 1'; got {type(expression).__name__}")
        if isinstance(bounds, (str, bytes)) or np.ndim(bounds) != 1 or len(bounds) != 4:
            raise ValueError(f"bounds must be four numbers (xmin, ymin, xmax, ymax); got {bounds!r}")
        box = tuple(_real(b, "bounds") for b in bounds)
        lines, _skipped = self._native.implicit(
            expression,
            box,
            _integer(resolution, "resolution", 1, U32_MAX),
            _optional_integer(max_crossings, "max_crossings", 0, U64_MAX),
        )
        return [Contour(points.reshape(-1, 2), closed) for points, closed in lines]

    def render(
        self,
        scene: Union[str, os.PathLike, None] = None,
        *,
        width: int = 800,
        height: int = 600,
        path: Union[str, os.PathLike, None] = None,
    ) -> Optional[np.ndarray]:
        """Renders a scene on the GPU: ``scene`` is the path of a JSON
        scene or of Bézier patches (BPT, or JSON with only ``patches``,
        drawn like the teapot), JSON scene text (starting with ``{``), or
        ``None`` for the default (the Utah teapot with its control net).
        Returns an (height, width, 4) uint8 RGBA array, rows top to
        bottom; with ``path`` (``*.png``, or a device such as
        ``/dev/null``), writes a PNG there instead and returns ``None``.
        Errors in a file name it (``OSError``)."""
        text, file = None, None
        if isinstance(scene, str) and scene.lstrip().startswith("{"):
            text = scene
        elif scene is not None:
            file = os.fsdecode(scene)
            # A file named "-", not standard input (as for the CLI).
            if file == "-":
                file = os.path.join(".", "-")
        width = _integer(width, "width", 1, U32_MAX)
        height = _integer(height, "height", 1, U32_MAX)
        png = None if path is None else os.fsdecode(path)
        if png is not None and not _is_png_output(png):
            raise ValueError(f"path {png!r}: images are written as PNG (*.png)")
        pixels = self._native.render(text, file, width, height, png)
        return None if pixels is None else pixels.reshape(height, width, 4)


def _is_png_output(path: str) -> bool:
    """A ``*.png`` name, or an existing device (not a file or folder)."""
    if os.path.splitext(path)[1].lower() == ".png":
        return True
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _samples_of(sampling: Dict[str, Any]) -> int:
    if "samples" in sampling:
        return sampling["samples"]
    return len(sampling["params"])


def _grid(grid: Any) -> Tuple[int, int]:
    if isinstance(grid, (tuple, list)) and len(grid) == 2:
        return (_integer(grid[0], "grid", 1, U32_MAX), _integer(grid[1], "grid", 1, U32_MAX))
    if isinstance(grid, (tuple, list)):
        raise ValueError(f"grid must be a segment count k or a pair (ku, kv); got {grid!r}")
    k = _integer(grid, "grid (a segment count k or a pair (ku, kv))", 1, U32_MAX)
    return (k, k)


# --------------------------------------------------------------------------
# Module-level functions on shared engines.

_engines: Dict[Tuple[str, Optional[str]], Engine] = {}
_engines_lock = threading.Lock()


def default_engine(backend: str = "auto", precision: Optional[str] = None) -> Engine:
    """The engine for ``(backend, precision)`` opened at its first use and
    shared by every later call in this process (and thread)."""
    key = (backend, precision)
    with _engines_lock:
        engine = _engines.get(key)
        if engine is None:
            engine = Engine(backend, precision)
            _engines[key] = engine
        return engine


def evaluate(points: Any, weights: Any = None, *, backend: str = "auto", precision: Optional[str] = None, **kwargs: Any):
    """:meth:`Engine.evaluate` on :func:`default_engine` ``(backend,
    precision)``."""
    return default_engine(backend, precision).evaluate(points, weights, **kwargs)


def tessellate(patches: Any, weights: Any = None, *, backend: str = "auto", **kwargs: Any) -> Mesh:
    """:meth:`Engine.tessellate` on :func:`default_engine` ``(backend)``."""
    return default_engine(backend).tessellate(patches, weights, **kwargs)


def arclength(points: Any, weights: Any = None, *, backend: str = "auto", **kwargs: Any) -> np.ndarray:
    """:meth:`Engine.arclength` on :func:`default_engine` ``(backend)``."""
    return default_engine(backend).arclength(points, weights, **kwargs)


def flatten(points: Any, weights: Any = None, *, backend: str = "auto", **kwargs: Any) -> Polylines:
    """:meth:`Engine.flatten` on :func:`default_engine` ``(backend)``."""
    return default_engine(backend).flatten(points, weights, **kwargs)


def implicit(expression: str, bounds: Tuple[float, float, float, float], *, backend: str = "auto", **kwargs: Any):
    """:meth:`Engine.implicit` on :func:`default_engine` ``(backend)``."""
    return default_engine(backend).implicit(expression, bounds, **kwargs)


def render(scene: Union[str, os.PathLike, None] = None, *, backend: str = "auto", **kwargs: Any):
    """:meth:`Engine.render` on :func:`default_engine` ``(backend)``."""
    return default_engine(backend).render(scene, **kwargs)


def error_bounds(points: Any, params: Any, weights: Any = None, *, kind: str = "f32") -> Tuple[np.ndarray, np.ndarray]:
    """Componentwise bounds on ``|computed - exact|`` for a uniform batch
    evaluated at ``params`` (shared by every curve), as derived in the
    engine's accuracy notes: ``kind="f32"`` for the GPU kernels and the
    CPU backend in f32 (de Casteljau ``gamma_{3n} sum |P_i| B_i(t)`` plus
    the terms of scaling, rational division and flushing), ``"f64"`` for
    the CPU backend in f64, ``"compensated"`` for the compensated method.
    Returns ``(positions, derivatives)``, each shaped like the output."""
    curves = _curves(points, weights)
    if curves.ragged:
        raise ValueError("error_bounds takes a uniform batch of shape (curves, points, dimension)")
    p = _float_array(params, "params", "shape (samples,)")
    _check_rank(p, 1, "params", "(samples,)")
    pos, der = _native.error_bounds(
        curves.coords,
        curves.dimension,
        curves.layout["curves"],
        curves.layout["points_per_curve"],
        p,
        weights=curves.weights,
        kind=kind,
    )
    shape = (curves.layout["curves"], len(p), curves.dimension)
    return pos.reshape(shape), der.reshape(shape)


def kernel_parameters(samples: int, precision: str = "f32", *, max_output_bytes: Optional[int] = None) -> np.ndarray:
    """The parameters at which the GPU kernels of ``precision`` evaluate
    ``samples`` uniform samples: for ``"f32"``, ``j * fl32(1 / (samples -
    1))`` rounded to f32 (a float32 array); for ``"f64"`` (the kernels of
    ``Engine("gpu", precision="f64")``), ``j * fl64(1 / (samples - 1))``
    rounded to f64 (a float64 array); the last one exactly 1 in both. The
    fast CPU backend evaluates de Casteljau and Bernstein at ``j /
    (samples - 1)`` itself (its basis tables are computed in f64; explicit
    ``params`` likewise as given), and the compensated method at ``j /
    (samples - 1)`` (or ``params``) rounded to the output precision; the
    f64 reference at ``j / (samples - 1)``. Pass explicit ``params`` to
    compare backends at one set of parameters. An array over
    ``max_output_bytes`` (by default the cap of ``evaluate``, half the
    memory the process can get) raises ``ValueError`` before anything is
    allocated.

    >>> kernel_parameters(4).tolist() == [0.0, float(np.float32(1 / 3)), float(2 * np.float32(1 / 3)), 1.0]
    True
    >>> kernel_parameters(4, "f64").tolist() == [0.0, 1 / 3, 2 * (1 / 3), 1.0]
    True"""
    if not isinstance(precision, str) or precision not in ("f32", "f64"):
        raise ValueError(f"precision {precision!r}: expected 'f32' or 'f64'")
    return _native.kernel_parameters(
        _sample_count(samples),
        precision == "f64",
        _optional_integer(max_output_bytes, "max_output_bytes", 0, U64_MAX),
    )

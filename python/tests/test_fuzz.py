"""Fuzz-style: seeded random, mostly malformed input to every entry point
that takes arrays. Each call either returns output of the documented shape
and dtype, finite where the input was valid, or raises ValueError (or
MemoryError); nothing else escapes, and the interpreter survives."""

import numpy as np
import pytest

import gputess

DTYPES = [np.float64, np.float32, np.float16, np.int64, np.uint8, bool, complex, object]


def random_array(rng, rank=None):
    rank = int(rng.integers(0, 5)) if rank is None else rank
    shape = tuple(int(rng.integers(0, 6)) for _ in range(rank))
    values = rng.normal(size=shape) * 10.0 ** rng.integers(-3, 4)
    if values.size and rng.random() < 0.3:
        values.flat[int(rng.integers(values.size))] = rng.choice([np.nan, np.inf, -np.inf, 1e300])
    dtype = DTYPES[int(rng.integers(len(DTYPES)))] if rng.random() < 0.3 else np.float64
    with np.errstate(all="ignore"):
        return values.astype(dtype)


def random_weights(rng, points):
    if rng.random() < 0.5 or np.ndim(points) < 2:
        return None
    shape = np.shape(points)[:2]
    if rng.random() < 0.3:
        shape = tuple(max(0, s + int(rng.integers(-1, 2))) for s in shape)
    w = rng.uniform(0.25, 4.0, size=shape)
    if w.size and rng.random() < 0.3:
        w.flat[int(rng.integers(w.size))] = rng.choice([0.0, -1.0, np.nan, np.inf])
    return w


def random_sampling(rng):
    k = rng.integers(0, 4)
    if k == 0:
        return {}
    if k == 1:
        return {"samples": int(rng.choice([0, 1, 2, 7, -3]))}
    params = rng.uniform(-0.2, 1.2, size=int(rng.integers(0, 5)))
    return {"params": params}


def check_output(out, points, sampling, engine):
    """A returned result has the documented shape and dtype."""
    dtype = np.float32 if engine.info()["precision"] == "f32" else np.float64
    curves, _, dimension = points.shape
    samples = sampling.get("samples", len(sampling["params"]) if "params" in sampling else 64)
    assert isinstance(out, np.ndarray) and out.dtype == dtype
    assert out.shape == (curves, samples, dimension)
    assert np.isfinite(out).all()


@pytest.mark.parametrize("which", ["cpu", "cpu32", "reference", "gpu"])
def test_random_input_to_evaluate(request, which):
    engine = request.getfixturevalue(which)
    rng = np.random.default_rng({"cpu": 1, "cpu32": 2, "reference": 3, "gpu": 4}[which])
    returned = refused = 0
    for case in range(300):
        points = random_array(rng, rank=3 if rng.random() < 0.7 else None)
        weights = random_weights(rng, points)
        sampling = random_sampling(rng)
        try:
            out = engine.evaluate(points, weights, **sampling)
        except (ValueError, MemoryError):
            refused += 1
            continue
        check_output(out, np.asarray(points), sampling, engine)
        returned += 1
    # Both outcomes occur, so the generator reaches past the first checks.
    assert returned > 20 and refused > 20, (returned, refused)


def test_random_ragged_input(cpu):
    rng = np.random.default_rng(5)
    for case in range(300):
        curves = [random_array(rng, rank=2 if rng.random() < 0.8 else None) for _ in range(int(rng.integers(0, 4)))]
        sampling = random_sampling(rng)
        try:
            out = cpu.evaluate(curves, **sampling)
        except (ValueError, MemoryError):
            continue
        assert isinstance(out, gputess.Ragged)
        assert out.offsets[0] == 0 and out.offsets[-1] == len(out.positions)
        assert np.isfinite(out.positions).all()


def random_out(rng, shape, dtype):
    """Mostly an array that fits `shape` and `dtype`, else one that is off
    in dtype, shape, layout, alignment or writeability, or not an array."""
    k = int(rng.integers(0, 8))
    if k == 0:
        return np.zeros(shape, DTYPES[int(rng.integers(len(DTYPES)))])
    if k == 1:
        return np.zeros(tuple(max(0, s + int(rng.integers(-1, 2))) for s in shape), dtype)
    if k == 2:
        return np.zeros(shape[::-1], dtype).T
    if k == 3:
        out = np.zeros(shape, dtype)
        out.flags.writeable = False
        return out
    if k == 4:
        count = int(np.prod(shape))
        size = np.dtype(dtype).itemsize
        return np.frombuffer(bytearray(count * size + 1), dtype, count, offset=1).reshape(shape)
    if k == 5:
        return [3.0, "out", [0.0], [[0.0] * 2]][int(rng.integers(4))]
    return np.full(shape, np.nan, dtype)


@pytest.mark.parametrize("which", ["cpu", "cpu32", "reference", "gpu"])
def test_random_out_arrays(request, which):
    """Random `out=` arrays (and `specialise_from_work` values) for valid
    and malformed curves: a call either writes exactly what a new result
    holds into the array it returns, or raises ValueError and leaves a
    writeable array as it was."""
    engine = request.getfixturevalue(which)
    rng = np.random.default_rng({"cpu": 11, "cpu32": 12, "reference": 13, "gpu": 14}[which])
    dtype = np.float32 if engine.info()["precision"] == "f32" else np.float64
    written = refused = 0
    for case in range(200):
        points = random_array(rng, rank=3) if rng.random() < 0.3 else rng.uniform(-5, 5, (int(rng.integers(1, 5)), int(rng.integers(1, 6)), int(rng.integers(1, 5))))
        sampling = random_sampling(rng) if rng.random() < 0.3 else {"samples": int(rng.integers(1, 9))}
        samples = max(0, sampling.get("samples", len(sampling["params"]) if "params" in sampling else 64))
        shape = (np.shape(points)[0] if np.ndim(points) == 3 else 1, samples, np.shape(points)[-1] if np.ndim(points) == 3 else 1)
        out = random_out(rng, shape, dtype)
        work = [None, None, 0, 0, 1 << 40, -1, 1.5][int(rng.integers(7))]
        before = out.copy() if isinstance(out, np.ndarray) else None
        try:
            result = engine.evaluate(points, out=out, specialise_from_work=work, **sampling)
        except (ValueError, MemoryError):
            refused += 1
            if before is not None and out.flags.writeable:
                np.testing.assert_array_equal(out, before)
            continue
        assert result is out
        np.testing.assert_array_equal(out, engine.evaluate(points, **sampling))
        written += 1
    assert written > 20 and refused > 20, (written, refused)


@pytest.mark.parametrize("which", ["cpu", "gpu"])
def test_random_patches(request, which):
    engine = request.getfixturevalue(which)
    rng = np.random.default_rng(6 if which == "cpu" else 7)
    for case in range(150):
        patches = random_array(rng, rank=4 if rng.random() < 0.7 else None)
        if np.ndim(patches) == 4 and patches.dtype.kind == "f" and rng.random() < 0.6:
            patches = patches[..., :3]
        kwargs = {"grid": int(rng.integers(0, 4))} if rng.random() < 0.7 else {"tolerance": float(rng.choice([0.1, 0.0, -1.0, np.nan]))}
        try:
            mesh = engine.tessellate(patches, **kwargs)
        except (ValueError, MemoryError):
            continue
        assert mesh.positions.shape[1] == 3 and mesh.indices.shape[1] == 3
        assert len(mesh.indices) == 0 or mesh.indices.max() < len(mesh.positions)
        assert np.isfinite(mesh.positions).all()

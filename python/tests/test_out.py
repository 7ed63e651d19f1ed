"""``evaluate(..., out=...)``: results written into the caller's arrays
are the bits of a new result on every backend, the arrays returned are the
ones given, and arrays that cannot take the result are refused by name
before anything is written."""

import numpy as np
import pytest

import gputess

from conftest import random_curves, random_params

BACKENDS = ["gpu", "cpu", "cpu32", "reference"]


@pytest.fixture(params=BACKENDS)
def engine(request):
    return request.getfixturevalue(request.param)


def test_results_written_into_given_arrays_equal_new_ones(engine):
    rng = np.random.default_rng(7)
    for degree, dimension, rational in [(3, 2, False), (7, 3, True), (12, 1, False), (0, 4, True)]:
        points, weights = random_curves(rng, 30, degree, dimension, rational)
        fresh = engine.evaluate(points, weights, samples=19)
        buffer = np.full_like(fresh, np.nan)
        result = engine.evaluate(points, weights, samples=19, out=buffer)
        assert result is buffer
        np.testing.assert_array_equal(buffer, fresh)
        # Reused: a second batch into the same memory.
        params = random_params(rng, 19)
        other, other_weights = random_curves(rng, 30, degree, dimension, rational)
        again = engine.evaluate(other, other_weights, params=params, out=buffer)
        assert again is buffer
        np.testing.assert_array_equal(buffer, engine.evaluate(other, other_weights, params=params))
        positions, slopes = engine.evaluate(points, weights, samples=19, derivatives=True)
        pair = (np.full_like(positions, np.nan), np.full_like(slopes, np.nan))
        got = engine.evaluate(points, weights, samples=19, derivatives=True, out=pair)
        assert got[0] is pair[0] and got[1] is pair[1]
        np.testing.assert_array_equal(pair[0], positions)
        np.testing.assert_array_equal(pair[1], slopes)


def test_ragged_results_written_into_given_arrays(engine):
    rng = np.random.default_rng(11)
    curves = [random_curves(rng, 1, degree, 2, False)[0][0] for degree in (1, 4, 0, 9)]
    params = [random_params(rng, count) for count in (2, 7, 3, 33)]
    fresh = engine.evaluate(curves, params=params, derivatives=True)
    pair = (np.empty_like(fresh.positions), np.empty_like(fresh.derivatives))
    got = engine.evaluate(curves, params=params, derivatives=True, out=pair)
    assert got.positions is pair[0] and got.derivatives is pair[1]
    np.testing.assert_array_equal(got.offsets, fresh.offsets)
    np.testing.assert_array_equal(pair[0], fresh.positions)
    np.testing.assert_array_equal(pair[1], fresh.derivatives)


def test_arrays_that_cannot_take_the_result_are_refused_by_name(engine):
    points = np.array([[[0.0, 0.0], [1.0, 2.0], [4.0, 0.0]]] * 3)
    dtype = engine.evaluate(points, samples=5).dtype
    other = np.float64 if dtype == np.float32 else np.float32
    read_only = np.zeros((3, 5, 2), dtype)
    read_only.flags.writeable = False
    cases = [
        (np.zeros((3, 5, 2), other), "out has dtype"),
        (np.zeros((3, 4, 2), dtype), r"out has shape \(3, 4, 2\); the result has shape \(3, 5, 2\)"),
        (np.zeros((3, 5, 4), dtype)[:, :, :2], "out must be C-contiguous"),
        (unaligned(dtype, (3, 5, 2)), "out must be aligned"),
        (read_only, "out must be writeable"),
        ([[0.0] * 2] * 15, "out must be a numpy array; got list"),
    ]
    for out, message in cases:
        sentinel = out.copy() if isinstance(out, np.ndarray) else None
        with pytest.raises(ValueError, match=message):
            engine.evaluate(points, samples=5, out=out)
        if sentinel is not None:
            np.testing.assert_array_equal(out, sentinel)
    shared = np.zeros((3, 5, 2), dtype)
    with pytest.raises(ValueError, match="share memory"):
        engine.evaluate(points, samples=5, derivatives=True, out=(shared, shared))
    # Where only the native borrow sees the clash (out[k] holds the input,
    # which f64 engines read in place), the array is named as given.
    if dtype == np.float64:
        for k in (0, 1):
            pair = [np.zeros((3, 5, 2)), np.zeros((3, 5, 2))]
            source = pair[k].reshape(-1)[: points.size].reshape(points.shape)
            source[...] = points
            with pytest.raises(ValueError, match=rf"out\[{k}\] is in use"):
                engine.evaluate(source, samples=5, derivatives=True, out=tuple(pair))
    with pytest.raises(ValueError, match="a pair"):
        engine.evaluate(points, samples=5, derivatives=True, out=shared)
    # Bad curves are refused as without `out`, naming the curve.
    bad = points.copy()
    bad[2, 1, 0] = np.inf
    with pytest.raises(ValueError, match="curve 2"):
        engine.evaluate(bad, samples=5, out=np.zeros((3, 5, 2), dtype))


def test_the_native_call_refuses_overlapping_and_short_arrays(cpu):
    coords = np.arange(12.0)
    out = np.zeros(2 * 2 * 5)
    in_use = "is in use: it shares memory with another argument of this call"
    with pytest.raises(ValueError, match=f"derivatives_out {in_use}"):
        cpu._native.evaluate_flat_into(out, out, coords, 2, curves=2, points_per_curve=3, samples=5)
    with pytest.raises(ValueError, match=f"out {in_use}"):
        cpu._native.evaluate_flat_into(coords, None, coords, 2, curves=2, points_per_curve=3, samples=2)
    read_only = np.zeros(20)
    read_only.flags.writeable = False
    with pytest.raises(ValueError, match="out must be writeable"):
        cpu._native.evaluate_flat_into(read_only, None, coords, 2, curves=2, points_per_curve=3, samples=5)
    with pytest.raises(ValueError, match="out must be C-contiguous and aligned"):
        cpu._native.evaluate_flat_into(unaligned(np.float64, (20,)), None, coords, 2, curves=2, points_per_curve=3, samples=5)
    with pytest.raises(ValueError, match="holds 7 values; this batch has 20 output scalars"):
        cpu._native.evaluate_flat_into(np.zeros(7), None, coords, 2, curves=2, points_per_curve=3, samples=5)


def unaligned(dtype, shape):
    """A C-contiguous array of `shape` one byte off its dtype's alignment."""
    dtype = np.dtype(dtype)
    count = int(np.prod(shape))
    return np.frombuffer(bytearray(count * dtype.itemsize + 1), dtype=dtype, offset=1, count=count).reshape(shape)


def test_arrays_in_use_by_another_call_are_value_errors(cpu):
    """An array that a call still running writes into (its ``out=``) is
    refused as another call's input with ValueError, not rust-numpy's
    TypeError: one thread writes a large result into ``out`` while another
    keeps reading a few rows of it as control points."""
    import threading
    import time

    rng = np.random.default_rng(11)
    # Degree 32: tens of milliseconds of work with the GIL released.
    points, _ = random_curves(rng, 100_000, 32, 2, False)
    samples = 32
    # Zeros: rows the reader gets before the writer starts are valid curves.
    out = np.zeros((len(points), samples, 2))
    reading, done = threading.Event(), threading.Event()
    refusals, others = [], []

    def reader():
        while not done.is_set():
            try:
                cpu.evaluate(out[:4], samples=3)
            except ValueError as e:
                refusals.append(str(e))
            except Exception as e:  # noqa: BLE001 - anything else fails the test below
                others.append(repr(e))
            reading.set()
            # Gaps between reads, so that the writer can take out first.
            time.sleep(0.002)

    for _ in range(10):
        reading.clear()
        done.clear()
        thread = threading.Thread(target=reader)
        thread.start()
        reading.wait()
        try:
            cpu.evaluate(points, samples=samples, out=out)
        except ValueError as e:
            # The reader held rows of out first: the same refusal, the
            # other way round.
            assert "out is in use" in str(e), e
        finally:
            done.set()
            thread.join()
        if refusals:
            break
    assert not others, others[:3]
    assert refusals, "the reader never overlapped the writing call"
    assert all("an array argument is in use: another call still running writes into it" in r for r in refusals)


def test_max_pipelines_caps_what_a_gpu_engine_keeps(gpu):
    """An engine opened with ``max_pipelines=2`` keeps two pipelines: four
    specialised shapes build four, the cache holds two, a dropped shape is
    built again with the same bits; bad caps are refused by name."""
    capped = gputess.Engine("gpu", max_pipelines=2)
    rng = np.random.default_rng(21)
    batches = [random_curves(rng, 5, degree, 2, False)[0] for degree in (1, 2, 4, 6)]
    expected = [gpu.evaluate(b, samples=9, specialise_from_work=0) for b in batches]
    for k, b in enumerate(batches):
        np.testing.assert_array_equal(capped.evaluate(b, samples=9, specialise_from_work=0), expected[k])
        info = capped.info()
        assert (info["pipelines_built"], info["pipelines_kept"]) == (k + 1, min(k + 1, 2))
    np.testing.assert_array_equal(capped.evaluate(batches[0], samples=9, specialise_from_work=0), expected[0])
    assert (capped.info()["pipelines_built"], capped.info()["pipelines_kept"]) == (5, 2)
    assert gputess.Engine("cpu", max_pipelines=1).info()["pipelines_kept"] is None
    for bad in (0, -1, 1.5, "3", True, 2**40):
        with pytest.raises(ValueError, match="max_pipelines"):
            gputess.Engine("cpu", max_pipelines=bad)


def test_specialise_from_work_zero_specialises_small_batches(gpu, cpu):
    """The default threshold leaves a small batch on the generic kernels;
    ``specialise_from_work=0`` builds one pipeline for its one shape, once,
    with the generic kernels' bits on a software adapter (and within the
    same bounds elsewhere)."""
    rng = np.random.default_rng(5)
    points, weights = random_curves(rng, 6, 6, 3, True)
    params = random_params(rng, 9)
    built = lambda: gpu.info()["pipelines_built"]
    generic = gpu.evaluate(points, weights, params=params)
    before = built()
    np.testing.assert_array_equal(gpu.evaluate(points, weights, params=params), generic)
    assert built() == before
    specialised = gpu.evaluate(points, weights, params=params, specialise_from_work=0)
    assert built() == before + 1
    gpu.evaluate(points, weights, params=params, specialise_from_work=0, out=np.empty_like(generic))
    assert built() == before + 1
    if gpu.info()["adapter"]["device_type"] == "Cpu":
        np.testing.assert_array_equal(specialised, generic)
    assert cpu.info()["pipelines_built"] is None
    np.testing.assert_array_equal(
        cpu.evaluate(points, weights, params=params, specialise_from_work=0), cpu.evaluate(points, weights, params=params)
    )
    for bad in (-1, 2**64, 1.5, "0"):
        with pytest.raises(ValueError, match="specialise_from_work"):
            gpu.evaluate(points, weights, params=params, specialise_from_work=bad)

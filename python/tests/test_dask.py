"""Scale-out over Dask: blocks evaluated on workers equal the direct,
single-process evaluation bit for bit."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

da = pytest.importorskip("dask.array")
pytest.importorskip("distributed")

import gputess  # noqa: E402
import gputess.dask  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "dask_scale_out.py"


def load_example():
    spec = importlib.util.spec_from_file_location("dask_scale_out", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_example_on_two_workers_equals_the_direct_result(tmp_path):
    report = load_example().run(curves=120_000, chunk=20_000, samples=16, workers=2, out_dir=tmp_path)
    assert report["equal"] and report["shards"] == 6
    assert sorted(p.name for p in tmp_path.glob("*.npy")) == sorted(f"{k}.npy" for k in range(6))


@pytest.mark.parametrize("backend, precision", [("cpu", "f32"), ("cpu", "f64"), ("cpu-reference", None)])
def test_weighted_blocks_equal_the_direct_result(backend, precision):
    rng = np.random.default_rng(60)
    points = rng.uniform(-1, 1, size=(1000, 5, 3))
    weights = rng.uniform(0.5, 2, size=(1000, 5))
    lazy = gputess.dask.evaluate(
        da.from_array(points, chunks=(130, 5, 3)), samples=9, weights=weights, backend=backend, precision=precision
    )
    got = lazy.compute(scheduler="threads")
    direct = gputess.Engine(backend, precision).evaluate(points, weights, samples=9)
    assert got.dtype == direct.dtype == lazy.dtype
    assert np.array_equal(got, direct)


def test_bad_input_is_refused_before_the_graph_runs():
    with pytest.raises(ValueError, match=r"shape \(curves, points, dimension\)"):
        gputess.dask.evaluate(da.zeros((10, 4)), samples=4)
    with pytest.raises(ValueError, match="weights must have shape"):
        gputess.dask.evaluate(da.zeros((10, 4, 2)), samples=4, weights=np.ones((10, 3)))
    with pytest.raises(ValueError, match="samples"):
        gputess.dask.evaluate(da.zeros((10, 4, 2)), samples=0)


def test_the_reference_backend_and_default_precision():
    points = np.random.default_rng(61).uniform(-1, 1, size=(300, 4, 2))
    lazy = gputess.dask.evaluate(da.from_array(points, chunks=(70, 4, 2)), samples=5, backend="cpu-reference")
    got = lazy.compute(scheduler="threads")
    assert lazy.dtype == got.dtype == np.float64
    assert np.array_equal(got, gputess.Engine("cpu-reference").evaluate(points, samples=5))
    default = gputess.dask.evaluate(da.from_array(points, chunks=(70, 4, 2)), samples=5, backend="cpu")
    assert default.dtype == default.compute(scheduler="threads").dtype == np.float32
    with pytest.raises(ValueError, match="reference computes in f64"):
        gputess.dask.evaluate(da.zeros((10, 4, 2)), backend="cpu-reference", precision="f32")


@pytest.mark.parametrize("weighted", [False, True])
def test_errors_name_the_curve_in_the_whole_array(weighted):
    points = np.random.default_rng(62).uniform(-1, 1, size=(1000, 4, 2))
    points[567, 0, 0] = np.nan
    weights = np.ones((1000, 4)) if weighted else None
    lazy = gputess.dask.evaluate(da.from_array(points, chunks=(100, 4, 2)), samples=4, weights=weights, backend="cpu")
    with pytest.raises(ValueError, match="^curve 567: point 0 coordinate 0 is not finite"):
        lazy.compute(scheduler="threads")

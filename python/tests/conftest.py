"""Shared fixtures: one GPU engine per test session (a software adapter
slows down when two are open at once), and seeded random curves whose
coordinates, weights and parameters are exact in f32, so that the GPU and
the f64 reference see the same inputs and a difference is evaluation
error only."""

import os

import numpy as np
import pytest

import gputess

REQUIRE_GPU = os.environ.get("GPUTESS_REQUIRE_GPU") == "1"


@pytest.fixture(scope="session")
def gpu():
    try:
        return gputess.Engine("gpu")
    except gputess.DeviceError as e:
        if REQUIRE_GPU:
            raise
        pytest.skip(f"no GPU adapter ({e}); GPUTESS_REQUIRE_GPU=1 makes this a failure")


@pytest.fixture(scope="session")
def reference():
    return gputess.Engine("cpu-reference")


@pytest.fixture(scope="session")
def cpu():
    return gputess.Engine("cpu")


@pytest.fixture(scope="session")
def cpu32():
    return gputess.Engine("cpu", precision="f32")


def f32_exact(values):
    """``values`` rounded to f32 and widened back: exact in both."""
    return np.asarray(values, dtype=np.float32).astype(np.float64)


def random_curves(rng, curves, degree, dimension, rational, scale=10.0):
    """Control points in [-scale, scale] and, for rational curves, weights
    in [1/4, 4], all exact in f32."""
    points = f32_exact(rng.uniform(-scale, scale, size=(curves, degree + 1, dimension)))
    weights = f32_exact(2.0 ** rng.uniform(-2, 2, size=(curves, degree + 1))) if rational else None
    return points, weights


def random_params(rng, count):
    """``count`` parameters in [0, 1], exact in f32, with both ends."""
    return np.sort(np.concatenate([[0.0, 1.0], f32_exact(rng.uniform(0, 1, size=count - 2))]))


def cases(seed, groups=24, curves=40, max_degree=20):
    """Seeded (points, weights) groups over degrees 0..max_degree,
    dimensions 1..4, rational or not."""
    rng = np.random.default_rng(seed)
    for _ in range(groups):
        degree = int(rng.integers(0, max_degree + 1))
        dimension = int(rng.integers(1, 5))
        rational = bool(rng.integers(0, 2))
        yield random_curves(rng, curves, degree, dimension, rational)

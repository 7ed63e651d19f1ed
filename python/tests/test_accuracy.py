"""GPU kernels and the CPU backends against the f64 reference from
Python, within the bounds derived in the engine's accuracy notes (the same
functions the Rust tests assert), on seeded random curves of every degree
up to 20, dimension 1 to 4, rational or not."""

import numpy as np
import pytest

import gputess
from conftest import cases, f32_exact, random_params


def worst_ratio(got, expected, bound, what):
    """Fails on the first component whose error exceeds its bound; returns
    the largest error / bound."""
    err = np.abs(got.astype(np.float64) - expected)
    over = err > bound
    if over.any():
        k = np.argwhere(over)[0]
        raise AssertionError(
            f"{what}: component {tuple(k)}: {got[tuple(k)]!r} vs {expected[tuple(k)]!r}, "
            f"error {err[tuple(k)]:.3e} > bound {bound[tuple(k)]:.3e}"
        )
    positive = bound > 0
    return float((err[positive] / bound[positive]).max()) if positive.any() else 0.0


@pytest.mark.parametrize("method", ["de-casteljau", "bernstein"])
def test_gpu_within_the_f32_bounds(gpu, reference, method):
    worst = [0.0, 0.0]
    rng = np.random.default_rng(7)
    for points, weights in cases(seed=11):
        params = random_params(rng, 33)
        got, slopes = gpu.evaluate(points, weights, params=params, method=method, derivatives=True)
        assert got.dtype == np.float32 and got.shape == (points.shape[0], 33, points.shape[2])
        exact, exact_slopes = reference.evaluate(points, weights, params=params, derivatives=True)
        bound, bound_slopes = gputess.error_bounds(points, params, weights, kind="f32")
        what = f"{method} degree {points.shape[1] - 1} dim {points.shape[2]} rational {weights is not None}"
        worst[0] = max(worst[0], worst_ratio(got, exact, bound, what + " positions"))
        worst[1] = max(worst[1], worst_ratio(slopes, exact_slopes, bound_slopes, what + " derivatives"))
    print(f"{method}: worst error / bound: positions {worst[0]:.3f}, derivatives {worst[1]:.3f}")


def test_gpu_uniform_samples_at_the_kernel_parameters(gpu, reference):
    rng = np.random.default_rng(3)
    for points, weights in cases(seed=12, groups=8):
        got = gpu.evaluate(points, weights, samples=17)
        t = gputess.kernel_parameters(17).astype(np.float64)
        exact = reference.evaluate(points, weights, params=t)
        bound, _ = gputess.error_bounds(points, t, weights, kind="f32")
        worst_ratio(got, exact, bound, "uniform samples")


def test_gpu_f64_kernels_within_the_f64_bounds(gpu, reference):
    """Engine("gpu", precision="f64") runs the f64 kernels where the
    adapter has SHADER_F64 (lavapipe does), and says why not elsewhere."""
    try:
        gpu64 = gputess.Engine("gpu", precision="f64")
    except ValueError as e:
        assert 'SHADER_F64' in str(e) and 'Engine(backend="cpu") computes in f64' in str(e)
        return
    assert gpu64.info()["precision"] == "f64"
    rng = np.random.default_rng(8)
    f32_missed = False
    for points, weights in cases(seed=14):
        params = random_params(rng, 33)
        got, slopes = gpu64.evaluate(points, weights, params=params, derivatives=True)
        assert got.dtype == np.float64
        exact, exact_slopes = reference.evaluate(points, weights, params=params, derivatives=True)
        # The kernels' f64 bound plus the reference's own: twice the bound.
        bound, bound_slopes = gputess.error_bounds(points, params, weights, kind="f64")
        what = f"gpu f64 degree {points.shape[1] - 1} rational {weights is not None}"
        worst_ratio(got, exact, 2 * bound, what + " positions")
        worst_ratio(slopes, exact_slopes, 2 * bound_slopes, what + " derivatives")
        f32_got = gpu.evaluate(points, weights, params=params)
        f32_missed = f32_missed or bool(np.any(np.abs(f32_got - exact) > 2 * bound))
    # f32 accuracy does not pass: the check tells the precisions apart.
    assert f32_missed, "the f32 kernels met the f64 bound everywhere"


def test_gpu_f64_uniform_samples_at_the_f64_kernel_parameters(reference):
    """The f64 kernels sample at ``kernel_parameters(n, "f64")``: the
    reference there is within the f64 bound, and the f32 parameters are
    not the same points (they differ by up to 2^-23 t; 21 samples, whose
    step 1/20 no binary float holds exactly)."""
    try:
        gpu64 = gputess.Engine("gpu", precision="f64")
    except ValueError as e:
        assert "SHADER_F64" in str(e)
        return
    t = gputess.kernel_parameters(21, "f64")
    assert t.dtype == np.float64 and t[0] == 0.0 and t[-1] == 1.0
    assert np.any(t != gputess.kernel_parameters(21).astype(np.float64))
    for points, weights in cases(seed=15, groups=8):
        got = gpu64.evaluate(points, weights, samples=21)
        exact = reference.evaluate(points, weights, params=t)
        bound, _ = gputess.error_bounds(points, t, weights, kind="f64")
        worst_ratio(got, exact, 2 * bound, "f64 uniform samples")


def test_kernel_parameters_name_their_precision():
    with pytest.raises(ValueError, match="precision 'f16'"):
        gputess.kernel_parameters(4, "f16")


def test_cpu_backend_in_f32_and_f64(cpu32, cpu, reference):
    rng = np.random.default_rng(5)
    for points, weights in cases(seed=13, max_degree=40):
        params = random_params(rng, 21)
        exact, exact_slopes = reference.evaluate(points, weights, params=params, derivatives=True)
        got, slopes = cpu32.evaluate(points, weights, params=params, derivatives=True)
        assert got.dtype == np.float32
        bound, bound_slopes = gputess.error_bounds(points, params, weights, kind="f32")
        worst_ratio(got, exact, bound, "cpu f32 positions")
        worst_ratio(slopes, exact_slopes, bound_slopes, "cpu f32 derivatives")
        got, slopes = cpu.evaluate(points, weights, params=params, derivatives=True)
        assert got.dtype == np.float64
        # The reference rounds at most as often as the fast f64 path, so
        # the difference of two such errors is within twice the bound.
        bound, bound_slopes = gputess.error_bounds(points, params, weights, kind="f64")
        worst_ratio(got, exact, 2 * bound, "cpu f64 positions")
        worst_ratio(slopes, exact_slopes, 2 * bound_slopes, "cpu f64 derivatives")


def ill_conditioned(degree, root=0.75):
    """``(t - root)^degree`` in Bernstein form: the blossom at (0, ..., 0,
    1, ..., 1) gives ``P_i = (-root)^(n - i) (1 - root)^i``, exact in f32
    for root = 3/4. Near the root the value is tiny next to sum |P_i|
    B_i(t), so plain f32 loses every digit there."""
    i = np.arange(degree + 1)
    return ((-root) ** (degree - i) * (1 - root) ** i).reshape(1, -1, 1)


@pytest.mark.parametrize("degree", [3, 6, 10, 16])
def test_compensated_is_orders_of_magnitude_better_near_a_root(gpu, cpu32, reference, degree):
    points = ill_conditioned(degree)
    params = f32_exact(np.linspace(0.70, 0.80, 201))
    exact = reference.evaluate(points, params=params)
    plain = gpu.evaluate(points, params=params)
    for engine in (gpu, cpu32):
        got = engine.evaluate(points, params=params, method="compensated-de-casteljau")
        bound, _ = gputess.error_bounds(points, params, kind="compensated")
        worst_ratio(got, exact, bound, f"compensated degree {degree}")
        compensated_error = np.abs(got - exact).max()
        plain_error = np.abs(plain - exact).max()
        assert compensated_error * 100 < plain_error, (compensated_error, plain_error)

"""Agreement with NURBS-Python (geomdl), an independent implementation:
Bézier curves (polynomial and rational) and tensor-product patches,
written as B-splines on the knot vector of n + 1 zeros and n + 1 ones.

Bounds, both sides in f64 (u = 2^-53, gamma_k = k u / (1 - k u)):
- the reference's de Casteljau: gamma_{3n} sum |P_i| B_i(t);
- geomdl's Cox-de Boor basis (The NURBS Book, A2.2): each of n levels
  forms right + left (1 up to one rounding), a quotient, a product and a
  sum, at most 4 roundings of a non-negative quantity, so each B_i comes
  out within gamma_{4n} relative; the sum of the n + 1 products P_i B_i
  adds gamma_{n+2}: in all gamma_{5n+2} sum |P_i| B_i(t).
- rational curves: both sides evaluate the homogeneous curve (one more
  rounding for w_i P_i) and divide: (e_N + |R| e_W) / W + u |R| per side,
  with e_N, e_W the bounds above for (w_i P_i) and w_i.
- surfaces: the two directions compose (NUMERICS: gamma_{3n} + gamma_{3m}
  + u for the reference; geomdl's A3.5 sums in u then in v, gamma_{5n+2}
  + gamma_{5m+2} + u), times max |P_ij|.
"""

import numpy as np
import pytest

geomdl = pytest.importorskip("geomdl")
from geomdl import BSpline, NURBS  # noqa: E402

import gputess  # noqa: E402
from conftest import f32_exact, random_curves, random_params  # noqa: E402

U = 2.0**-53


def gamma(k):
    return k * U / (1 - k * U)


def bernstein(n, t):
    """B_i,n(t) for every t (rows) and i (columns), in f64."""
    from math import comb

    t = np.asarray(t)[:, None]
    i = np.arange(n + 1)[None, :]
    return np.array([comb(n, k) for k in range(n + 1)])[None, :] * t**i * (1 - t) ** (n - i)


def geomdl_curve(points, weights):
    n = len(points) - 1
    curve = NURBS.Curve() if weights is not None else BSpline.Curve()
    curve.degree = n
    curve.ctrlpts = points.tolist()
    if weights is not None:
        curve.weights = weights.tolist()
    curve.knotvector = [0.0] * (n + 1) + [1.0] * (n + 1)
    return curve


def agreement_bound(points, weights, params):
    """The sum of both sides' bounds (module docs) for one curve."""
    degree = len(points) - 1
    basis = bernstein(degree, params)
    if weights is None:
        return (gamma(3 * degree) + gamma(5 * degree + 2)) * (basis @ np.abs(points))
    big_w = basis @ weights
    homogeneous = points * weights[:, None]
    r = np.abs(basis @ homogeneous / big_w[:, None])
    e_n = (gamma(3 * degree + 1) + gamma(5 * degree + 3)) * (basis @ np.abs(homogeneous))
    e_w = (gamma(3 * degree) + gamma(5 * degree + 2)) * big_w
    return (e_n + r * e_w[:, None]) / big_w[:, None] + 2 * U * r


@pytest.mark.parametrize("rational", [False, True])
def test_curves_agree_with_geomdl(reference, rational):
    rng = np.random.default_rng(21 if rational else 20)
    worst = 0.0
    for degree in range(1, 13):
        for dimension in (2, 3):
            points, weights = random_curves(rng, 6, degree, dimension, rational)
            params = random_params(rng, 25)
            ours = reference.evaluate(points, weights, params=params)
            for k in range(len(points)):
                w = None if weights is None else weights[k]
                theirs = np.array(geomdl_curve(points[k], w).evaluate_list(params.tolist()))
                bound = agreement_bound(points[k], w, params)
                err = np.abs(ours[k] - theirs)
                assert (err <= bound).all(), (
                    f"degree {degree} dim {dimension} curve {k}: {err.max():.3e} > {bound.max():.3e}"
                )
                worst = max(worst, float((err / np.maximum(bound, 1e-300)).max()))
    print(f"worst error / bound against geomdl: {worst:.3f}")


def test_quarter_circle_from_both(reference):
    """The rational quadratic with weights (1, 1/sqrt 2, 1) is a quarter
    of the unit circle. Both implementations agree within their bounds,
    and ours stays on the circle within its own bound plus what rounding
    the weight 1/sqrt 2 to f64 moves the conic (under u) and the radius
    computation's own rounding (2u)."""
    points = np.array([[[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]])
    weights = np.array([[1.0, 2**-0.5, 1.0]])
    params = np.linspace(0, 1, 101)
    ours = reference.evaluate(points, weights, params=params)[0]
    theirs = np.array(geomdl_curve(points[0], weights[0]).evaluate_list(params.tolist()))
    assert (np.abs(ours - theirs) <= agreement_bound(points[0], weights[0], params)).all()
    own, _ = gputess.error_bounds(points, params, weights, kind="f64")
    radius_error = np.abs(np.hypot(ours[:, 0], ours[:, 1]) - 1)
    assert (radius_error <= np.hypot(own[0, :, 0], own[0, :, 1]) + 3 * U).all(), radius_error.max()


@pytest.mark.parametrize("backend", ["cpu-reference", "gpu"])
def test_patches_agree_with_geomdl(request, backend):
    engine = request.getfixturevalue("reference" if backend == "cpu-reference" else "gpu")
    rng = np.random.default_rng(30)
    for degree_u, degree_v in [(1, 1), (2, 3), (3, 3), (5, 2)]:
        patches = f32_exact(rng.uniform(-5, 5, size=(3, degree_u + 1, degree_v + 1, 3)))
        # Eight segments: every (u, v) of the grid is exact in f32 too.
        mesh = engine.tessellate(patches, grid=8)
        for p in range(len(patches)):
            surface = BSpline.Surface()
            surface.degree_u, surface.degree_v = degree_u, degree_v
            surface.ctrlpts_size_u, surface.ctrlpts_size_v = degree_u + 1, degree_v + 1
            surface.ctrlpts = patches[p].reshape(-1, 3).tolist()
            surface.knotvector_u = [0.0] * (degree_u + 1) + [1.0] * (degree_u + 1)
            surface.knotvector_v = [0.0] * (degree_v + 1) + [1.0] * (degree_v + 1)
            rows = slice(mesh.vertex_offsets[p], mesh.vertex_offsets[p + 1])
            uvs = mesh.uvs[rows].astype(np.float64)
            theirs = np.array(surface.evaluate_list([tuple(uv) for uv in uvs.tolist()]))
            largest = np.abs(patches[p]).max()
            geomdl_part = gamma(5 * degree_u + 2) + gamma(5 * degree_v + 2) + U
            if backend == "gpu":
                u32 = 2.0**-24
                ours_part = (3 * degree_u + 3 * degree_v + 1) * u32 / (1 - (3 * degree_u + 3 * degree_v + 1) * u32)
            else:
                ours_part = gamma(3 * degree_u) + gamma(3 * degree_v) + U
            bound = (ours_part + geomdl_part) * largest
            err = np.abs(mesh.positions[rows].astype(np.float64) - theirs).max()
            assert err <= bound, f"{backend} patch {p} degrees ({degree_u}, {degree_v}): {err:.3e} > {bound:.3e}"

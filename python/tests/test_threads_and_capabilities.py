"""One engine shared by threads, and the capabilities beyond evaluation:
tessellation, arc length, flattening, implicit curves, rendering."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import gputess
from conftest import random_curves


@pytest.mark.parametrize("which", ["gpu", "cpu", "cpu32"])
def test_threads_sharing_one_engine_get_what_they_would_alone(request, which):
    engine = request.getfixturevalue(which)
    rng = np.random.default_rng(40)
    jobs = [random_curves(rng, 200, int(rng.integers(1, 12)), 2, bool(k % 2)) for k in range(12)]
    alone = [engine.evaluate(p, w, samples=33, derivatives=True) for p, w in jobs]
    with ThreadPoolExecutor(max_workers=4) as pool:
        shared = list(pool.map(lambda job: engine.evaluate(job[0], job[1], samples=33, derivatives=True), jobs * 3))
    for k, (positions, slopes) in enumerate(shared):
        expected = alone[k % len(jobs)]
        assert np.array_equal(positions, expected[0]) and np.array_equal(slopes, expected[1]), f"job {k}"


def test_module_functions_share_a_default_engine():
    assert gputess.default_engine("cpu") is gputess.default_engine("cpu")
    out = gputess.evaluate(np.array([[[0.0], [2.0]]]), samples=3, backend="cpu")
    assert out.tolist() == [[[0.0], [1.0], [2.0]]]


def test_ragged_output_and_offsets(cpu):
    curves = [np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[0.0, 0.0], [1.0, 2.0], [2.0, 0.0]])]
    out = cpu.evaluate(curves, params=[np.array([0.0, 1.0]), np.array([0.0, 0.5, 1.0])], derivatives=True)
    assert out.offsets.tolist() == [0, 2, 5]
    assert out.positions.tolist() == [[0, 0], [1, 1], [0, 0], [1, 1], [2, 0]]
    assert out.derivatives[2:].tolist() == [[2, 4], [2, 0], [2, -4]]


def test_tessellation_interpolates_the_corners_and_indexes_its_vertices(cpu, gpu):
    rng = np.random.default_rng(50)
    patches = rng.uniform(-1, 1, size=(4, 4, 4, 3))
    for engine in (cpu, gpu):
        mesh = engine.tessellate(patches, grid=(3, 5))
        assert mesh.positions.shape == (4 * 4 * 6, 3) and mesh.indices.shape == (4 * 3 * 5 * 2, 3)
        assert mesh.indices.max() < len(mesh.positions)
        assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1, atol=1e-5)
        for p in range(4):
            rows = slice(mesh.vertex_offsets[p], mesh.vertex_offsets[p + 1])
            uv, xyz = mesh.uvs[rows], mesh.positions[rows]
            for (u, v), corner in [((0, 0), patches[p, 0, 0]), ((1, 0), patches[p, -1, 0]), ((0, 1), patches[p, 0, -1])]:
                k = np.flatnonzero((uv[:, 0] == u) & (uv[:, 1] == v))[0]
                # Endpoint interpolation: exact in f64, one rounding in f32.
                assert np.abs(xyz[k] - corner).max() <= (0 if engine is cpu else 2.0**-24 * np.abs(corner).max())


def test_tessellation_to_a_tolerance(cpu):
    teapot_like = np.array([[[[0, 0, 0], [1, 0, 1], [2, 0, 0]], [[0, 1, 1], [1, 1, 3], [2, 1, 1]], [[0, 2, 0], [1, 2, 1], [2, 2, 0]]]], float)
    coarse = cpu.tessellate(teapot_like, tolerance=0.1)
    fine = cpu.tessellate(teapot_like, tolerance=0.001)
    assert len(fine.positions) > len(coarse.positions)


def test_arc_length(cpu, gpu):
    line = np.array([[[0.0, 0.0], [1.0, 1.0], [3.0, 4.0]]])  # a parabola's piece
    quarter = np.array([[[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]])
    weights = np.array([[1.0, 2**-0.5, 1.0]])
    assert abs(cpu.arclength(quarter, weights, accuracy=1e-12)[0] - np.pi / 2) <= 1e-12 * np.pi / 2
    # The default is the CLI's 1e-12: on this cubic, folded back on itself
    # near a cusp, 1e-9 is 2e-10 off.
    folded = np.array([[[0.0, 0.0], [100.0, 0.0], [-99.0, 0.01], [1.0, 0.01]]])
    tight = cpu.arclength(folded, accuracy=1e-14)[0]
    assert abs(cpu.arclength(folded)[0] - tight) <= 1e-12 * tight
    assert abs(cpu.arclength(folded, accuracy=1e-9)[0] - tight) > 1e-12 * tight
    straight = np.array([[[0.0, 0.0], [1.5, 2.0], [3.0, 4.0]]])
    assert abs(cpu.arclength(straight)[0] - 5.0) <= 1e-9 * 5
    assert abs(gpu.arclength(line)[0] - cpu.arclength(line)[0]) <= 1e-5 * cpu.arclength(line)[0]


def test_flattening_stays_on_the_curve_within_the_tolerance(cpu):
    curves = np.array([[[0.0, 0.0], [1.0, 3.0], [3.0, -2.0], [4.0, 1.0]]])
    flat = cpu.flatten(curves, tolerance=1e-3)
    vertices, params = flat.vertices, flat.params
    assert np.array_equal(vertices[0], curves[0, 0]) and np.array_equal(vertices[-1], curves[0, -1])
    on_curve = cpu.evaluate(curves, params=params)[0]
    assert np.abs(on_curve - vertices).max() <= 1e-12
    # Between two vertices the curve stays within the tolerance of the chord.
    mids = (params[:-1] + params[1:]) / 2
    middle = cpu.evaluate(curves, params=mids)[0]
    a, b = vertices[:-1], vertices[1:]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", middle - a, d) / np.einsum("ij,ij->i", d, d), 0, 1)
    assert np.linalg.norm(middle - (a + t[:, None] * d), axis=1).max() <= 1e-3


def test_implicit_circle(cpu, gpu):
    for engine in (cpu, gpu):
        pieces = engine.implicit("x^2 + y^2 - 1", (-2, -2, 2, 2), resolution=128)
        assert len(pieces) == 1 and pieces[0].closed
        r = np.hypot(pieces[0].points[:, 0], pieces[0].points[:, 1])
        # f64 refinement on the CPU; f32 crossings on the GPU.
        assert np.abs(r - 1).max() <= (1e-12 if engine is cpu else 1e-5)


def test_render_returns_pixels_and_writes_png(gpu, tmp_path):
    image = gpu.render(width=96, height=64)
    assert image.shape == (64, 96, 4) and image.dtype == np.uint8
    assert len(np.unique(image.reshape(-1, 4), axis=0)) > 8  # a picture, not a fill
    path = tmp_path / "teapot.png"
    assert gpu.render(width=96, height=64, path=path) is None
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

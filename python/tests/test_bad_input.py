"""Hostile input: every refusal is a ValueError (or DeviceError) whose
message says what was expected and, for a bad value, which curve or patch
holds it; what can be converted exactly is converted; nothing crashes."""

import os

import numpy as np
import pytest

import gputess

CUBIC = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 3.0], [4.0, 0.0]])


@pytest.fixture(scope="module")
def engine(cpu):
    return cpu


def batch(curves=5):
    return np.stack([CUBIC + k for k in range(curves)])


@pytest.mark.parametrize(
    "points, message",
    [
        (np.zeros((4, 2)), r"shape \(curves, points, dimension\); got shape \(4, 2\)"),
        (np.zeros((2, 4, 2, 1)), r"shape \(curves, points, dimension\); got shape \(2, 4, 2, 1\)"),
        (3.0, r"got shape \(\)"),
        ("abc", "array of numbers .* got str"),
        ({"points": 1}, "got dict"),
        (None, "got NoneType"),
        (np.zeros((2, 4, 2), dtype=complex), "complex"),
        (np.zeros((2, 4, 2), dtype=bool), "booleans"),
        (np.array([[["a", "b"]]]), "strings"),
        (np.zeros((2, 4, 5)), "dimension 1 to 4; got dimension 5"),
        (np.zeros((2, 4, 0)), "dimension 1 to 4; got dimension 0"),
        (np.zeros((2, 0, 2)), "curve 0"),
        (np.zeros((1, gputess.MAX_DEGREE + 2, 2)), f"curve 0: .*{gputess.MAX_DEGREE}"),
    ],
)
def test_malformed_points_are_refused(engine, points, message):
    with pytest.raises(ValueError, match=message):
        engine.evaluate(points)


def test_objects_that_are_not_arrays(engine):
    with pytest.raises(ValueError, match="array of"):
        engine.evaluate(object())
    with pytest.raises(ValueError, match="array of numbers"):
        engine.evaluate([[[0, 0], [1]]])  # a ragged list whose curve is not a 2-D array


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_coordinates_name_the_curve(engine, bad):
    points = batch()
    points[3, 2, 1] = bad
    with pytest.raises(ValueError, match=r"curve 3: .*(NaN|nan|inf|finite)"):
        engine.evaluate(points)


def test_non_finite_coordinates_on_the_gpu(gpu):
    points = batch()
    points[2, 0, 0] = np.nan
    with pytest.raises(ValueError, match="curve 2"):
        gpu.evaluate(points)


def test_safe_dtypes_convert_and_give_the_same_result(engine):
    expected = engine.evaluate(batch(), samples=9)
    for dtype in (np.int32, np.int64, np.uint16, np.float32, np.float16):
        got = engine.evaluate(batch().astype(dtype), samples=9)
        assert np.array_equal(got, engine.evaluate(batch().astype(dtype).astype(float), samples=9))
    assert np.array_equal(engine.evaluate(batch().tolist(), samples=9).positions.reshape(expected.shape), expected)


def test_integers_float64_cannot_hold_are_refused_by_entry(engine):
    """int64 and uint64 values past 2^53 with more significant bits than
    float64 holds would be rounded by numpy's cast without a word."""
    for dtype, value in ((np.int64, 2**62 + 1), (np.uint64, 2**63 + 1), (np.int64, 2**63 - 1)):
        points = batch().astype(dtype)
        points[3, 2, 1] = value
        with pytest.raises(ValueError, match=rf"points: entry \[3, 2, 1\] is {value}, .*cannot hold exactly"):
            engine.evaluate(points)
    with pytest.raises(ValueError, match=r"curve 1: entry \[0, 0\] is 9007199254740993"):
        engine.evaluate([CUBIC, np.array([[2**53 + 1, 0], [1, 1]], dtype=np.int64)])
    # Large integers that float64 holds exactly convert.
    exact = np.array([[[2**62, -(2**63)], [2**53, 3]]], dtype=np.int64)
    assert np.array_equal(engine.evaluate(exact, samples=2), exact.astype(np.float64))


def test_non_contiguous_arrays_are_handled(engine):
    points = batch(6)
    expected = engine.evaluate(points[::2], samples=7)
    assert np.array_equal(engine.evaluate(points[::2], samples=7), expected)
    fortran = np.asfortranarray(points)
    assert np.array_equal(engine.evaluate(fortran, samples=7), engine.evaluate(points, samples=7))
    reversed_axes = np.ascontiguousarray(points.transpose(2, 1, 0)).transpose(2, 1, 0)
    assert not reversed_axes.flags.c_contiguous
    assert np.array_equal(engine.evaluate(reversed_axes, samples=7), engine.evaluate(points, samples=7))


def unaligned_copy(array):
    """``array`` in a float64 buffer that starts one byte off alignment."""
    raw = np.zeros(array.nbytes + 1, dtype=np.uint8)
    out = np.ndarray(array.shape, dtype=np.float64, buffer=raw, offset=1)
    out[...] = array
    assert not out.flags.aligned and out.flags.c_contiguous
    return out


def test_unaligned_arrays_are_copied_not_refused(engine):
    points = batch(5)
    weights = np.linspace(0.5, 2.0, points.shape[0] * points.shape[1]).reshape(points.shape[:2])
    params = np.linspace(0.0, 1.0, 9)
    expected = engine.evaluate(points, weights, params=params)
    got = engine.evaluate(unaligned_copy(points), unaligned_copy(weights), params=unaligned_copy(params))
    assert np.array_equal(got, expected)


def test_empty_batches(engine):
    out = engine.evaluate(np.zeros((0, 4, 2)), samples=5)
    assert out.shape == (0, 5, 2)
    ragged = engine.evaluate([], samples=5)
    assert ragged.positions.shape[0] == 0 and list(ragged.offsets) == [0]


@pytest.mark.parametrize(
    "weights, message",
    [
        (np.ones((5, 3)), r"weights must have shape \(curves, points\) = \(5, 4\)"),
        (np.ones(4), r"got shape \(4,\)"),
        ("heavy", "weights must be an array"),
    ],
)
def test_weights_of_the_wrong_shape(engine, weights, message):
    with pytest.raises(ValueError, match=message):
        engine.evaluate(batch(), weights)


@pytest.mark.parametrize("value", [0.0, -1.0, np.nan, np.inf])
def test_bad_weights_name_the_curve(engine, value):
    weights = np.ones((5, 4))
    weights[4, 1] = value
    with pytest.raises(ValueError, match="curve 4"):
        engine.evaluate(batch(), weights)


@pytest.mark.parametrize("samples", [0, -1, 2.5, "64", True, 2**32])
def test_bad_sample_counts(engine, samples):
    with pytest.raises(ValueError, match="samples"):
        engine.evaluate(batch(), samples=samples)


def test_bad_parameters(engine):
    with pytest.raises(ValueError, match="curve 0: .*1.5"):
        engine.evaluate(batch(), params=[0.0, 1.5])
    with pytest.raises(ValueError, match="curve 0: .*(NaN|nan)"):
        engine.evaluate(batch(), params=[np.nan])
    with pytest.raises(ValueError, match="not both"):
        engine.evaluate(batch(), samples=3, params=[0.5])
    with pytest.raises(ValueError, match=r"need 5 rows"):
        engine.evaluate(batch(), params=np.zeros((4, 3)))


def test_ragged_batches_check_each_curve(engine):
    with pytest.raises(ValueError, match="curve 1: dimension 3 differs"):
        engine.evaluate([CUBIC, np.zeros((3, 3))])
    with pytest.raises(ValueError, match=r"curve 1 must have shape \(points, dimension\)"):
        engine.evaluate([CUBIC, np.zeros(3)])
    with pytest.raises(ValueError, match="list of 2"):
        engine.evaluate([CUBIC, CUBIC], weights=np.ones(4))
    with pytest.raises(ValueError, match=r"weights of curve 1 must have shape \(3,\)"):
        engine.evaluate([CUBIC, CUBIC[:3]], weights=[np.ones(4), np.ones(4)])
    bad = CUBIC.copy()
    bad[1, 1] = np.inf
    with pytest.raises(ValueError, match="curve 2"):
        engine.evaluate([CUBIC, CUBIC, bad])


def test_bad_names(engine):
    with pytest.raises(ValueError, match="backend 'quantum'"):
        gputess.Engine("quantum")
    with pytest.raises(ValueError, match="precision"):
        gputess.Engine("cpu", precision="f16")
    with pytest.raises(ValueError, match="method 'horner'"):
        engine.evaluate(batch(), method="horner")


def test_output_cap(engine):
    with pytest.raises(ValueError, match=r"curve 1: .*max_output_bytes="):
        engine.evaluate(batch(), samples=64, max_output_bytes=64 * 2 * 8 + 1)


def test_gpu_limits_name_the_curve(gpu):
    too_high = np.zeros((3, gputess.GPU_MAX_DEGREE + 2, 2))
    with pytest.raises(ValueError, match=r"curve 0: .*degree"):
        gpu.evaluate(too_high)
    huge = batch()
    huge[1] *= 1e300
    with pytest.raises(ValueError, match="curve 1"):
        gpu.evaluate(huge)


def test_a_grid_past_32_bit_indices_is_a_value_error(engine):
    """A limit of the mesh format, not of the host's memory."""
    patches = np.random.default_rng(2).uniform(-1, 1, (2, 4, 4, 3))
    with pytest.raises(ValueError, match="patch 0: the mesh reaches 10000200001 vertices .* 32-bit indices"):
        engine.tessellate(patches, grid=100000)


def test_bad_patches(engine):
    with pytest.raises(ValueError, match=r"shape \(patches, degree_u \+ 1, degree_v \+ 1, 3\)"):
        engine.tessellate(np.zeros((2, 4, 4)))
    with pytest.raises(ValueError, match="3D control points"):
        engine.tessellate(np.zeros((1, 4, 4, 2)))
    patches = np.zeros((3, 2, 2, 3))
    patches[2, 1, 0, 2] = np.nan
    with pytest.raises(ValueError, match="patch 2"):
        engine.tessellate(patches, grid=4)
    weights = np.ones((3, 2, 2))
    weights[1, 0, 1] = -1.0
    with pytest.raises(ValueError, match="patch 1"):
        engine.tessellate(np.zeros((3, 2, 2, 3)), weights, grid=2)
    with pytest.raises(ValueError, match="grid"):
        engine.tessellate(np.zeros((1, 2, 2, 3)), grid=0)
    # The shape named is the one given, not the one it was promoted to.
    with pytest.raises(ValueError, match=r"got shape \(8, 4\)$"):
        engine.tessellate(np.zeros((1, 2, 2, 3)), np.ones((8, 4)), grid=2)
    with pytest.raises(ValueError, match="not both"):
        engine.tessellate(np.zeros((1, 2, 2, 3)), grid=2, tolerance=0.1)
    with pytest.raises(ValueError, match="tolerance"):
        engine.tessellate(np.zeros((1, 2, 2, 3)), tolerance=-1.0)


def test_bad_implicit_and_render_arguments(engine):
    with pytest.raises(ValueError, match="column"):
        engine.implicit("x^2 + * y", (-1, -1, 1, 1))
    with pytest.raises(ValueError, match="bounds"):
        engine.implicit("x - y", (1, 1))
    with pytest.raises(ValueError, match="expression must be a string"):
        engine.implicit(42, (-1, -1, 1, 1))
    with pytest.raises(ValueError, match="width"):
        engine.render(width=0)
    with pytest.raises(OSError, match="no-such-scene.json"):
        engine.render("/nonexistent/no-such-scene.json", width=8, height=8)
    # Only PNG is written: a .jpg name is refused before anything renders.
    with pytest.raises(ValueError, match=r"x\.jpg.*PNG"):
        engine.render(width=8, height=8, path="x.jpg")


def test_render_reads_patches_and_names_the_file_of_a_bad_one(gpu, tmp_path):
    """A BPT or patches-JSON path renders like the teapot, as in the CLI;
    what is wrong in a file names the file."""
    bpt = tmp_path / "quad.bpt"
    bpt.write_text("1\n1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 1\n")
    image = gpu.render(bpt, width=32, height=32)
    assert image.shape == (32, 32, 4) and len(np.unique(image.reshape(-1, 4), axis=0)) > 2
    broken = tmp_path / "broken.bpt"
    broken.write_text("1\n1 1\n0 0 0\n1 0 0\n0 1 0\n")
    with pytest.raises(OSError, match=r"broken\.bpt"):
        gpu.render(broken, width=8, height=8)
    # Paths as bytes, and a file named "-" (not standard input).
    png = tmp_path / "quad.png"
    assert gpu.render(os.fsencode(bpt), width=8, height=8, path=os.fsencode(png)) is None
    assert png.read_bytes()[:4] == b"\x89PNG"
    (tmp_path / "-").write_text(bpt.read_text())
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert gpu.render("-", width=8, height=8).shape == (8, 8, 4)
    finally:
        os.chdir(cwd)
    scene = tmp_path / "scene.json"
    scene.write_text('{"curves": [{"points": [[0, 0], [1, 1]], "color": "nope"}]}')
    with pytest.raises(OSError, match=r"scene\.json.*curves\[0\]"):
        gpu.render(scene, width=8, height=8)


def test_bad_flatten_and_arclength_arguments(engine):
    with pytest.raises(ValueError, match="tolerance"):
        engine.flatten(batch(), tolerance=0.0)
    with pytest.raises(ValueError, match="accuracy"):
        engine.arclength(batch(), accuracy=2.0)


def test_masked_arrays(engine):
    points = np.ma.masked_array(batch(), mask=False)
    assert np.array_equal(engine.evaluate(points, samples=3), engine.evaluate(batch(), samples=3))
    points[1, 2, 0] = np.ma.masked
    with pytest.raises(ValueError, match="points has masked entries"):
        engine.evaluate(points)


def test_dimension_is_checked_on_empty_batches_too(engine):
    with pytest.raises(ValueError, match="got dimension 7"):
        engine.evaluate(np.zeros((0, 4, 7)))


def test_a_list_of_numbers_as_params_of_a_ragged_batch_is_shared(engine):
    out = engine.evaluate([CUBIC, CUBIC[:3]], params=[0.0, 0.5, 1.0])
    assert out.offsets.tolist() == [0, 3, 6]


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda e: e.tessellate(np.zeros((1, 2, 2, 3)), grid=(1.5, 2)), "grid must be an integer"),
        (lambda e: e.tessellate(np.zeros((1, 2, 2, 3)), grid=("3", "4")), "grid must be an integer"),
        (lambda e: e.tessellate(np.zeros((1, 2, 2, 3)), grid=2, max_output_bytes=-1), "max_output_bytes must be from 0"),
        (lambda e: e.implicit("x - y", "0011"), "bounds must be four numbers"),
        (lambda e: e.implicit("x - y", (0, 0, 1, 1), resolution=1.7), "resolution must be an integer"),
        (lambda e: e.implicit("x - y", (0, 0, 1, 1), resolution=-1), "resolution must be from 1"),
        (lambda e: e.implicit("x - y", (0, 0, 1, 1), max_crossings=-1), "max_crossings must be from 0"),
        (lambda e: e.render(width=2**32), "width must be from 1"),
        (lambda e: e.arclength(batch(), accuracy=None), "accuracy must be a number"),
        (lambda e: e.flatten(batch(), max_segments=1.5), "max_segments must be an integer"),
        (lambda e: e.evaluate(batch(), derivatives="no"), "derivatives must be True or False"),
    ],
)
def test_scalar_arguments_are_checked(engine, call, message):
    with pytest.raises(ValueError, match=message):
        call(engine)


def test_kernel_parameters_are_capped_before_allocating():
    assert gputess.kernel_parameters(1000, max_output_bytes=4000).shape == (1000,)
    with pytest.raises(ValueError, match="1000 parameters take 4000 bytes, over the cap of 3999 bytes"):
        gputess.kernel_parameters(1000, max_output_bytes=3999)
    with pytest.raises(ValueError, match="1000 parameters take 8000 bytes, over the cap of 7999 bytes"):
        gputess.kernel_parameters(1000, "f64", max_output_bytes=7999)
    with pytest.raises(ValueError, match="max_output_bytes"):
        gputess.kernel_parameters(10, max_output_bytes=-1)


def test_precision_messages_speak_python():
    with pytest.raises(ValueError, match=r'Engine\(backend="cpu", precision="f32"\)'):
        gputess.Engine("cpu-reference", precision="f32")


def test_allocations_past_the_memory_raise_memory_error(tmp_path):
    """Under an address-space limit of 4 GiB, requests for more memory
    than that raise MemoryError (or the engine's own size error) instead
    of aborting the interpreter."""
    import subprocess
    import sys

    script = tmp_path / "limited.py"
    script.write_text(
        "import resource, numpy as np, gputess\n"
        "resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))\n"
        "e = gputess.Engine('cpu')\n"
        "calls = [lambda: gputess.kernel_parameters(2**32 - 1, max_output_bytes=2**62),\n"
        "         lambda: gputess.error_bounds(np.zeros((4000, 4, 4)), np.linspace(0, 1, 100000)),\n"
        "         lambda: e.evaluate(np.zeros((1, 4, 4)), samples=2**32 - 1, max_output_bytes=2**62)]\n"
        "for k, call in enumerate(calls):\n"
        "    try:\n"
        "        call()\n"
        "        print(k, 'returned')\n"
        "    except (MemoryError, ValueError) as err:\n"
        "        print(k, type(err).__name__)\n"
    )
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split("\n")[:3] == ["0 MemoryError", "1 MemoryError", "2 MemoryError"], out.stdout

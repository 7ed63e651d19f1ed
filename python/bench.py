"""Benchmarks of the Python binding, side by side in one run:

- 1M cubic 2D curves x 64 samples through gputess (auto, gpu, cpu in f32
  and f64; each also into a reused array, `out=`) against numpy's vectorised Bernstein evaluation (a (64, 4)
  basis matrix times the control points) and against NURBS-Python
  (geomdl) on a subset, per point;
- the binding's overhead against the Rust bench (`gputess bench --json`,
  run here as a subprocess on the same curves' shape);
- the Dask example's throughput on 1 and 2 workers.

    python python/bench.py [--curves N] [--rounds R] [--gputess PATH] [--json]

Medians over interleaved rounds; this machine may be shared and noisy, so
compare rows of one run, not of different runs.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from math import comb
from pathlib import Path

import numpy as np

import gputess

ROOT = Path(__file__).resolve().parents[1]


def numpy_bernstein(points: np.ndarray, samples: int, dtype) -> np.ndarray:
    """The whole batch at once: B (samples, n + 1) times P (curves, n + 1,
    d), in `dtype`."""
    n = points.shape[1] - 1
    t = np.linspace(0.0, 1.0, samples)[:, None]
    i = np.arange(n + 1)[None, :]
    basis = (np.array([comb(n, k) for k in range(n + 1)]) * t**i * (1 - t) ** (n - i)).astype(dtype)
    return np.einsum("sk,ckd->csd", basis, points.astype(dtype, copy=False), optimize=True)


def geomdl_per_point(points: np.ndarray, samples: int) -> float:
    from geomdl import BSpline

    params = np.linspace(0.0, 1.0, samples).tolist()
    start = time.perf_counter()
    for p in points:
        curve = BSpline.Curve()
        curve.degree = len(p) - 1
        curve.ctrlpts = p.tolist()
        curve.knotvector = [0.0] * len(p) + [1.0] * len(p)
        curve.evaluate_list(params)
    return (time.perf_counter() - start) / (len(points) * samples)


def rust_bench(binary: str, curves: int, samples: int, rounds: int) -> dict:
    out = subprocess.run(
        [binary, "bench", "--json", "--curves", str(curves), "--samples", str(samples), "--rounds", str(rounds), "--cpu-rounds", "0"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return {r["id"]: r["median_ms"] for r in json.loads(out)["rows"]}


def main() -> int:
    # The Rust CLI asks glibc for huge pages on fresh outputs (a 2 MiB
    # fault instead of 4 KiB ones); ask the same for this process, so that
    # the two are compared on equal terms.
    tunables = os.environ.get("GLIBC_TUNABLES", "")
    if "glibc.malloc.hugetlb" not in tunables:
        env = dict(os.environ, GLIBC_TUNABLES=(tunables + ":" if tunables else "") + "glibc.malloc.hugetlb=1")
        os.execve(sys.executable, [sys.executable, *sys.argv], env)
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--curves", type=int, default=1_000_000)
    parser.add_argument("--samples", type=int, default=64)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--geomdl-curves", type=int, default=500)
    parser.add_argument("--gputess", default=str(ROOT / "target" / "release" / "gputess"), help="the CLI, for the Rust rows")
    parser.add_argument("--dask-curves", type=int, default=2_000_000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    rng = np.random.default_rng(1)
    points = rng.uniform(-10, 10, size=(args.curves, 4, 2))
    engines = {
        "gputess-auto": gputess.Engine("auto"),
        "gputess-cpu-f32": gputess.Engine("cpu", "f32"),
        "gputess-cpu-f64": gputess.Engine("cpu"),
    }
    try:
        engines["gputess-gpu"] = gputess.Engine("gpu")
    except gputess.DeviceError as e:
        print(f"no GPU row: {e}", file=sys.stderr)
    runs = {name: (lambda e=e: e.evaluate(points, samples=args.samples)) for name, e in engines.items()}
    # The same into one reused array per engine (`out=`): no fresh pages.
    for name, e in engines.items():
        buffer = np.empty_like(e.evaluate(points[:1], samples=args.samples), shape=(args.curves, args.samples, 2))
        runs[f"{name}-out"] = lambda e=e, buffer=buffer: e.evaluate(points, samples=args.samples, out=buffer)
    runs["numpy-bernstein-f64"] = lambda: numpy_bernstein(points, args.samples, np.float64)
    runs["numpy-bernstein-f32"] = lambda: numpy_bernstein(points, args.samples, np.float32)
    times = {name: [] for name in runs}
    for name, run in runs.items():  # warm-up: device start, page faults
        run()
    for _ in range(args.rounds):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - start)
    point_count = args.curves * args.samples
    rows = []
    for name, ts in times.items():
        median = statistics.median(ts)
        rows.append({"id": name, "median_ms": median * 1e3, "points_per_s": point_count / median})
    per_point = geomdl_per_point(points[: args.geomdl_curves], args.samples)
    rows.append({"id": "geomdl", "median_ms": per_point * point_count * 1e3, "points_per_s": 1 / per_point, "extrapolated_from_curves": args.geomdl_curves})

    rust = {}
    if Path(args.gputess).exists():
        rust = rust_bench(args.gputess, args.curves, args.samples, args.rounds)
    pairs = [
        ("gputess-cpu-f32", "cpu-f32"),
        ("gputess-cpu-f64", "cpu-f64"),
        ("gputess-gpu", "gpu-end-to-end"),
        ("gputess-cpu-f32-out", "cpu-f32-into"),
        ("gputess-cpu-f64-out", "cpu-f64-into"),
        ("gputess-gpu-out", "gpu-end-to-end-into"),
    ]
    for py_id, rust_id in pairs:
        row = next((r for r in rows if r["id"] == py_id), None)
        if row and rust_id in rust:
            row["rust_bench_id"] = rust_id
            row["rust_median_ms"] = rust[rust_id]
            row["binding_overhead"] = row["median_ms"] / rust[rust_id] - 1
    # The Rust row that also builds the batch from a flat array, as the
    # binding must on every call.
    row = next((r for r in rows if r["id"] == "gputess-cpu-f32"), None)
    if row and "cpu-f32-from-array" in rust:
        row["rust_from_array_ms"] = rust["cpu-f32-from-array"]
        row["overhead_vs_from_array"] = row["median_ms"] / rust["cpu-f32-from-array"] - 1

    sys.path.insert(0, str(ROOT / "examples"))
    import dask_scale_out  # noqa: E402
    import tempfile

    dask_rows = []
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            report = dask_scale_out.run(curves=args.dask_curves, workers=workers, out_dir=out)
        dask_rows.append({"id": f"dask-{workers}-workers", "median_ms": report["seconds"] * 1e3, "points_per_s": report["points_per_s"], "equal": report["equal"]})
    rows += dask_rows

    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    fastest = min(r["median_ms"] for r in rows if r["id"].startswith("gputess"))
    print(f"{args.curves:,} cubic 2D curves x {args.samples} samples, medians of {args.rounds} rounds")
    for r in rows:
        extra = ""
        if "binding_overhead" in r:
            extra = f"  (Rust bench {r['rust_bench_id']}: {r['rust_median_ms']:.1f} ms; binding overhead {100 * r['binding_overhead']:+.1f}%)"
            if "rust_from_array_ms" in r:
                extra += f"; cpu-f32-from-array {r['rust_from_array_ms']:.1f} ms ({100 * r['overhead_vs_from_array']:+.1f}%)"
        if r["id"] == "geomdl":
            extra = f"  ({1e6 / r['points_per_s']:.2f} us per point, from {args.geomdl_curves} curves)"
        if r["id"].startswith("dask"):
            extra = f"  ({args.dask_curves:,} curves to .npy shards; equal: {r['equal']})"
        print(f"{r['id']:24} {r['median_ms']:12.1f} ms {r['points_per_s'] / 1e6:10.1f} M points/s  {r['median_ms'] / fastest:7.1f}x{extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Scale-out over Dask: a batch of cubic curves larger than one worker's
memory budget, evaluated on a LocalCluster, written as chunked .npy shards
(one file per block of curves), then checked shard by shard against the
single-process result, bit for bit.

    python examples/dask_scale_out.py                       # 2 workers here
    python examples/dask_scale_out.py --scheduler tcp://host:8786   # a real cluster

The control points are generated on the workers from a seed (Dask's
per-block generators), so no process ever holds the whole batch; the check
regenerates each block in this process, evaluates it directly with the
same backend and precision, and compares it with the shard the workers
wrote.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np


def control_points(curves: int, chunk: int, seed: int):
    """Cubic 2D control points in [-10, 10], as a Dask array generated
    block by block."""
    import dask.array as da

    return da.random.default_rng(seed).uniform(-10.0, 10.0, size=(curves, 4, 2), chunks=(chunk, 4, 2))


def run(
    curves: int = 2_000_000,
    chunk: int = 125_000,
    samples: int = 64,
    workers: int = 2,
    threads_per_worker: int = 1,
    memory_limit: str = "512MiB",
    out_dir: str | os.PathLike = "dask-shards",
    scheduler: str | None = None,
    backend: str = "auto",
    precision: str | None = None,
    seed: int = 2026,
) -> dict:
    """Evaluates, writes the shards, checks them; returns the timings and
    whether every shard matched."""
    import dask.array as da
    from dask.distributed import Client, LocalCluster

    import gputess
    import gputess.dask

    # What each engine is opened with: the reference computes in f64 only;
    # the others default to f32, as gputess.dask.evaluate does.
    engine_precision = None if backend == "cpu-reference" else (precision or "f32")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if scheduler is None:
        # Each worker's engine would otherwise use every core of the
        # machine; on one machine, give each worker its share.
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            memory_limit=memory_limit,
            processes=True,
            dashboard_address=None,
            env={"RAYON_NUM_THREADS": str(threads_per_worker)},
        )
        client = Client(cluster)
    else:
        cluster, client = None, Client(scheduler)
    try:
        points = control_points(curves, chunk, seed)
        result = gputess.dask.evaluate(points, samples=samples, backend=backend, precision=precision)
        # Open every worker's engine first, so the timing below is the
        # evaluation and the writing, not the device start.
        client.run(lambda: gputess.default_engine(backend, engine_precision) and None)
        start = time.perf_counter()
        da.to_npy_stack(str(out), result, axis=0)
        seconds = time.perf_counter() - start
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

    engine = gputess.default_engine(backend, engine_precision)
    equal = True
    for k in range(points.numblocks[0]):
        block = points.blocks[k].compute(scheduler="synchronous")
        direct = engine.evaluate(block, samples=samples)
        shard = np.load(out / f"{k}.npy", mmap_mode="r")
        if shard.dtype != direct.dtype or not np.array_equal(shard, direct):
            equal = False
            print(f"shard {k} differs from the direct evaluation", file=sys.stderr)
    output_bytes = curves * samples * 2 * np.dtype(result.dtype).itemsize
    return {
        "curves": curves,
        "samples": samples,
        "workers": workers,
        "shards": points.numblocks[0],
        "output_bytes": output_bytes,
        "seconds": seconds,
        "points_per_s": curves * samples / seconds,
        "equal": equal,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--curves", type=int, default=2_000_000)
    parser.add_argument("--chunk", type=int, default=125_000, help="curves per block (and per shard)")
    parser.add_argument("--samples", type=int, default=64)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--threads-per-worker", type=int, default=1, help="cores each worker's engine uses")
    parser.add_argument("--memory-limit", default="512MiB", help="each worker's memory budget")
    parser.add_argument("--out", default="dask-shards", help="directory for the .npy shards")
    parser.add_argument("--scheduler", help="address of a running Dask scheduler (default: a LocalCluster)")
    parser.add_argument("--backend", default="auto")
    args = parser.parse_args()
    report = run(
        curves=args.curves,
        chunk=args.chunk,
        samples=args.samples,
        workers=args.workers,
        threads_per_worker=args.threads_per_worker,
        memory_limit=args.memory_limit,
        out_dir=args.out,
        scheduler=args.scheduler,
        backend=args.backend,
    )
    print(
        f"{report['curves']:,} curves x {report['samples']} samples ({report['output_bytes'] / 2**20:,.0f} MiB) "
        f"on {report['workers']} workers in {report['shards']} shards: {report['seconds']:.2f} s, "
        f"{report['points_per_s'] / 1e6:,.0f} M points/s; equal to the single-process result: {report['equal']}"
    )
    return 0 if report["equal"] else 1


if __name__ == "__main__":
    sys.exit(main())

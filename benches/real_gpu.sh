#!/usr/bin/env bash
# One prepared run on a machine with a hardware GPU: the adapter, the GPU
# tests' verdict where cargo is there, then `gputess bench --json` for
# 1M cubics x 64 and for 100k curves of degree 10, and a summary of what
# the performance goals ask (kernel / store floor, end to end / floor, and
# the device-resident cubic kernel's output rate against the device's own
# buffer-to-buffer copy rate, goal >= 50%).
#
# Usage: benches/real_gpu.sh [OUT]   (OUT defaults to $OUT, else target/real-gpu)
# GPUTESS names the binary (default target/release/gputess, built here
# with `cargo build --release` when missing). Needs python3 for the summary.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-${OUT:-target/real-gpu}}
mkdir -p "$out"
gputess=${GPUTESS:-target/release/gputess}
if [ ! -x "$gputess" ]; then
    cargo build --release
fi
"$gputess" info | tee "$out/info.txt"
if command -v cargo >/dev/null; then
    GPUTESS_REQUIRE_GPU=1 cargo test --release --test gpu_eval --test gpu_f64 2>&1 | grep "test result" | tee "$out/tests.txt"
fi
"$gputess" bench --json --rounds 5 --cpu-rounds 0 >"$out/bench_cubic.json"
"$gputess" bench --json --degree 10 --curves 100000 --rounds 5 --cpu-rounds 0 >"$out/bench_degree10.json"
python3 - "$out" <<'SUMMARY' | tee "$out/summary.txt"
import json, sys
out = sys.argv[1]
for name in ("bench_cubic", "bench_degree10"):
    bench = json.load(open(f"{out}/{name}.json"))
    rows = {r["id"]: r for r in bench["rows"]}
    print(f"{name}: {bench['curves']} curves of degree {bench['degree']} on {bench['adapter']}")
    for r in bench["rows"]:
        if r["id"].startswith("gpu") or r["id"] == "floor":
            device = r["device_median_ms"]
            device = "" if device is None else f", device {device:.3f} ms"
            print(f"  {r['id']:34} {r['median_ms']:10.3f} ms{device}, {r['ratio_to_floor']:.2f}x floor")
    kernel, copy = rows.get("gpu-kernel-de-casteljau"), rows.get("gpu-copy")
    if kernel and copy:
        # Output bytes per second of the kernel over those of the copy (each
        # copied byte is read and written once).
        seconds = (kernel["device_median_ms"] or kernel["median_ms"]) / 1e3
        rate = bench["points"] * 8 / seconds
        print(f"  device-resident kernel {rate / 1e9:.1f} GB/s against copy {copy['bytes_per_s'] / 1e9:.1f} GB/s: "
              f"{100 * rate / copy['bytes_per_s']:.0f}% (goal >= 50%)")
SUMMARY

"""Mapping speed on the seed pair: single-frame ``map`` over the 801-frame motion and
``map_batch`` throughput.

Run: ``python benchmarks/bench_map.py [--repeats 3]`` (builds or reuses the default artifact).
Targets (issue 4): single-frame mean >= 3,000 frames/s with p99 < 2 ms; batch >= 20,000
frames/s. For scale: the paper reports 137 Hz (C++ KDL, i7-6700).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, single_core, stats

single_core()

import numpy as np  # noqa: E402

from hhm_cli.evaluation.motion import tips_to_tips  # noqa: E402
from hhm_cli.io.batch import load_mapper  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    mapper = load_mapper()
    q = tips_to_tips(801).q
    mapper.map_batch(q[:10])
    frame_times = []
    for _ in range(args.repeats):
        mapper.reset()
        for row in q:
            t0 = time.perf_counter()
            mapper.map(row)
            frame_times.append(time.perf_counter() - t0)
    ft = np.array(frame_times)
    s = stats(ft)
    in_hull = np.array([r.max() > 0 for r in mapper.map_batch(q).k] * args.repeats)
    batch_times = []
    big = tips_to_tips(8000).q
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        mapper.map_batch(big)
        batch_times.append(time.perf_counter() - t0)
    rate = len(big) / np.median(batch_times)
    print(f"machine: {machine()}")
    print(f"single-frame map, 801-frame motion x {args.repeats}:")
    print(
        f"  mean rate {1 / ft.mean():.0f} frames/s, p50 {s['median_ms']:.3f} ms, "
        f"p99 {s['p99_ms']:.3f} ms, worst {s['max_ms']:.3f} ms (targets >= 3000/s, p99 < 2 ms)"
    )
    print(
        f"  frames with every k = 0: median {np.median(ft[~in_hull]) * 1e3:.3f} ms; "
        f"in a hull: median {np.median(ft[in_hull]) * 1e3:.3f} ms ({in_hull.mean():.0%} of frames)"
    )
    print(f"map_batch, 8000-frame motion: {rate:.0f} frames/s (target >= 20000/s)")


if __name__ == "__main__":
    main()

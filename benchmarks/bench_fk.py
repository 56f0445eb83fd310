"""Batch FK throughput: tip positions per second for a 4-joint finger on one core.

Run: ``python benchmarks/bench_fk.py [--n 1000000] [--repeats 7]``. Target (issue 2): at least
2 million tip positions per second. Also times Pinocchio's one-configuration FK for the ratio.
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

from hhm_cli.model.hand_file import HANDS_DIR, load_hand  # noqa: E402
from hhm_cli.model.kinematics import build_hand  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    chain = build_hand(load_hand(HANDS_DIR / "paradigmatic.yaml")).finger("index")
    rng = np.random.default_rng(0)
    q = rng.uniform(chain.lower_rad, chain.upper_rad, size=(args.n, chain.n_joints))
    chain.tip_positions(q[:1000])
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        chain.tip_positions(q)
        times.append(time.perf_counter() - t0)
    s = stats(np.array(times))
    rate = args.n / (s["median_ms"] / 1e3)
    n_pin = 20_000
    t0 = time.perf_counter()
    for qi in q[:n_pin]:
        chain.tip_pose(qi)
    pin_rate = n_pin / (time.perf_counter() - t0)
    print(f"machine: {machine()}")
    print(f"batch FK, 4-joint finger, N={args.n}, {args.repeats} repeats")
    print(f"  median {s['median_ms']:.1f} ms, p99 {s['p99_ms']:.1f} ms per batch")
    print(f"  throughput {rate / 1e6:.2f} M tip positions/s (target >= 2 M/s)")
    ratio = rate / pin_rate
    print(f"pinocchio one-at-a-time: {pin_rate / 1e3:.0f} k/s; batch/pinocchio = {ratio:.0f}x")


if __name__ == "__main__":
    main()

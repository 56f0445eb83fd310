"""Whole seed-pair build at d = 1 mm: wall time and peak memory; sampling convergence.

Run: ``python benchmarks/bench_build.py [--pair FILE] [--convergence]``. Targets (issue 3):
under 30 s and under 2 GB peak on this 2-core machine; each hull's volume changes by under
1 % when the sampling density doubles. Each build runs in a fresh child process so that its
peak RSS is its own.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine

CHILD = r"""
import json, sys, time
from dataclasses import replace
from hhm_cli.build.builder import build_artifact
from hhm_cli.model.pair_file import load_pair
pair = load_pair(sys.argv[1])
params = replace(pair.build, tip_step_m=float(sys.argv[2]))
t0 = time.perf_counter()
art = build_artifact(pair, params)
secs = time.perf_counter() - t0
vol = {f"{p.finger}/{s}": getattr(p, s).hull.volume_m3 * 1e9 for p in art.pairs
       for s in ("master", "slave")}
print(json.dumps({"seconds": secs, "volumes_mm3": vol}))
"""


def run(pair: str, tip_step_m: float) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    out = subprocess.run(
        [sys.executable, "-c", CHILD, pair, str(tip_step_m)],
        check=True,
        capture_output=True,
        text=True,
    )
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    doc = json.loads(out.stdout)
    doc["peak_rss_mb"] = max(peak_kb, before) / 1024
    return doc


def main() -> None:
    from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, load_pair

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--pair", default=str(DEFAULT_PAIR_FILE))
    parser.add_argument("--convergence", action="store_true", help="also 2x and 16x density")
    args = parser.parse_args()
    step = load_pair(args.pair, resolve_joints=False).build.tip_step_m
    print(f"machine: {machine()}")
    base = run(args.pair, step)
    print(
        f"build {Path(args.pair).name} at d = 1 mm, tip step {step * 1e3:g} mm: "
        f"{base['seconds']:.1f} s, peak RSS {base['peak_rss_mb']:.0f} MB (targets < 30 s, < 2 GB)"
    )
    if not args.convergence:
        return
    # Samples scale with (1 / step)^4 (four joints): 2^(1/4) smaller doubles the density,
    # half the step is 16 times the density.
    runs = {"x2": run(args.pair, step / 2**0.25), "x16": run(args.pair, step / 2)}
    print(f"{'pair/side':16s} {'volume mm3':>11s} {'2x density':>11s} {'16x density':>12s}")
    worst = 0.0
    for key, vol in base["volumes_mm3"].items():
        row = [f"{key:16s}", f"{vol:11.0f}"]
        for name in ("x2", "x16"):
            change = 100 * (runs[name]["volumes_mm3"][key] - vol) / vol
            worst = max(worst, abs(change))
            row.append(f"{change:+10.3f}%")
        print(" ".join(row))
    secs = ", ".join(f"{k}: {v['seconds']:.1f} s" for k, v in runs.items())
    print(f"largest volume change {worst:.3f} % (target < 1 %); {secs}")


if __name__ == "__main__":
    main()

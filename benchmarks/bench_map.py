"""Mapping speed: single-frame ``map`` and ``map_batch``, on the seed pair and the Allegro pair,
each figure printed beside its target (issue 14).

Run: ``python benchmarks/bench_map.py [--repeats 5] [--pairs seed allegro]`` (builds or
reuses each pair's default artifact; kernels compile on first use, before any timing).

Targets on this project's machine (2 cores): single-frame mean at least 10,000 frames/s with
p99 at most 0.3 ms of CPU time, on both pairs; ``map_batch`` at least 100,000 frames/s on 2
cores and 50,000 on one. Single frames: the 801-frame motion, ``repeats`` times, each frame
timed by wall clock and by this thread's CPU clock. Batch: the 8000-frame motion, the
all-cores and one-core runs interleaved ``repeats`` times (medians), so that their ratio is
from one run on a noisy machine.

The side-by-side with dex-retargeting is ``benchmarks/bench_dex.py`` (optional).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, single_core, stats

single_core()

import numba  # noqa: E402
import numpy as np  # noqa: E402

from hhm_cli.evaluation.motion import tips_to_tips  # noqa: E402
from hhm_cli.io.batch import load_mapper  # noqa: E402

PAIRS = {
    "seed": "hands/paradigmatic_ubhand.yaml",
    "allegro": "hands/paradigmatic_allegro.yaml",
}
SINGLE_RATE = 10_000
SINGLE_P99_CPU_MS = 0.3
BATCH_TWO = 100_000
BATCH_ONE = 50_000


def _verdict(ok: bool) -> str:
    return "meets" if ok else "BELOW"


def single_frames(mapper, q: np.ndarray, repeats: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame wall and CPU seconds over ``repeats`` passes of the motion (a stream)."""
    wall, cpu = [], []
    for _ in range(repeats):
        mapper.reset()
        for row in q:
            w0, c0 = time.perf_counter(), time.thread_time()
            mapper.map(row)
            cpu.append(time.thread_time() - c0)
            wall.append(time.perf_counter() - w0)
    return np.array(wall), np.array(cpu)


def batch_rates(mapper, q: np.ndarray, repeats: int) -> dict[int, float]:
    """Median frames/s of ``map_batch`` with every core and with one, interleaved."""
    counts = (int(numba.config.NUMBA_NUM_THREADS), 1)
    times: dict[int, list[float]] = {c: [] for c in counts}
    saved = numba.config.NUMBA_NUM_THREADS
    try:
        for _ in range(repeats):
            for c in counts:
                numba.config.NUMBA_NUM_THREADS = c
                t0 = time.perf_counter()
                mapper.map_batch(q)
                times[c].append(time.perf_counter() - t0)
    finally:
        numba.config.NUMBA_NUM_THREADS = saved
    return {c: len(q) / float(np.median(t)) for c, t in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--pairs", nargs="+", default=list(PAIRS), choices=list(PAIRS))
    args = parser.parse_args()
    print(f"machine: {machine()}, {numba.config.NUMBA_NUM_THREADS} numba threads")
    print(f"command: python benchmarks/bench_map.py --repeats {args.repeats}")
    small, big = tips_to_tips(801).q, tips_to_tips(8000).q
    for name in args.pairs:
        mapper = load_mapper(pair_file=PAIRS[name])
        mapper.map_batch(small[:10])  # nothing below times a first call
        wall, cpu = single_frames(mapper, small, args.repeats)
        w, c = stats(wall), stats(cpu)
        rate = 1.0 / wall.mean()
        active = np.repeat(mapper.map_batch(small).k.max(axis=1) > 0, args.repeats)
        print(f"{name} ({PAIRS[name]}), single-frame map, 801 frames x {args.repeats}:")
        ok_rate, ok_p99 = rate >= SINGLE_RATE, c["p99_ms"] <= SINGLE_P99_CPU_MS
        print(f"  mean {rate:,.0f} frames/s (target >= {SINGLE_RATE:,}: {_verdict(ok_rate)})")
        print(
            f"  CPU p50 {c['median_ms']:.3f} ms, p99 {c['p99_ms']:.3f} ms "
            f"(target <= {SINGLE_P99_CPU_MS} ms: {_verdict(ok_p99)}), worst {c['max_ms']:.3f} ms"
        )
        print(
            f"  wall p50 {w['median_ms']:.3f} ms, p99 {w['p99_ms']:.3f} ms, "
            f"worst {w['max_ms']:.3f} ms"
        )
        print(
            f"  median CPU with every k = 0 {np.median(cpu[~active]) * 1e3:.4f} ms, in a band "
            f"or hull {np.median(cpu[active]) * 1e3:.4f} ms ({active.mean():.0%} of frames)"
        )
        rates = batch_rates(mapper, big, args.repeats)
        n_all = int(numba.config.NUMBA_NUM_THREADS)
        print(f"  map_batch, 8000-frame motion, medians of {args.repeats} interleaved runs:")
        if n_all > 1:
            ok = rates[n_all] >= BATCH_TWO
            print(
                f"    {n_all} threads {rates[n_all]:,.0f} frames/s "
                f"(target >= {BATCH_TWO:,} on 2 cores: {_verdict(ok)})"
            )
        print(
            f"    1 thread  {rates[1]:,.0f} frames/s (target >= {BATCH_ONE:,}: "
            f"{_verdict(rates[1] >= BATCH_ONE)}); ratio {rates[n_all] / rates[1]:.2f}"
        )


if __name__ == "__main__":
    main()

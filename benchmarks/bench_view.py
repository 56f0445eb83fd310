"""`hhm view` playback: does drawing keep up at 60 fps with the hulls shown (issue 16)?

Run: ``python benchmarks/bench_view.py [--fps 60] [--repeats 2]``. The seed pair's viewer plays
the authors' 801-frame motion once, one row per display frame (60 rows/s at 60 fps), with
every layer shown, while a headless Chromium is connected and drawing (so every update is
really sent to a browser; ``--no-browser`` plays to no client, to tell the viewer's own cost
from the software-rendering browser's, which shares the same cores). Prints frames shown
against frames due and the time each drawn frame took to compute and send (median, p99), with
the machine.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, stats

from hhm_cli.io.batch import load_mapper
from hhm_cli.view.browser import HeadlessBrowser
from hhm_cli.view.recording import load_recording
from hhm_cli.view.viewer import HandViewer

MOTION = Path(__file__).resolve().parent.parent / "tests" / "data" / "tips_to_tips_master.csv"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fps", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument(
        "--no-browser", action="store_true", help="Play with no browser connected (server only)."
    )
    args = ap.parse_args()
    mapper = load_mapper()
    recording = load_recording(MOTION, mapper)
    print(f"machine: {machine()}")
    print(f"motion: {MOTION.name}, {recording.frames} rows at {args.fps:g} rows/s, all layers")
    for r in range(args.repeats):
        viewer = HandViewer(mapper, port=0, recording=recording, fps=args.fps, rate_hz=args.fps)
        try:
            if args.no_browser:
                keep = viewer.run(threading.Event(), once=True)
            else:
                with HeadlessBrowser(viewer.url):
                    deadline = time.monotonic() + 60
                    while not viewer.server.get_clients() and time.monotonic() < deadline:
                        time.sleep(0.1)
                    if not viewer.server.get_clients():
                        sys.exit("the browser did not connect")
                    time.sleep(2.0)
                    keep = viewer.run(threading.Event(), once=True)
            summary = keep.summary(time.monotonic())
        finally:
            viewer.stop()
        s = stats(keep.draw_s)
        print(
            f"run {r + 1}: {summary}; draw median {s['median_ms']:.2f} ms, "
            f"p99 {s['p99_ms']:.2f} ms, max {s['max_ms']:.2f} ms (budget {1e3 / args.fps:.1f} ms)"
        )


if __name__ == "__main__":
    main()

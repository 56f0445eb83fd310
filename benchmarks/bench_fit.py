"""Keypoint fit + map, single frames (issue 13: at least 1,500 frames/s on this machine).

Run: ``python benchmarks/bench_fit.py [--repeats 3] [--layout mediapipe|openxr] [--smooth]
[--recording KEYPOINTS.npy]``.
With ``--smooth`` the same frames with 2 mm noise are also fitted plain and smoothed
(``--smooth 2``), interleaved repeat by repeat, and the two compared as a ratio. The
keypoints are the seed pair's master on the 801-frame motion (clipped into its limits), by
its forward kinematics, moved by one random rigid transform; each frame is fitted
(warm-started from the previous one, as a stream) and mapped. With ``--recording`` (a real
person's (T, 21, 3) MediaPipe keypoints in metres, such as ../shared/recordings/geort/
human_alex.npy) those frames instead, fitted by the default fit and by ``--fit exact``,
interleaved repeat by repeat and compared as a ratio.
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
from scipy.spatial.transform import Rotation  # noqa: E402

from hhm_cli.evaluation.motion import tips_to_tips  # noqa: E402
from hhm_cli.fitting.fit import FitOptions, KeypointFitter, model_points  # noqa: E402
from hhm_cli.fitting.layouts import LAYOUTS, ROLES  # noqa: E402
from hhm_cli.fitting.tracking import Smoothing  # noqa: E402
from hhm_cli.io.batch import load_mapper  # noqa: E402

TARGET = 1500


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--layout", default="mediapipe", choices=list(LAYOUTS))
    parser.add_argument("--smooth", action="store_true", help="also time --smooth 2")
    parser.add_argument("--recording", type=Path, help="a person's MediaPipe keypoints (.npy)")
    args = parser.parse_args()
    mapper = load_mapper()
    master, layout = mapper.master, LAYOUTS[args.layout]
    q = np.clip(tips_to_tips(801).q, master.lower_rad, master.upper_rad)
    rot = Rotation.random(random_state=np.random.default_rng(0)).as_matrix()
    frames = []
    for row in q:
        pts = {layout.wrist: np.zeros(3)}
        for role in ROLES:
            points = model_points(master.finger(role), row[master.slices[role]])
            pts.update(zip(layout.fingers[role][-len(points) :], points))
        frames.append(np.array([pts.get(n, np.zeros(3)) for n in layout.names]) @ rot.T)
    runs = {"plain": (KeypointFitter(master, layout), frames)}
    if args.recording is not None:
        layout = LAYOUTS["mediapipe"]
        frames = list(np.load(args.recording).astype(float))
        runs = {
            "person fit": (KeypointFitter(master, layout), frames),
            "exact fit": (KeypointFitter(master, layout, options=FitOptions.exact()), frames),
        }
    if args.smooth:
        noisy = [f + np.random.default_rng(1).normal(0.0, 0.002, f.shape) for f in frames]
        runs["plain, noisy"] = (KeypointFitter(master, layout), noisy)
        runs["smoothed, noisy"] = (
            KeypointFitter(master, layout, smoothing=Smoothing(0.002)),
            noisy,
        )
    times: dict[str, list[float]] = {label: [] for label in runs}
    for fitter, kps in runs.values():  # compile (or load) every step before timing
        for kp in kps[:3]:
            fitter.fit(kp)
    for _ in range(args.repeats):
        for label, (fitter, kps) in runs.items():
            fitter.reset()
            mapper.reset()
            for kp in kps:
                t0 = time.perf_counter()
                mapper.map(fitter.fit(kp).q)
                times[label].append(time.perf_counter() - t0)
    print(f"machine: {machine()}")
    smooth = " --smooth" if args.smooth else ""
    smooth += f" --recording {args.recording}" if args.recording is not None else ""
    print(
        f"command: python benchmarks/bench_fit.py --repeats {args.repeats} --layout "
        f"{args.layout}{smooth}"
    )
    rates = {}
    for label, t in times.items():
        s = stats(np.array(t))
        rates[label] = rate = 1.0 / np.mean(t)
        verdict = "meets" if rate >= TARGET else "BELOW"
        print(
            f"fit + map ({label}), {len(frames)} frames x {args.repeats}: mean {rate:,.0f} "
            "frames/s "
            f"(target >= {TARGET:,}: {verdict}), p50 {s['median_ms']:.3f} ms, p99 "
            f"{s['p99_ms']:.3f} ms"
        )
    if args.recording is not None:
        ratio = rates["person fit"] / rates["exact fit"]
        print(f"person / exact fit: {ratio:.2f}x the frame rate")
    if args.smooth:
        ratio = rates["smoothed, noisy"] / rates["plain, noisy"]
        print(f"smoothed / plain on the noisy frames: {ratio:.2f}x the frame rate")


if __name__ == "__main__":
    main()

"""Regenerate docs/keypoints.md's smoothing tables: the keypoint fit's smoothing at several
joint accelerations, on the generated pinch motions it was chosen on and on motions it was not.

    python scripts/smoothing_table.py [--accel 0 2 5 10 20] [--only dev|judged]

Keypoints come from the master's FK (MediaPipe layout), with 2 mm Gaussian noise on every
coordinate (noise seeds 1-2, the authors' motion 1-3), fitted as a stream and mapped on the seed
pair. Columns: the slave's thumb-finger gap at each contact row (mm), the largest slave step
over that of the noise-free joints mapped, and the 99th percentile of the fitted master joints'
error (rad). Accel 0 is the fit frame by frame.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from hhm_cli.build.builder import ensure_artifact
from hhm_cli.evaluation.metrics import tip_distance_m
from hhm_cli.evaluation.motion import Motion, pinch_motion, tips_to_tips
from hhm_cli.fitting.fit import KeypointFitter
from hhm_cli.fitting.layouts import LAYOUTS
from hhm_cli.fitting.tracking import Smoothing
from hhm_cli.mapping.mapper import HybridMapper

PAIR = "hands/paradigmatic_ubhand.yaml"
NOISE_M = 0.002


def run(mapper, motion: Motion, accel: float, rate_hz: float, seed: int):
    master, layout = mapper.master, LAYOUTS["mediapipe"]
    maker = KeypointFitter(master, layout)
    clean = np.array([maker.keypoints_of(q) for q in motion.q])
    noisy = clean + np.random.default_rng(seed).normal(0.0, NOISE_M, clean.shape)
    smoothing = Smoothing(NOISE_M, accel, rate_hz) if accel > 0 else None
    fitter = KeypointFitter(master, layout, smoothing=smoothing)
    fitted = np.array([fitter.fit(f, i).q for i, f in enumerate(noisy)])
    mapper.reset()
    out = mapper.map_batch(fitted).q_slave
    mapper.reset()
    noise_free = mapper.map_batch(motion.q).q_slave
    ratio = np.abs(np.diff(out, axis=0)).max() / np.abs(np.diff(noise_free, axis=0)).max()
    gaps = [
        tip_distance_m(mapper.slave, out[r : r + 1], motion.fingers_at(n)[0])[0] * 1e3
        for n, r in enumerate(motion.contact_rows)
    ]
    truth = np.clip(motion.q, master.lower_rad, master.upper_rad)
    return gaps, ratio, float(np.percentile(np.abs(fitted - truth), 99))


def every(motion: Motion, step: int) -> Motion:
    return dataclasses.replace(
        motion,
        q=motion.q[::step],
        pair=motion.pair[::step],
        contact_rows=tuple(r // step for r in motion.contact_rows),
    )


def pinch_rows(mapper, accels, seeds, frames, label):
    motions = [pinch_motion(mapper.master, np.random.default_rng(s), frames=frames) for s in seeds]
    print(f"\n{label}: pinch_motion seeds {seeds[0]}-{seeds[-1]}, {frames} frames at 60 Hz")
    print("| accel (rad/s^2) | gap median / max (mm) | step ratio median / max | p99 error (rad) |")
    print("|---|---|---|---|")
    for a in accels:
        gaps, ratios, errors = [], [], []
        for motion in motions:
            for seed in (1, 2):
                g, r, e = run(mapper, motion, a, 60.0, seed)
                gaps += g
                ratios.append(r)
                errors.append(e)
        name = "off" if a == 0 else f"{a:g}"
        print(
            f"| {name} | {np.median(gaps):.2f} / {np.max(gaps):.2f} | {np.median(ratios):.2f} / "
            f"{np.max(ratios):.2f} | {np.median(errors):.3f} |",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--accel", type=float, nargs="+", default=[0, 2, 5, 10, 20])
    parser.add_argument("--only", choices=("dev", "judged"))
    args = parser.parse_args()
    mapper = HybridMapper.from_files(ensure_artifact(PAIR).path, PAIR)
    if args.only != "judged":
        pinch_rows(mapper, args.accel, range(9001, 9011), 401, "chosen on")
        pinch_rows(mapper, args.accel, range(9011, 9021), 101, "chosen on")
    if args.only == "dev":
        return
    pinch_rows(mapper, args.accel, range(9101, 9111), 401, "judged")
    pinch_rows(mapper, args.accel, range(9111, 9121), 101, "judged")
    authors = tips_to_tips(801)
    print("\njudged: the authors' motion (as recorded, beyond the master limits at rows 500/700)")
    print(
        "| rate | accel (rad/s^2) | noise seed | gaps at rows 100/300/500/700 (mm) | step ratio |"
    )
    print("|---|---|---|---|---|")
    for rate, motion in ((60.0, authors), (30.0, every(authors, 2))):
        for a in args.accel:
            for seed in (1, 2, 3):
                g, r, _ = run(mapper, motion, a, rate, seed)
                name = "off" if a == 0 else f"{a:g}"
                gaps = " / ".join(f"{x:.2f}" for x in g)
                print(f"| {rate:g} Hz | {name} | {seed} | {gaps} | {r:.2f} |", flush=True)


if __name__ == "__main__":
    main()

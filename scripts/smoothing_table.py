"""Regenerate docs/keypoints.md's smoothing tables: the keypoint fit's smoothing at several
joint accelerations (touch rule off, as it was chosen), then the touch rule off and on at the
default acceleration, on the generated pinch motions they were chosen on and on motions they
were not.

    python scripts/smoothing_table.py [--accel 0 2 5 10 20] [--only dev|judged]

Keypoints come from the master's FK (MediaPipe layout), with 2 mm Gaussian noise on every
coordinate (noise seeds 1-2, the authors' motion 1-3), fitted as a stream and mapped on the seed
pair. Columns: the slave's thumb-finger gap at each contact row (mm), the largest slave step
over that of the noise-free joints mapped, the 99th percentile of the fitted master joints'
error (rad), and (touch tables) the median of the slave thumb-finger distance minus the
noise-free output's where the master's tips are 5-20 mm apart (mm; negative: drawn together).
Accel 0 is the fit frame by frame.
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
from hhm_cli.fitting.tracking import ACCEL_RAD_S2, Smoothing
from hhm_cli.mapping.mapper import HybridMapper

PAIR = "hands/paradigmatic_ubhand.yaml"
NOISE_M = 0.002


def run(mapper, motion: Motion, accel: float, rate_hz: float, seed: int, touch: bool = False):
    master, layout = mapper.master, LAYOUTS["mediapipe"]
    maker = KeypointFitter(master, layout)
    clean = np.array([maker.keypoints_of(q) for q in motion.q])
    noisy = clean + np.random.default_rng(seed).normal(0.0, NOISE_M, clean.shape)
    smoothing = Smoothing(NOISE_M, accel, rate_hz, touch) if accel > 0 else None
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
    d_master = np.array(
        [tip_distance_m(master, motion.q[i : i + 1], f)[0] for i, f in enumerate(motion.pair)]
    )
    d_out = np.array(
        [tip_distance_m(mapper.slave, out[i : i + 1], f)[0] for i, f in enumerate(motion.pair)]
    )
    d_free = np.array(
        [
            tip_distance_m(mapper.slave, noise_free[i : i + 1], f)[0]
            for i, f in enumerate(motion.pair)
        ]
    )
    band = (d_master > 0.005) & (d_master < 0.02)
    shift = float(np.median((d_out - d_free)[band])) * 1e3
    return gaps, ratio, float(np.percentile(np.abs(fitted - truth), 99)), shift


def every(motion: Motion, step: int) -> Motion:
    return dataclasses.replace(
        motion,
        q=motion.q[::step],
        pair=motion.pair[::step],
        contact_rows=tuple(r // step for r in motion.contact_rows),
    )


def pinch_rows(mapper, settings, seeds, frames, label):
    """``settings``: (accel, touch) pairs, one row each."""
    motions = [pinch_motion(mapper.master, np.random.default_rng(s), frames=frames) for s in seeds]
    print(f"\n{label}: pinch_motion seeds {seeds[0]}-{seeds[-1]}, {frames} frames at 60 Hz")
    print(
        "| accel (rad/s^2) | touch | gap median / max (mm) | step ratio median / max "
        "| p99 error (rad) | shift (mm) |"
    )
    print("|---|---|---|---|---|---|")
    for a, touch in settings:
        gaps, ratios, errors, shifts = [], [], [], []
        for motion in motions:
            for seed in (1, 2):
                g, r, e, d = run(mapper, motion, a, 60.0, seed, touch)
                gaps += g
                ratios.append(r)
                errors.append(e)
                shifts.append(d)
        name = "off" if a == 0 else f"{a:g}"
        print(
            f"| {name} | {'on' if touch else 'off'} | {np.median(gaps):.2f} / {np.max(gaps):.2f} | "
            f"{np.median(ratios):.2f} / {np.max(ratios):.2f} | {np.median(errors):.3f} | "
            f"{np.median(shifts):.2f} |",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--accel", type=float, nargs="+", default=[0, 2, 5, 10, 20])
    parser.add_argument("--only", choices=("dev", "judged"))
    args = parser.parse_args()
    mapper = HybridMapper.from_files(ensure_artifact(PAIR).path, PAIR)
    accels = [(a, False) for a in args.accel]
    touch = [(ACCEL_RAD_S2, False), (ACCEL_RAD_S2, True)]
    if args.only != "judged":
        pinch_rows(mapper, accels + touch[1:], range(9001, 9011), 401, "chosen on")
        pinch_rows(mapper, accels + touch[1:], range(9011, 9021), 101, "chosen on")
    if args.only == "dev":
        return
    pinch_rows(mapper, [(0.0, False), *touch], range(9101, 9111), 401, "judged")
    pinch_rows(mapper, [(0.0, False), *touch], range(9111, 9121), 101, "judged")
    authors = tips_to_tips(801)
    print("\njudged: the authors' motion (as recorded, beyond the master limits at rows 500/700)")
    print(
        "| rate | accel | touch | seed | gaps at rows 100/300/500/700 (mm) | step ratio "
        "| shift (mm) |"
    )
    print("|---|---|---|---|---|---|---|")
    for rate, motion in ((60.0, authors), (30.0, every(authors, 2))):
        for a, on in [(0.0, False), *touch]:
            for seed in (1, 2, 3):
                g, r, _, d = run(mapper, motion, a, rate, seed, on)
                name = "off" if a == 0 else f"{a:g}"
                gaps = " / ".join(f"{x:.2f}" for x in g)
                print(
                    f"| {rate:g} Hz | {name} | {'on' if on else 'off'} | {seed} | {gaps} | "
                    f"{r:.2f} | {d:.2f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()

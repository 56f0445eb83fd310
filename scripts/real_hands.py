"""Issue 30's must-show bounds on recordings of real people (``../shared/recordings``).

    python scripts/real_hands.py [--recording NAME]... [--pair P]... [--rate 30]

Per recording and pair, with the defaults a new user gets (``KeypointFitter`` as
``hhm map --input keypoints`` builds it):

- **approaches**: per thumb-finger pair, each run of frames where the person's tips are at most
  20 mm apart; at the run's closest frame the slave's tips by the slave's own forward
  kinematics, against the person's gap + 5 mm;
- **steps**: the largest slave joint step between consecutive frames of the recording taken at
  ``--rate`` Hz (every n-th distinct frame);
- the fit: frames with a joint held at a master limit, the median worst residual.

The recordings are read from ``../shared`` (some are CC BY-NC: never copied into the
repository); the webcam video is tracked once with ``hhm track`` into ``cache/``. This is a
development script, not a test: the glove and Leap pinch-57fps recordings chose the fit's
numbers (docs/keypoints.md), the others judge them. ``--fit exact`` measures the fit before.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "recordings"
TIPS = {"index": 8, "middle": 12, "ring": 16, "little": 20}
WEBXR_TO_MP = [0, 1, 2, 3, 4, 6, 7, 8, 9, 11, 12, 13, 14, 16, 17, 18, 19, 21, 22, 23, 24]
"""WebXR's 25 joints (metacarpals kept for the thumb only) onto MediaPipe's 21."""


@dataclass(frozen=True)
class Recording:
    name: str
    points_m: np.ndarray
    """(T, 21, 3) MediaPipe order, metres."""
    rate_hz: float
    side: str


def _distinct(points: np.ndarray) -> np.ndarray:
    keep = np.ones(len(points), dtype=bool)
    keep[1:] = np.abs(np.diff(points, axis=0)).reshape(len(points) - 1, -1).max(axis=1) > 0
    return points[keep]


def load_recordings() -> dict[str, Recording]:
    out = {}
    glove = SHARED / "geort" / "human_alex.npy"
    if glove.exists():
        out["glove"] = Recording("glove", _distinct(np.load(glove)), 30.0, "right")
    quest = SHARED / "quest3_hts" / "hts_left.npy"
    if quest.exists():
        out["quest_left"] = Recording(
            "quest_left", _distinct(np.load(quest).astype(float)), 80.0, "left"
        )
    for stem in ("pinch-57fps", "pinch", "grab"):
        f = SHARED / "leapjs" / f"leapjs_{stem}.npz"
        if f.exists():
            z = np.load(f)
            pts = z["keypoints21_m"].astype(float)
            if np.isnan(pts).any():  # no wrist in this format's frames: not fitted here
                continue
            stamps = z["timestamp_us"].astype(float)
            rate = 1e6 / np.median(np.diff(stamps))
            out[f"leap_{stem}"] = Recording(f"leap_{stem}", pts, float(rate), "right")
    for side in ("right", "left"):
        f = SHARED / "handy_js" / f"handy_poses_{side}_webxr25_m.npy"
        if f.exists():
            pts = np.load(f)[:, WEBXR_TO_MP]
            out[f"handy_{side}"] = Recording(f"handy_{side}", pts, 1.0, side)
    cam = ROOT / "cache" / "webcam_keypoints.npy"
    video = SHARED / "webcam_video" / "human_hand_video.mp4"
    if not cam.exists() and video.exists():  # hhm track, once (about 50 s)
        import io

        from hhm_cli.io.track import track

        sink = io.StringIO()
        track(str(video), sink)
        rows = [line.split(",")[1:] for line in sink.getvalue().splitlines()[1:]]
        np.save(cam, np.array(rows, dtype=float).reshape(-1, 21, 3))
    if cam.exists():
        out["webcam"] = Recording("webcam", np.load(cam), 30.0, "right")
    return out


STEP_BOUND_RAD = 0.5
CHAINS = ([1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 11, 12], [13, 14, 15, 16], [17, 18, 19, 20])


def person_steps_rad(points: np.ndarray) -> np.ndarray:
    """Per frame step, the largest change of any angle between consecutive bones of the
    person's own keypoints (wrist to tip, per finger): how fast the person's joints moved,
    measured without any model. Where it is above the bound, no faithful mapping is below."""
    angles = []
    for chain in CHAINS:
        bones = np.diff(points[:, [0, *chain]], axis=1)
        bones /= np.linalg.norm(bones, axis=2, keepdims=True)
        cos = np.clip((bones[:, :-1] * bones[:, 1:]).sum(axis=2), -1.0, 1.0)
        angles.append(np.arccos(cos))
    a = np.concatenate(angles, axis=1)
    return np.abs(np.diff(a, axis=0)).max(axis=1) if len(a) > 1 else np.zeros(1)


def human_gaps_mm(points: np.ndarray) -> dict[str, np.ndarray]:
    return {f: np.linalg.norm(points[:, 4] - points[:, i], axis=1) * 1e3 for f, i in TIPS.items()}


def approaches(gap_mm: np.ndarray, within_mm: float = 20.0) -> list[int]:
    """The closest frame of each run of frames at most ``within_mm`` apart."""
    close = gap_mm <= within_mm
    out, i = [], 0
    while i < len(gap_mm):
        if close[i]:
            j = i
            while j < len(gap_mm) and close[j]:
                j += 1
            out.append(i + int(np.argmin(gap_mm[i:j])))
            i = j
        else:
            i += 1
    return out


def run(rec: Recording, pair_file: Path, args) -> dict:
    from hhm_cli.build.builder import ensure_artifact
    from hhm_cli.fitting.fit import KeypointFitter
    from hhm_cli.fitting.layouts import LAYOUTS
    from hhm_cli.mapping.mapper import HybridMapper

    built = ensure_artifact(pair_file)
    mapper = HybridMapper.from_files(built.path, pair_file)
    points = rec.points_m
    if args.rate and rec.rate_hz > args.rate * 1.5:
        points = points[:: round(rec.rate_hz / args.rate)]
    from hhm_cli.fitting.contact import ContactRule
    from hhm_cli.fitting.fit import FitOptions

    if args.fit == "exact":
        options = FitOptions.exact()
    else:
        contact = (
            ContactRule(args.full_mm * 1e-3, args.free_mm * 1e-3) if args.full_mm >= 0 else None
        )
        options = FitOptions(proportions=args.proportions, contact=contact, side=rec.side)
    if args.fit == "exact":
        options = FitOptions(proportions="observed", contact=None, side=rec.side)
    if args.contact and args.fit != "exact":
        options = replace(options, into_regions=True)
    regions = mapper.master_contact_regions()
    fitter = KeypointFitter(
        mapper.master, LAYOUTS["mediapipe"], 1.0, options=options, contact_regions=regions
    )
    q_master, q_slave, held, worst_res = [], [], 0, []
    t0 = time.perf_counter()
    for i, p in enumerate(points):
        fitted = fitter.fit(p, frame=i)
        held += bool(fitted.excursions)
        worst_res.append(max(fitted.residual_m.values()))
        q_master.append(fitted.q)
        q_slave.append(mapper.map(fitted.q).q_slave)
    elapsed = time.perf_counter() - t0
    q_master, q_slave = np.array(q_master), np.array(q_slave)
    human = human_gaps_mm(points)
    master_kin, slave_kin = mapper.master, mapper.slave
    rows = []
    for s_role, m_role in mapper.pair.finger_map.items():
        if s_role == "thumb" or m_role not in human:
            continue
        for f in approaches(human[m_role]):
            st = slave_kin.finger("thumb").tip_pose(q_slave[f][slave_kin.slices["thumb"]])[1]
            sf = slave_kin.finger(s_role).tip_pose(q_slave[f][slave_kin.slices[s_role]])[1]
            mt = master_kin.finger("thumb").tip_pose(q_master[f][master_kin.slices["thumb"]])[1]
            mf = master_kin.finger(m_role).tip_pose(q_master[f][master_kin.slices[m_role]])[1]
            rows.append(
                (
                    m_role,
                    f,
                    float(human[m_role][f]),
                    float(np.linalg.norm(mt - mf) * 1e3),
                    float(np.linalg.norm(st - sf) * 1e3),
                )
            )
    steps = np.abs(np.diff(q_slave, axis=0)).max(axis=1) if len(q_slave) > 1 else np.zeros(1)
    person = person_steps_rad(points)
    fails = [r for r in rows if r[4] > r[2] + 5.0]
    return {
        "frames": len(points),
        "held_frames": held,
        "median_worst_residual_mm": float(np.median(worst_res) * 1e3),
        "approaches": len(rows),
        "fails": len(fails),
        "worst_excess_mm": max((r[4] - r[2] for r in rows), default=0.0),
        "max_step_rad": float(steps.max()),
        "steps_over_half_rad": int((steps > STEP_BOUND_RAD).sum()),
        "person_steps_over_half_rad": int((person > STEP_BOUND_RAD).sum()),
        "steps_over_half_rad_where_person_under_quarter": int(
            ((steps > STEP_BOUND_RAD) & (person < STEP_BOUND_RAD / 2)).sum()
        ),
        "ms_per_frame": elapsed / len(points) * 1e3,
        "rows": rows,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recording", action="append")
    parser.add_argument("--pair", action="append")
    parser.add_argument("--rate", type=float, default=30.0)
    parser.add_argument("--rows", action="store_true", help="print every approach")
    parser.add_argument("--fit", choices=("exact", "default"), default="default")
    parser.add_argument("--proportions", default="model")
    parser.add_argument("--full-mm", type=float, default=30.0)
    parser.add_argument("--free-mm", type=float, default=60.0)
    parser.add_argument("--json", type=Path)
    parser.add_argument(
        "--contact", action="store_true", help="--fit contact: contacts moved into the hulls H"
    )
    args = parser.parse_args()
    recs = load_recordings()
    names = args.recording or list(recs)
    pairs = args.pair or [
        "paradigmatic_ubhand",
        "paradigmatic_allegro",
        "paradigmatic_ability_fitted",
    ]
    results = {}
    for name in names:
        for pair in pairs:
            r = run(recs[name], ROOT / "hands" / f"{pair}.yaml", args)
            results[f"{name}/{pair}"] = r
            print(
                f"{name:18s} {pair:24s} frames {r['frames']:5d} held {r['held_frames']:5d} "
                f"res {r['median_worst_residual_mm']:5.1f} mm  approaches {r['approaches']:3d} "
                f"fail {r['fails']:3d} worst +{r['worst_excess_mm']:6.1f} mm  "
                f"step {r['max_step_rad']:.2f} rad, >0.5: {r['steps_over_half_rad']} "
                f"(person {r['person_steps_over_half_rad']}; "
                f"where person <0.25: {r['steps_over_half_rad_where_person_under_quarter']})  "
                f"{r['ms_per_frame']:.3f} ms"
            )
            if args.rows:
                for row in r["rows"]:
                    human, master, slave = row[2:]
                    print(
                        f"    {row[0]} {row[1]}  human {human:.1f} master {master:.1f} "
                        f"slave {slave:.1f}"
                    )
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()

"""Issue 11's must-show bounds, measured per pair: the rows of docs/mapping.md's "Every
shipped slave" table.

    python scripts/slave_table.py [--pair P]... [--seed 5000 --count 30] [--tripod-seed 5100
    --tripod-count 20]

Per pair, on generated pinches (``hhm evaluate pinches``: single pinches and tripods, the seeds
given) and on the tips-to-tips motion (``hhm motion tips-to-tips``, 801 frames):

- the contact gap by the slave's forward kinematics (a tripod: how far the slave's gap is from
  the master's), the worst and how many above 1 mm;
- the step ratio: the largest slave joint step of a frame over the largest master joint step
  of that frame, the worst and how many motions above 5x;
- on the tips-to-tips motion also its contact rows' gaps, the largest |q - joint map| where
  every k = 0, and the largest stream-batch difference.

Nothing here is tuned: the seeds given are the judged ones (docs/mapping.md says which seeds
chose each pair's settings). Several minutes per pair on this project's machine.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hhm_cli.build.builder import ensure_artifact
from hhm_cli.evaluation.motion import tips_to_tips
from hhm_cli.evaluation.pinches import evaluate_pinches
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.model.pair_file import load_pair

ROOT = Path(__file__).resolve().parent.parent
PAIRS = ("ubhand", "allegro", "ability_fitted", "g1_dex3", "shadow")
CONTACTS = {"index": 100, "middle": 300, "ring": 500, "little": 700}
"""The tips-to-tips motion's contact rows, per master finger."""
STEP_BOUND, GAP_BOUND_MM = 5.0, 1.0


def step_ratio(q_master: np.ndarray, q_slave: np.ndarray) -> float:
    """Largest slave joint step over the largest master joint step, per frame, at most."""
    dm = np.abs(np.diff(q_master, axis=0)).max(axis=1)
    ds = np.abs(np.diff(q_slave, axis=0)).max(axis=1)
    moving = dm > 1e-9
    return float((ds[moving] / dm[moving]).max())


def _tip(mapper: HybridMapper, q_slave: np.ndarray, role: str) -> np.ndarray:
    kin = mapper.slave
    return kin.finger(role).tip_pose(q_slave[kin.slices[role]])[1]


def tips_to_tips_row(mapper: HybridMapper) -> dict[str, object]:
    motion = tips_to_tips(801)
    batch = mapper.map_batch(motion.q)
    mapper.reset()
    stream = np.array([mapper.map(q).q_slave for q in motion.q])
    mapper.reset()
    apart = (batch.k == 0.0).all(axis=1)
    off_map = 0.0
    if apart.any():
        joint = mapper.joint_map.apply_clamped(motion.q[apart])
        off_map = float(np.abs(batch.q_slave[apart] - joint).max())
    gaps = {}
    for s_role, m_role in mapper.pair.finger_map.items():
        if s_role == "thumb" or m_role not in CONTACTS:
            continue
        q = batch.q_slave[CONTACTS[m_role]]
        tips = [_tip(mapper, q, role) for role in ("thumb", s_role)]
        paired = s_role in mapper.pair_fingers
        gaps[s_role] = (float(np.linalg.norm(tips[0] - tips[1]) * 1e3), paired)
    return {
        "step": step_ratio(motion.q, batch.q_slave),
        "gaps": gaps,
        "k0_frames": int(apart.sum()),
        "off_joint_map": off_map,
        "stream_batch": float(np.abs(stream - batch.q_slave).max()),
    }


def generated_row(mapper: HybridMapper, seed: int, count: int, kind: str) -> str:
    out = evaluate_pinches(mapper, list(range(seed, seed + count)), kind=kind)
    ratio = np.array([o.worst_step_ratio for o in out])
    off = np.array([abs(o.gap_mm - o.master_gap_mm) if kind != "pinch" else o.gap_mm for o in out])
    return (
        f"gap {off.max():.3f} mm ({int((off > GAP_BOUND_MM).sum())} > 1), step {ratio.max():.2f}x "
        f"(median {np.median(ratio):.2f}, {int((ratio > STEP_BOUND).sum())} of {count} > 5x)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pair", type=Path, action="append")
    ap.add_argument("--seed", type=int, default=5000)
    ap.add_argument("--count", type=int, default=30)
    ap.add_argument("--tripod-seed", type=int, default=5100)
    ap.add_argument("--tripod-count", type=int, default=20)
    args = ap.parse_args()
    pairs = args.pair or [ROOT / "hands" / f"paradigmatic_{p}.yaml" for p in PAIRS]
    for path in pairs:
        mapper = HybridMapper(ensure_artifact(path).artifact, load_pair(path))
        t2t = tips_to_tips_row(mapper)
        gaps = ", ".join(
            f"{r} {g:.3f}" + ("" if paired else " (left out)")
            for r, (g, paired) in t2t["gaps"].items()
        )
        print(f"## {path.name}")
        print(
            f"  tips-to-tips: step {t2t['step']:.2f}x; gaps (mm) {gaps}; k = 0 on "
            f"{t2t['k0_frames']} frames, off the joint map {t2t['off_joint_map']:.1e} rad; "
            f"stream - batch {t2t['stream_batch']:.1e} rad"
        )
        pinch = generated_row(mapper, args.seed, args.count, "pinch")
        print(f"  pinches {args.seed}-{args.seed + args.count - 1}: {pinch}")
        if args.tripod_count and len(mapper.pair_fingers) > 1:
            tri = generated_row(mapper, args.tripod_seed, args.tripod_count, "tripod")
            last = args.tripod_seed + args.tripod_count - 1
            print(f"  tripods {args.tripod_seed}-{last}: {tri}", flush=True)


if __name__ == "__main__":
    main()

"""Regenerate a row of docs/mapping.md's "Step floor" table: a pair at a given s and master
margin, on the authors' motion (frames with every k = 0, gaps at the contact rows) and on
generated pinches (the step floors of hhm_cli/evaluation/step_floor.py and the ratio hhm
reaches).

    python scripts/step_floor_table.py --scale 1.2 --margin 13
    python scripts/step_floor_table.py --scale 1.2 --margin 13 --thumb-from FITTED.yaml

``--thumb-from`` takes the slave thumb's joint map from another pair file (for instance one
written by ``hhm pair init hands/paradigmatic.yaml hands/ubhand.yaml -o FITTED.yaml``), the
rest from ``--pair``. About 6 s a generated motion on this project's machine.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import yaml

from hhm_cli.build.builder import ensure_artifact
from hhm_cli.evaluation.motion import tips_to_tips
from hhm_cli.evaluation.pinches import evaluate_pinches
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, load_pair

CONTACTS = ((100, "index"), (300, "middle"), (500, "ring"), (700, "little"))


def variant(pair_file: Path, scale: float, margin: float, thumb_from: Path | None, out: Path):
    """The pair file with s, the margin and (optionally) the thumb map replaced."""
    doc = yaml.safe_load(pair_file.read_text(encoding="utf-8"))
    for key in ("master", "slave"):
        doc[key] = str((pair_file.parent / doc[key]).resolve())
    doc["name"] = f"{doc['name']}_s{scale}_m{margin}" + ("_thumbfit" if thumb_from else "")
    doc.setdefault("build", {}).update(scale=scale, master_limit_margin=margin)
    if thumb_from is not None:
        other = yaml.safe_load(thumb_from.read_text(encoding="utf-8"))
        if other.get("angle_unit", "rad") != doc.get("angle_unit", "rad"):
            raise SystemExit(f"{thumb_from}: angle_unit differs from {pair_file}'s")
        for joint, entry in other["joint_map"].items():
            if str(joint).startswith("thumb"):
                doc["joint_map"][joint] = entry
    out.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pair", type=Path, default=DEFAULT_PAIR_FILE)
    ap.add_argument("--scale", type=float, required=True)
    ap.add_argument("--margin", type=float, required=True, help="master margin, degrees")
    ap.add_argument("--thumb-from", type=Path, default=None)
    ap.add_argument("--seed", type=int, default=3000)
    ap.add_argument("--count", type=int, default=50)
    ap.add_argument(
        "--reach-slack-mm", type=float, default=0.1, help="paper's floor: how far off its target"
    )
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = variant(args.pair, args.scale, args.margin, args.thumb_from, Path(tmp) / "p.yaml")
        artifact = ensure_artifact(path)
        mapper = HybridMapper(artifact.artifact, load_pair(path))
    batch = mapper.map_batch(tips_to_tips().q)
    free = int((batch.k.max(axis=1) == 0).sum())
    cols, gaps = mapper.slave.slices, []
    for row, finger in CONTACTS:
        thumb = mapper.slave.finger("thumb").tip_pose(batch.q_slave[row, cols["thumb"]])[1]
        tip = mapper.slave.finger(finger).tip_pose(batch.q_slave[row, cols[finger]])[1]
        gaps.append(np.linalg.norm(thumb - tip) * 1e3)
    seeds = list(range(args.seed, args.seed + args.count))
    print(
        f"authors' motion: k = 0 on {free} of {len(batch.k)} frames "
        f"({100 * free / len(batch.k):.1f} %), k at rows 100-700 "
        f"{' / '.join(f'{batch.k[r].max():.2f}' for r, _ in CONTACTS)}, gaps "
        f"{' / '.join(f'{g:.3f}' for g in gaps)} mm"
    )
    if not seeds:
        return
    outcomes = evaluate_pinches(mapper, seeds, floor=True, reach_slack_m=args.reach_slack_mm * 1e-3)
    any_floor = np.array([o.floor.any_ratio for o in outcomes])
    paper = np.array([max(o.floor.paper_ratios.values(), default=0.0) for o in outcomes])
    finger = np.array([o.floor.paper_ratios.get(o.floor.finger, 0.0) for o in outcomes])
    reached = np.array([o.worst_step_ratio for o in outcomes])

    def col(v: np.ndarray) -> str:
        return f"{v.max():.2f}, {int((v > 5).sum())}"

    print(
        "| s, margin, thumb map | authors' k = 0 frames | authors' gaps (mm) | floor: any mapping"
        " | the paper's hybrid | its finger alone | hhm reaches |"
    )
    print(
        f"| {args.scale}, {args.margin:g}°, {'fitted' if args.thumb_from else 'file'} "
        f"| {free} of {len(batch.k)} ({100 * free / len(batch.k):.1f} %) "
        f"| {' / '.join(f'{g:.3f}' for g in gaps)} | {col(any_floor)} | {col(paper)} "
        f"| {col(finger)} | {col(reached)} |"
    )
    print(f"(worst ratio, motions above 5x, over seeds {seeds[0]}-{seeds[-1]})")
    above = [f"{o.seed} {o.floor.finger} {r:.2f}" for o, r in zip(outcomes, finger) if r > 5]
    print("finger floors above 5x:", "; ".join(above) or "none")


if __name__ == "__main__":
    main()

"""Regenerate docs/mapping.md's "Position priority" table: the seed pair as shipped, mapped
with the weighted and the strict IK, on the authors' motion and on 20 generated pinches
(seeds 1000-1019, which chose no parameter).

    python scripts/priority_table.py
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from hhm_cli.build.builder import ensure_artifact
from hhm_cli.evaluation.pinches import evaluate_pinches
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, load_pair

ROOT = Path(__file__).resolve().parent.parent
CONTACTS = ((100, "index"), (300, "middle"), (500, "ring"), (700, "little"))


def _row(mapper: HybridMapper, q: np.ndarray) -> dict[str, str]:
    batch = mapper.map_batch(q)
    kin, cols = mapper.slave, mapper.slave.slices
    gaps = []
    for row, finger in CONTACTS:
        thumb = kin.finger("thumb").tip_pose(batch.q_slave[row, cols["thumb"]])[1]
        tip = kin.finger(finger).tip_pose(batch.q_slave[row, cols[finger]])[1]
        gaps.append(np.linalg.norm(thumb - tip) * 1e3)
    master_step = np.abs(np.diff(q, axis=0)).max(axis=1)
    step = (np.abs(np.diff(batch.q_slave, axis=0)).max(axis=1) / master_step).max()
    mapper.reset()
    stream = np.array([mapper.map(x).q_slave for x in q])
    pinches = evaluate_pinches(mapper, list(range(1000, 1020)))
    g = np.array([o.gap_mm for o in pinches])
    s = np.array([o.worst_step_ratio for o in pinches])
    return {
        "authors' motion, gaps at rows 100 / 300 / 500 / 700": " / ".join(f"{v:.3f}" for v in gaps)
        + " mm",
        "authors' motion, largest slave step / master step": f"{step:.2f}",
        "authors' motion, `map` vs `map_batch`": f"{np.abs(stream - batch.q_slave).max():.1e} rad",
        "20 generated pinches, contact gap median / max (above 1 mm)": (
            f"{np.median(g):.3f} / {g.max():.3f} mm ({int((g > 1).sum())})"
        ),
        "20 generated pinches, worst step ratio median / max": (
            f"{np.median(s):.1f} / {s.max():.1f}"
        ),
    }


def main() -> None:
    pair = load_pair(DEFAULT_PAIR_FILE)
    artifact = ensure_artifact(DEFAULT_PAIR_FILE).artifact
    q = np.loadtxt(ROOT / "tests" / "data" / "tips_to_tips_master.csv", delimiter=",", skiprows=1)
    rows = {}
    for priority in ("weighted", "strict"):
        mapper = HybridMapper(
            artifact, replace(pair, mapping=replace(pair.mapping, priority=priority))
        )
        rows[priority] = _row(mapper, q)
    print("| | weighted | strict |\n|---|---|---|")
    for key in rows["weighted"]:
        print(f"| {key} | {rows['weighted'][key]} | {rows['strict'][key]} |")


if __name__ == "__main__":
    main()

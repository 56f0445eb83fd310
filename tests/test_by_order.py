"""The by-order default joint map is checked against how the joints move the tips."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from hhm_cli.model.jointmap import JointMap
from hhm_cli.model.kinematics import build_hand
from hhm_cli.model.pair_file import load_pair

ROOT = Path(__file__).resolve().parent.parent
HANDS = ROOT / "hands"
TEST_HANDS = Path(__file__).parent / "hands"


def _hhm(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hhm_cli", *args], capture_output=True, text=True, timeout=900
    )


def _thumb_side(kin, role: str) -> np.ndarray:
    """From the finger's base toward the thumb tip at home (not the thumb base: Allegro's
    sits under the palm, on the far side of the index)."""
    thumb = kin.finger("thumb")
    home = np.clip(np.zeros((1, thumb.n_joints)), thumb.lower_rad, thumb.upper_rad)
    return thumb.tip_positions(home)[0] - kin.finger(role).base_origin_in_hand()


def _moved(finger, q: np.ndarray, col: int, step: float) -> np.ndarray:
    q2 = q.copy()
    q2[col] += step
    return finger.tip_positions(q2[None])[0] - finger.tip_positions(q[None])[0]


def test_the_allegro_abduction_goes_toward_the_thumb_when_the_masters_does():
    """A physical check of the shipped Allegro map's abduction sign (which by order was
    mirrored), in hand-frame positions, not {G}: master index abducts toward its thumb ->
    the Allegro index toward its thumb."""
    pair = load_pair(HANDS / "paradigmatic_allegro.yaml")
    master, slave = build_hand(pair.master), build_hand(pair.slave)
    jmap = JointMap.from_pair(pair, master, slave)
    for role in ("index", "middle", "ring"):
        m = master.finger(role)
        q_m = 0.5 * (m.lower_rad + m.upper_rad)
        q_m[0] = 0.0
        row = np.clip(np.zeros(len(master.joint_names)), master.lower_rad, master.upper_rad)
        row[master.slices[role]] = q_m
        step = 0.1 if _moved(m, q_m, 0, 0.1) @ _thumb_side(master, role) > 0 else -0.1
        row2 = row.copy()
        row2[master.slices[role].start] += step
        s_rows = jmap.apply_clamped(np.vstack([row, row2]))[:, slave.slices[role]]
        s_finger = slave.finger(role)
        moved = s_finger.tip_positions(s_rows[1:])[0] - s_finger.tip_positions(s_rows[:1])[0]
        assert moved @ _thumb_side(slave, role) > 0, role


def test_by_order_refuses_joints_whose_tips_move_differently(tmp_path):
    doc = yaml.safe_load((HANDS / "paradigmatic_allegro.yaml").read_text())
    del doc["joint_map"]["joint_0.0"]
    doc["master"] = str(HANDS / "paradigmatic.yaml")
    doc["slave"] = str(HANDS / "allegro_right.yaml")
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(doc))
    proc = _hhm("pair", "show", str(tmp_path / "p.yaml"))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    for needle in ("joint_map.joint_0.0", "index_1", "cosine -1.00", "hhm pair init"):
        assert needle in proc.stderr, (needle, proc.stderr)


def test_a_numeric_joint_map_key_asks_for_quotes(tmp_path):
    text = (HANDS / "paradigmatic_ubhand.yaml").read_text()
    text = text.replace("joint_map:\n", "joint_map:\n  12: {source: thumb_1}\n")
    text = text.replace("master: paradigmatic.yaml", f"master: {HANDS / 'paradigmatic.yaml'}")
    text = text.replace("slave: ubhand.yaml", f"slave: {HANDS / 'ubhand.yaml'}")
    (tmp_path / "p.yaml").write_text(text)
    proc = _hhm("pair", "show", str(tmp_path / "p.yaml"))
    assert proc.returncode == 2 and "joint_map.12" in proc.stderr and "quote" in proc.stderr

"""``hhm hand init``: hand files written from models load, describe the same kinematics as
hand-written ones, detect couplings, and fail in one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from hhm_cli.model.hand_file import load_hand
from hhm_cli.model.kinematics import build_hand

HANDS = Path(__file__).parent / "hands"


def _hhm(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hhm_cli", *args], capture_output=True, text=True, timeout=300
    )


def test_init_writes_the_hand_file_one_would_write_by_hand(tmp_path):
    out = tmp_path / "gen.yaml"
    proc = _hhm(
        "hand", "init", str(HANDS / "coupled_hand.urdf"), "--tip", "thumb=thumb_tip",
        "--tip", "index=index_tip", "-o", str(out),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "from 'palm'" in proc.stdout and "3 coupled joints" in proc.stdout
    text = out.read_text()
    assert "index_dip = +0.7 * index_mcp +2.8648 deg (coupled)" in text  # 0.05 rad
    generated = build_hand(load_hand(out))
    written = build_hand(load_hand(HANDS / "coupled_hand.yaml"))
    assert generated.joint_names == written.joint_names
    assert generated.model_joint_names == written.model_joint_names
    rng = np.random.default_rng(5)
    for a, b in zip(generated.fingers, written.fingers):
        np.testing.assert_array_equal(a.lower_rad, b.lower_rad)
        q = rng.uniform(a.lower_rad, a.upper_rad, (100, a.n_joints))
        np.testing.assert_allclose(a.tip_positions(q), b.tip_positions(q), atol=1e-15)


def test_init_on_a_packaged_model_with_broken_mimics_needs_and_takes_drivers(tmp_path):
    """The PSYONIC Ability URDF of example-robot-data: its right fingers' mimics name
    'index_q1' etc., which the model does not have."""
    import importlib.metadata  # example-robot-data is a test dependency: no skip

    dist = importlib.metadata.distribution("example-robot-data")
    urdf = next(
        Path(str(dist.locate_file(f)))
        for f in dist.files
        if str(f).endswith("alex_psyonic_hands.urdf")
    )
    out = tmp_path / "ability.yaml"
    tips = ["--tip", "thumb=Right_thumb_anchor", "--tip", "index=Right_index_anchor"]
    proc = _hhm("hand", "init", str(urdf), *tips, "-o", str(out))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "'index_q1'" in proc.stderr and "close: " in proc.stderr and "--driver" in proc.stderr
    assert not out.exists()
    proc = _hhm(
        "hand", "init", str(urdf), *tips, "-o", str(out), "--driver",
        "Right_index_q2=Right_index_q1",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    text = out.read_text()
    assert "package: example-robot-data" in text
    hand = build_hand(load_hand(out))
    index = hand.finger("index")
    assert index.joint_names == ("Right_index_q1",)
    # the URDF's numbers: q2 = 1.05851325 q1 + 0.72349796, q2 in [0, 2.6586]
    q = np.linspace(index.lower_rad[0], index.upper_rad[0], 7)[:, None]
    full = index.expand(q)
    np.testing.assert_allclose(full[:, 1], 1.05851325 * q[:, 0] + 0.72349796, atol=1e-12)
    np.testing.assert_allclose(index.upper_rad[0], (2.6586 - 0.72349796) / 1.05851325)


def test_init_errors_are_one_line(tmp_path):
    urdf = str(HANDS / "coupled_hand.urdf")
    out = str(tmp_path / "x.yaml")
    cases = [
        (["--tip", "thumb=thumb_tip", "--tip", "index=index_tp"], ["index_tp", "close: index_tip"]),
        (["--tip", "index=index_tip"], ["thumb"]),
        (["--tip", "pinky=index_tip", "--tip", "thumb=thumb_tip"], ["pinky", "roles"]),
        (["--tip", "thumb"], ["NAME=VALUE"]),
        (["--tip", "thumb=thumb_tip", "--driver", "index_abd=index_mcp"], ["declares no mimic"]),
        (["--tip", "thumb=thumb_tip", "--driver", "index_pip=index_mpc"], ["not a joint"]),
    ]
    for tips, needles in cases:
        proc = _hhm("hand", "init", urdf, *tips, "-o", out)
        assert proc.returncode == 2, (tips, proc.stderr)
        assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
        for needle in needles:
            assert needle in proc.stderr, (needle, proc.stderr)
    assert not Path(out).exists()


def test_a_tip_on_its_joint_is_taken_from_the_links_mesh(tmp_path):
    """The distal link has no frame at the tip: the tip is its mesh's farthest point from the
    joint. Mesh: a 10 x 10 x 30 mm box from the joint along z, so by hand the farthest points
    are the far corners (+-5, +-5, 30) mm."""
    import trimesh

    box = trimesh.creation.box(extents=(0.01, 0.01, 0.03))
    box.apply_translation((0.0, 0.0, 0.015))
    box.export(tmp_path / "distal.stl")
    text = (
        (HANDS / "coupled_hand.urdf")
        .read_text()
        .replace(
            '<link name="index_dist"/>',
            '<link name="index_dist"><visual><geometry><mesh filename="distal.stl"/></geometry>'
            "</visual></link>",
        )
    )
    (tmp_path / "hand.urdf").write_text(text)
    out = tmp_path / "hand.yaml"
    proc = _hhm(
        "hand", "init", str(tmp_path / "hand.urdf"), "--tip", "thumb=thumb_tip",
        "--tip", "index=index_dist", "-o", str(out),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = yaml.safe_load(out.read_text())
    offset = np.array(doc["fingers"][1]["model"]["tip_offset"])
    np.testing.assert_allclose(np.abs(offset), [0.005, 0.005, 0.03], atol=1e-6)
    assert "visual mesh farthest from the joint" in out.read_text()
    assert "tip_offset" not in doc["fingers"][0]["model"]  # thumb_tip is a real tip frame


def test_a_tip_on_its_joint_without_a_mesh_is_one_line(tmp_path):
    out = tmp_path / "hand.yaml"
    proc = _hhm(
        "hand", "init", str(HANDS / "coupled_hand.urdf"), "--tip", "thumb=thumb_tip",
        "--tip", "index=index_dist", "-o", str(out),
    )  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "index_dist" in proc.stderr and "mesh" in proc.stderr
    assert not out.exists()

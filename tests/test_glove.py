"""``hhm glove``: a data glove's angles (Manus ergonomics) to master joints through a mapping
file, checked against values worked out by hand and against the master's own geometry."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hhm_cli.fitting.glove import load_glove_map
from hhm_cli.model.hand_file import load_hand
from hhm_cli.model.kinematics import build_hand

ROOT = Path(__file__).resolve().parent.parent
HANDS = ROOT / "hands"
CHANNELS = [
    f"{finger}{joint}"
    for finger in ("Thumb", "Index", "Middle", "Ring", "Pinky")
    for joint in (
        ("MCPSpread", "MCPStretch", "PIPStretch", "DIPStretch")
        if finger == "Thumb"
        else ("Spread", "MCPStretch", "PIPStretch", "DIPStretch")
    )
]
"""The 20 ergonomics channels of one Manus glove, as its SDK and ROS 2 node name them."""


def _hhm(*args: str, stdin: str | None = None, cwd: Path | None = None):
    return subprocess.run(
        [sys.executable, "-m", "hhm_cli", *args],
        capture_output=True,
        text=True,
        input=stdin,
        timeout=120,
        cwd=cwd,
        env={**os.environ, "HHM_CACHE_DIR": str(cwd or ROOT / "cache")},
    )


def _csv(rows: list[dict[str, float]], extra: dict[str, float] | None = None) -> str:
    header = ["time_s", *CHANNELS]
    lines = [",".join(header)]
    for k, row in enumerate(rows):
        values = {"time_s": 0.01 * k, **{c: 0.0 for c in CHANNELS}, **row, **(extra or {})}
        lines.append(",".join(f"{values[h]:g}" for h in header))
    return "\n".join(lines) + "\n"


def _joints(text: str) -> tuple[list[str], np.ndarray]:
    lines = text.strip().splitlines()
    return lines[0].split(","), np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


def test_channels_become_the_master_joints_worked_out_by_hand(tmp_path):
    """Degrees in, radians out, with each entry's sign: an index flexed 90/45/30 deg and
    spread 10 deg toward the thumb, a ring spread 5 deg away from the middle, a thumb spread
    30 deg; a time column is ignored."""
    row = {
        "IndexSpread": 10,
        "IndexMCPStretch": 90,
        "IndexPIPStretch": 45,
        "IndexDIPStretch": 30,
        "RingSpread": 5,
        "ThumbMCPSpread": 30,
        "ThumbMCPStretch": 20,
    }
    (tmp_path / "glove.csv").write_text(_csv([row, {}]))
    proc = _hhm("glove", "glove.csv", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    names, q = _joints(proc.stdout)
    got = dict(zip(names, q[0]))
    deg = math.pi / 180
    expected = {
        "index_1": -10 * deg,
        "index_2": 90 * deg,
        "index_3": 45 * deg,
        "index_4": 30 * deg,
        "ring_1": 5 * deg,
        "thumb_1": -30 * deg,
        "thumb_2": 20 * deg,
    }
    for joint, value in expected.items():
        assert got[joint] == pytest.approx(value, abs=1e-10), joint  # 12 digits
    untouched = [n for n in names if n not in expected]
    assert np.all(q[0, [names.index(n) for n in untouched]] == 0.0)
    assert np.all(q[1] == 0.0)
    assert proc.stderr.strip() == (  # 90 deg is past the master's 85: written, and counted
        "hhm glove: converted 2 frames; master joints beyond the model limits (index_2: 1)"
    )


def test_the_mapping_bends_the_master_as_the_glove_says():
    """A physical check on the master's own kinematics: an open glove lays every finger
    straight along the palm (tips farthest out along z), a fist curls every fingertip back
    below its knuckle, and a spread of the index toward the thumb moves its tip toward +y
    (the thumb's side), the little's away from the middle toward -y."""
    glove = load_glove_map("manus_ergonomics")
    master = build_hand(load_hand(HANDS / "paradigmatic.yaml"))
    cols = {c: i for i, c in enumerate(glove.channels)}

    def tips(values: dict[str, float]) -> dict[str, np.ndarray]:
        row = np.zeros(len(glove.channels))
        for c, v in values.items():
            row[cols[c]] = v
        q = glove.master_joints(row)[0]
        return {
            r: master.finger(r).tip_positions(q[cols_of][None])[0]
            for r, cols_of in master.slices.items()
        }

    open_hand = tips({})
    fist = tips(
        {f"{f}{j}": v for f in ("Index", "Middle", "Ring", "Pinky")
         for j, v in (("MCPStretch", 85), ("PIPStretch", 100), ("DIPStretch", 60))}
    )  # fmt: skip
    spread = tips({"IndexSpread": 12, "PinkySpread": 12})
    for role in ("index", "middle", "ring", "little"):
        base_z = master.finger(role).base_origin_in_hand()[2]
        reach = master.finger(role).reach_m()
        assert open_hand[role][2] == pytest.approx(base_z + reach, abs=1e-9)
        assert fist[role][2] < base_z
    assert spread["index"][1] > open_hand["index"][1] + 0.01
    assert spread["little"][1] < open_hand["little"][1] - 0.005


def test_a_glove_pipes_into_hhm_map(tmp_path, seed_build):
    """``hhm glove - | hhm map -``: every glove row becomes one slave row, within limits."""
    rows = [{"IndexMCPStretch": 5.0 * k, "ThumbMCPStretch": 3.0 * k} for k in range(12)]
    glove = _hhm("glove", "-", stdin=_csv(rows), cwd=tmp_path)
    assert glove.returncode == 0, glove.stderr
    mapped = _hhm(
        "map", "-", "--artifact", str(seed_build.path), "--pair",
        str(HANDS / "paradigmatic_ubhand.yaml"), stdin=glove.stdout, cwd=tmp_path,
    )  # fmt: skip
    assert mapped.returncode == 0, mapped.stderr
    names, q = _joints(mapped.stdout)
    assert q.shape[0] == 12 and np.isfinite(q).all()
    assert names == list(build_hand(load_hand(HANDS / "ubhand.yaml")).joint_names)


_BAD_CELL = _csv([{}]).replace(",0,", ",x,", 1)
_UNKNOWN_JOINT = (
    "master: paradigmatic\nangle_unit: deg\njoints:\n  index_9: {channel: IndexSpread}\n"
)


@pytest.mark.parametrize(
    ("args", "setup", "problem"),
    [
        (["glove", "g.csv"], lambda d: (d / "g.csv").write_text("time_s,IndexSpread\n0,1\n"),
         "g.csv: line 1: no column 'ThumbMCPSpread', which "),
        (["glove", "g.csv"], lambda d: (d / "g.csv").write_text(_BAD_CELL),
         "g.csv: line 2, column 'ThumbMCPSpread': 'x' is not a number"),
        (["glove", "g.csv"], lambda d: (d / "g.csv").write_text(",".join(CHANNELS) + "\n"),
         "g.csv: no data rows (only a header)"),
        (["glove", "g.csv", "--glove", "manus"], lambda d: (d / "g.csv").write_text(_csv([{}])),
         "manus: 'manus' is not a shipped glove mapping (valid: manus_ergonomics)"),
        (["glove", "g.csv", "--glove", "m.yaml"],
         lambda d: ((d / "g.csv").write_text(_csv([{}])), (d / "m.yaml").write_text(
             _UNKNOWN_JOINT)),
         "m.yaml: joints.index_9: unknown key (valid keys: thumb_1, "),
        (["glove", "g.csv", "--glove", "m.yaml"],
         lambda d: ((d / "g.csv").write_text(_csv([{}])), (d / "m.yaml").write_text(
             "master: paradigmatic\nangle_unit: grad\njoints: {}\n")),
         "m.yaml: angle_unit: 'grad' is not one of: deg, rad"),
        (["glove", "missing.csv"], lambda d: None, "missing.csv: file not found"),
        (["glove", "g.csv", "--glove", "m.yaml"],
         lambda d: ((d / "g.csv").write_text(_csv([{}])), (d / "m.yaml").write_text(
             "master: paradigmatic\nangle_unit: deg\njoints: {}\n")),
         "m.yaml: joints: no entries (master joints: thumb_1, "),
        (["glove", "g.csv", "--glove", "m.yaml"],
         lambda d: ((d / "g.csv").write_text(_csv([{}])), (d / "m.yaml").write_text(
             "master: paradigmatic\nangle_unit: deg\njoints:\n"
             "  index_2: {channel: IndexMCPStretch, scale: 0}\n")),
         "m.yaml: joints.index_2.scale: must not be 0 (leave the joint out to hold it)"),
        (["glove", "g.npy"], lambda d: (d / "g.npy").write_bytes(b"\x93NUMPY\x01\x00v\x00"),
         "g.npy: line 1: not UTF-8 text"),
        (["glove", "g.csv"],
         lambda d: (d / "g.csv").write_text(",".join([*CHANNELS, "IndexSpread"]) + "\n"),
         "g.csv: line 1: column 'IndexSpread' appears twice"),
    ],
)  # fmt: skip
def test_bad_glove_input_is_one_line_and_writes_nothing(tmp_path, args, setup, problem):
    setup(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    proc = _hhm(*args, "-o", "out.csv", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(f"hhm: error: {problem}"), proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == before

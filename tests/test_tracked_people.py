"""Real people's hands (issue 30): a person's pinch is the master's and the slave's.

The data are real recordings kept in the repository (tests/data/recordings, MIT and
Apache-2.0): the handy.js poses of a Quest headset through WebXR, whose ASL 9 / 8 / 7 / 6 are
the thumb on the index / middle / ring / little tip (contacts labelled by the poses' author).
None of these recordings chose a parameter (docs/keypoints.md: the glove and the Leap
pinch-57fps recordings did). The slave's gap is measured with a DH forward kinematics written
here from the slave's hand file, not with hhm's kinematics.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from conftest import DATA, HANDS, ROOT
from typer.testing import CliRunner

from hhm_cli.cli import app
from hhm_cli.errors import HandFileError, InputDataError
from hhm_cli.fitting.fit import FitOptions, KeypointFitter
from hhm_cli.fitting.layouts import LAYOUTS
from hhm_cli.model.hand_file import load_hand

HANDY = DATA / "recordings" / "handy_js"
WEBXR = LAYOUTS["webxr"]
ASL = {"asl 9": "index", "asl 8": "middle", "asl 7": "ring", "asl 6": "little"}
"""The handy.js poses in which the thumb tip touches a finger tip."""
TIP = {"thumb": 4, "index": 9, "middle": 14, "ring": 19, "little": 24}
"""WebXR's tip joints."""
SLACK_MM = 5.0
"""Issue 30's bound: the slave's gap at most the person's + 5 mm."""


def handy(side: str) -> dict[str, np.ndarray]:
    names = json.loads((HANDY / f"handy_poses_{side}_names.json").read_text())
    points = np.load(HANDY / f"handy_poses_{side}_webxr25_m.npy")
    return dict(zip(names, points))


def person_gap_mm(points: np.ndarray, finger: str) -> float:
    return float(np.linalg.norm(points[TIP["thumb"]] - points[TIP[finger]]) * 1e3)


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def dh_tips_m(hand_file, q: np.ndarray) -> dict[str, np.ndarray]:
    """Each finger's tip of a DH hand file at joints ``q`` (the file's finger order), by
    T = root B prod Rz(q) Tz(d) Tx(a) Rx(alpha): written from the file's documented
    convention, independently of hhm's kinematics."""
    doc = yaml.safe_load(hand_file.read_text())
    length = {"mm": 1e-3, "m": 1.0}[doc["length_unit"]]
    angle = {"deg": np.pi / 180, "rad": 1.0}[doc.get("angle_unit", "rad")]
    root = np.eye(4)
    if "root" in doc:
        root[:3, :3] = _rpy(*(np.array(doc["root"]["rpy"]) * angle))
    tips, k = {}, 0
    for finger in doc["fingers"]:
        base = np.eye(4)
        base[:3, :3] = np.array(finger["dh"]["base"]["rotation"])
        base[:3, 3] = np.array(finger["dh"]["base"]["translation"]) * length
        t = root @ base
        for alpha, a, d, _lo, _hi in finger["dh"]["joints"]:
            th, al = q[k], alpha * angle
            step = np.array(
                [
                    [np.cos(th), -np.sin(th) * np.cos(al), np.sin(th) * np.sin(al), 0.0],
                    [np.sin(th), np.cos(th) * np.cos(al), -np.cos(th) * np.sin(al), 0.0],
                    [0.0, np.sin(al), np.cos(al), d * length],
                    [0.0, 0.0, 0.0, 1.0],
                ]
            )
            step[:3, 3] += step[:3, 0] * a * length
            t = t @ step
            k += 1
        tips[finger["role"]] = t[:3, 3]
    return tips


def test_the_dh_check_is_the_hand_file_s_own_convention(seed_mapper):
    """The test's DH FK agrees with hhm's slave kinematics (both read the same file): checked
    at random joints, so the gaps below are measured by a second implementation."""
    rng = np.random.default_rng(3)
    slave = seed_mapper.slave
    for _ in range(5):
        q = rng.uniform(slave.lower_rad, slave.upper_rad)
        mine = dh_tips_m(HANDS / "ubhand.yaml", q)
        for role in ("thumb", "index", "little"):
            theirs = slave.finger(role).tip_pose(q[slave.slices[role]])[1]
            assert np.abs(mine[role] - theirs).max() < 1e-12


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_asl_contacts_close_on_the_seed_slave(seed_mapper, side):
    """ASL 9 / 8 / 7 (the thumb on the index, middle and ring tip) of both hands, fitted with
    the defaults (the left hand said to be a left one) and mapped to the UB Hand: the slave's
    thumb-finger gap is at most the person's + 5 mm. The fit of the keypoints' positions (the
    old default) leaves the middle and ring open by over 5 mm on the slave. The little contact
    is not claimed: the paradigmatic thumb cannot reach a person's little tip within the
    range the builds sample (docs/keypoints.md)."""
    poses = handy(side)
    exact_misses = 0
    for pose, finger in ASL.items():
        if finger == "little":
            continue
        person = person_gap_mm(poses[pose], finger)
        gaps = {}
        for name, options in (("person", FitOptions(side=side)), ("exact", FitOptions.exact())):
            if name == "exact" and side == "left":
                continue
            fitter = KeypointFitter(seed_mapper.master, WEBXR, options=options)
            q = fitter.fit(poses[pose]).q
            seed_mapper.reset()
            tips = dh_tips_m(HANDS / "ubhand.yaml", seed_mapper.map(q).q_slave)
            gaps[name] = float(np.linalg.norm(tips["thumb"] - tips[finger]) * 1e3)
        assert gaps["person"] <= person + SLACK_MM, (pose, person, gaps)
        exact_misses += "exact" in gaps and gaps["exact"] > person + SLACK_MM
    if side == "right":
        assert exact_misses >= 2


def test_a_hand_of_the_other_side_is_named_not_fitted(seed_mapper):
    """Every handy.js pose of the left hand is fitted when said to be a left hand; said to be
    a right one (the master's side, the default), the stream stops at once with one line that
    names the side and the option, and likewise for the right hand said to be a left one."""
    master = seed_mapper.master
    left = np.array(list(handy("left").values()))
    fitter = KeypointFitter(master, WEBXR, options=FitOptions(side="left"))
    for i, p in enumerate(left):
        fitter.fit(p, i)
    for side, points, other in (("right", left, "left"), ("left", handy("right"), "right")):
        fitter = KeypointFitter(master, WEBXR, options=FitOptions(side=side))
        frames = np.array(list(points.values())) if isinstance(points, dict) else points
        with pytest.raises(InputDataError, match=f"of a {other} hand.*--hand {other}"):
            for i, p in enumerate(frames):
                fitter.fit(p, i)


def _csv(path, layout, frames) -> None:
    lines = [",".join(layout.columns())]
    lines += [",".join(f"{v:.9g}" for v in f.ravel()) for f in frames]
    path.write_text("\n".join(lines) + "\n")


def test_the_command_line_says_which_hand_and_refuses_the_other(tmp_path, seed_build):
    """`hhm fit --hand left` of the left poses writes every frame; without it, exit 2 and
    one line; a bad --hand or --fit is one line naming the valid choices, before any work."""
    src = tmp_path / "left.csv"
    _csv(src, WEBXR, np.array(list(handy("left").values())))
    runner = CliRunner()
    out = tmp_path / "q.csv"
    res = runner.invoke(app, ["fit", str(src), "--hand", "left", "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert len(out.read_text().splitlines()) == 1 + 55
    res = runner.invoke(app, ["fit", str(src), "-o", str(tmp_path / "no.csv")])
    assert res.exit_code == 2
    assert "of a left hand" in res.output and "--hand left" in res.output
    assert res.output.count("\n") == 1
    assert not (tmp_path / "no.csv").exists()
    for args, words in ((["--hand", "middle"], "right, left"), (["--fit", "loose"], "person")):
        res = runner.invoke(
            app,
            ["map", str(src), "--input", "keypoints", "--artifact", str(seed_build.path), *args],
        )
        assert res.exit_code == 2 and words in res.output, res.output


def test_bad_keypoint_files_are_one_line(tmp_path):
    """A column given twice, a coordinate of 1e300 and a file with no frames: each one line,
    exit 2, naming the column, the keypoint or the file."""
    layout = LAYOUTS["mediapipe"]
    runner = CliRunner()
    frames = np.array(list(handy("right").values()))[
        :, [0, 1, 2, 3, 4, 6, 7, 8, 9, 11, 12, 13, 14, 16, 17, 18, 19, 21, 22, 23, 24]
    ]
    twice = tmp_path / "twice.csv"
    header = ",".join(layout.columns())
    rows = [",".join(f"{v:.9g}" for v in f.ravel()) for f in frames[:3]]
    twice.write_text(header + ",wrist_x\n" + "\n".join(r + ",0" for r in rows) + "\n")
    huge = tmp_path / "huge.csv"
    big = frames[:3].copy()
    big[1, 8, 2] = 1e300
    _csv(huge, layout, big)
    empty = tmp_path / "empty.csv"
    empty.write_text(header + "\n")
    for path, words in (
        (twice, "column 'wrist_x' appears twice"),
        (huge, "keypoint 'index_finger_tip'"),
        (empty, "no data rows"),
    ):
        res = runner.invoke(app, ["fit", str(path)])
        assert res.exit_code == 2, (path.name, res.output)
        assert words in res.output and res.output.count("\n") == 1, res.output


def test_person_limits_are_checked_at_load(tmp_path, paradigmatic_doc, write_yaml):
    """A hand file's person_limits: one [lower, upper] per joint containing the model's
    range; anything else is one line naming the key."""
    doc = paradigmatic_doc
    cases = [
        ([[-25, 25], [-15, 90], [-10, 110]], "3 rows for 4 joints"),
        ([[-25, 25], [10, 90], [-10, 110], [-10, 85]], "does not contain the model's range"),
        ("wide", "expected a list"),
    ]
    for value, words in cases:
        doc["fingers"][1]["person_limits"] = value
        path = write_yaml("bad.yaml", doc)
        with pytest.raises(HandFileError, match=words) as info:
            load_hand(path)
        assert "fingers[1].person_limits" in str(info.value)
    model_doc = yaml.safe_load((ROOT / "tests/hands/two_finger_mjcf.yaml").read_text())
    model_doc["fingers"][1]["person_limits"] = [[-1, 1]]
    model_doc["fingers"][0]["model"]["file"] = str(ROOT / "tests/hands/two_finger.xml")
    model_doc["fingers"][1]["model"]["file"] = str(ROOT / "tests/hands/two_finger.xml")
    with pytest.raises(HandFileError, match="only a DH finger"):
        load_hand(write_yaml("model.yaml", model_doc))
    hand = load_hand(HANDS / "paradigmatic.yaml")
    for finger in hand.fingers:
        for (lo, hi), joint in zip(finger.person_limits_rad, finger.joints):
            assert lo <= joint.lower_rad and hi >= joint.upper_rad


SHIPPED_PAIRS = (
    "paradigmatic_ubhand",
    "paradigmatic_allegro",
    "paradigmatic_ability_fitted",
    "paradigmatic_g1_dex3",
    "paradigmatic_shadow",
)


@pytest.mark.slow
def test_an_operator_from_a_real_recording_drives_every_shipped_pair(tmp_path):
    """`hhm calibrate` of a real person's poses (handy.js, right) writes an operator master
    that every shipped pair accepts as it is (`load_pair(..., master=)`, what `--master`
    does): the pair's by-order joint entries are checked against the operator's longer
    distal segments at a quarter of the ranges too, where a finger curled past its knuckle at
    mid-range no longer reads as an abduction the other way round. `hhm build --master` makes
    the operator's own artifact, and `hhm map --artifact` of it maps with the operator's
    master, recorded in the artifact."""
    from hhm_cli.mapping.mapper import HybridMapper
    from hhm_cli.model.pair_file import load_pair

    src = tmp_path / "poses.csv"
    _csv(src, WEBXR, np.array(list(handy("right").values())))
    operator = tmp_path / "operator.yaml"
    runner = CliRunner()
    res = runner.invoke(app, ["calibrate", str(src), "-o", str(operator)])
    assert res.exit_code == 0, res.output
    for name in SHIPPED_PAIRS:
        pair = load_pair(HANDS / f"{name}.yaml", master=operator)
        assert pair.master.path == operator.resolve()
    artifact = tmp_path / "op.h5"
    res = runner.invoke(
        app,
        [
            "build",
            str(HANDS / "paradigmatic_ubhand.yaml"),
            "--master",
            str(operator),
            "--granularity-mm",
            "3",
            "-o",
            str(artifact),
        ],
    )
    assert res.exit_code == 0, res.output
    mapper = HybridMapper.from_files(artifact)
    assert mapper.pair.master.path == operator.resolve()
    out = tmp_path / "slave.csv"
    res = runner.invoke(
        app, ["map", str(src), "--input", "keypoints", "--artifact", str(artifact), "-o", str(out)]
    )
    assert res.exit_code == 0, res.output
    assert len(out.read_text().splitlines()) == 1 + 55


def test_an_operator_with_long_distal_segments_is_accepted_by_every_shipped_pair(
    tmp_path, paradigmatic_doc
):
    """The operator `hhm calibrate` measured on the shared webcam recording has an index of
    29 / 21 / 30 mm (the model's 37 / 30 / 15: MediaPipe's tip is the finger's end): at
    mid-range that finger curls its tip back past the knuckle, and its abduction then moves
    the tip the other way round from the slave's. Every shipped pair accepts such an operator
    as its master; only at mid-range, the seed pair refused it ("move their tips
    differently")."""
    from hhm_cli.model import pair_file
    from hhm_cli.model.pair_file import load_pair

    doc = paradigmatic_doc
    index = next(f for f in doc["fingers"] if f["role"] == "index")
    for row, length in zip(index["dh"]["joints"][1:], (29.0, 20.6, 29.6)):
        row[1] = length
    operator = tmp_path / "operator.yaml"
    operator.write_text(yaml.safe_dump(doc))
    for name in SHIPPED_PAIRS:
        load_pair(HANDS / f"{name}.yaml", master=operator)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(pair_file, "BY_ORDER_POSTURES", (0.5,))
        with pytest.raises(HandFileError, match="move their tips differently"):
            load_pair(HANDS / "paradigmatic_ubhand.yaml", master=operator)


def test_the_contact_weight_and_the_fit_options_are_checked():
    """The contact weight is 1 up to full_m, 0 from free_m, and the smoothstep between (one
    half midway, hand-computed); bad rules and options are one line naming the valid ones."""
    from hhm_cli.fitting.contact import ContactRule

    rule = ContactRule(0.03, 0.06)
    assert rule.weight(0.0) == rule.weight(0.03) == 1.0
    assert rule.weight(0.06) == rule.weight(1.0) == 0.0
    assert rule.weight(0.045) == pytest.approx(0.5, abs=1e-12)
    assert rule.weight(0.0525) == pytest.approx(0.25**2 * (3 - 2 * 0.25), abs=1e-12)
    for bad in ((0.06, 0.03), (-0.01, 0.03), (float("nan"), 0.03)):
        with pytest.raises(InputDataError, match="contact"):
            ContactRule(*bad)
    for field, value, words in (
        ("proportions", "actual", "valid: model, observed"),
        ("limits", "wide", "valid: person, model"),
        ("side", "both", "valid: right, left"),
    ):
        with pytest.raises(InputDataError, match=words):
            FitOptions(**{field: value})


def _vision_pro_poses(frames: np.ndarray, seed: int = 2) -> np.ndarray:
    """(N, 25, 4, 4) visionOS joint poses of (N, 25, 3) WebXR-ordered positions: in a wrist
    frame (each frame's joints relative to its wrist, turned by one rotation), each joint
    with an orientation of its own (the fit must not read them)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    turn = Rotation.random(random_state=seed).as_matrix()
    poses = np.zeros((len(frames), 25, 4, 4))
    poses[..., :3, :3] = (
        Rotation.random(len(frames) * 25, random_state=rng)
        .as_matrix()
        .reshape(len(frames), 25, 3, 3)
    )
    poses[..., :3, 3] = (frames - frames[:, :1]) @ turn.T
    poses[..., 3, 3] = 1.0
    return poses


def test_vision_pro_poses_fit_as_the_same_hand_s_positions(tmp_path, seed_build):
    """A real hand's poses (handy.js, right) saved as Vision Pro streams them, 25 4x4 poses a
    frame in the wrist frame, row- or column-major: `hhm fit` gives the joints of the same
    positions in the headset's frame (the fit reads a hand, not a frame: within 1e-6 rad),
    and `hhm map` takes the file as keypoint input."""
    frames = np.load(DATA / "recordings" / "handy_js" / "handy_poses_right_webxr25_m.npy")
    poses = _vision_pro_poses(frames)
    files = {"positions": frames, "poses": poses, "transposed": np.swapaxes(poses, 2, 3)}
    fitted = {}
    for name, array in files.items():
        np.save(tmp_path / f"{name}.npy", array)
        result = CliRunner().invoke(app, ["fit", str(tmp_path / f"{name}.npy")])
        assert result.exit_code == 0, result.output
        fitted[name] = np.loadtxt(result.stdout.splitlines()[1:], delimiter=",")
    assert fitted["positions"].shape == (len(frames), 20)
    assert np.abs(fitted["poses"] - fitted["positions"]).max() < 1e-6
    assert np.abs(fitted["transposed"] - fitted["poses"]).max() < 1e-9
    mapped = CliRunner().invoke(
        app,
        [
            "map",
            str(tmp_path / "poses.npy"),
            "--input",
            "keypoints",
            "--artifact",
            str(seed_build.path),
        ],
    )
    assert mapped.exit_code == 0, mapped.output
    assert len(mapped.stdout.splitlines()) == len(frames) + 1


def test_bad_numpy_recordings_are_one_line(tmp_path):
    frames = np.load(DATA / "recordings" / "handy_js" / "handy_poses_right_webxr25_m.npy")
    poses = _vision_pro_poses(frames[:3])
    bent = poses.copy()
    bent[..., 3, :] = 0.5  # no [0, 0, 0, 1] row or column
    cases = {
        "shape": (np.zeros((3, 25, 4, 3)), "shape (3, 25, 4, 3) (valid: (N, 25, 4, 4)"),
        "count": (np.zeros((3, 22, 3)), "22 keypoints a frame, not a layout's"),
        "bent": (bent, "not homogeneous poses"),
        "text": (np.array([["a"]]), "not numbers"),
    }
    for name, (array, message) in cases.items():
        np.save(tmp_path / f"{name}.npy", array)
        result = CliRunner().invoke(app, ["fit", str(tmp_path / f"{name}.npy")])
        assert result.exit_code == 2 and message in result.output, (name, result.output)
        assert f"{name}.npy" in result.output and "Traceback" not in result.output
    (tmp_path / "pickled.npy").write_bytes(b"\x93NUMPY garbage")
    result = CliRunner().invoke(app, ["fit", str(tmp_path / "pickled.npy")])
    assert result.exit_code == 2 and "not a .npy array" in result.output


def test_a_contact_region_moves_a_point_onto_its_ray_inside():
    """ContactRegion on a hand-made hull, a 20 mm cube about (0.1, 0, 0): a point 30 mm out
    along +x moves to 0.98 of the way to the face (x = 0.1 + 0.0098), one inside does not
    move, and one out along a diagonal keeps its direction from the centroid."""
    from hhm_cli.build.hull import RadialTransition, convex_hull
    from hhm_cli.fitting.contact import ContactRegion

    c = np.array([0.1, 0.0, 0.0])
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * 0.01
    hull = convex_hull(c + corners)
    region = ContactRegion(RadialTransition.fit(hull, c, 2.0))
    point = c + np.array([0.03, 0.0, 0.0])
    expected = c + np.array([0.0098, 0.0, 0.0])
    np.testing.assert_allclose(point + region.shift_into(point), expected, atol=1e-15)
    assert not region.shift_into(c + np.array([0.005, -0.009, 0.0])).any()
    diagonal = c + np.array([0.02, 0.04, 0.0])  # the y face limits it: 0.98 * 0.01 / 0.04
    moved = diagonal + region.shift_into(diagonal)
    np.testing.assert_allclose(moved - c, (diagonal - c) * 0.98 * 0.01 / 0.04, atol=1e-15)


def test_a_labelled_little_contact_moves_into_the_master_s_region(seed_build, tmp_path):
    """handy.js ASL 6 (the thumb on the little tip, a labelled contact of a real Quest user)
    through ``hhm map --input keypoints --fit contact``: the paradigmatic master cannot touch
    the little where the person does, so fitted as it is (the default fit) the contact lies
    outside the pair's master hull and the UB Hand's thumb and little stay about 100 mm apart
    (k = 0). ``--fit contact`` moves the contact into the hull: measured by the test's own
    DH FK of the slave, its gap closes by more than a third (not yet to the person's + 5 mm:
    docs/keypoints.md). ASL 9 / 8 / 7 still close within the person's + 5 mm."""
    poses = handy("right")
    names = ["asl 9", "asl 8", "asl 7", "asl 6"]
    src = tmp_path / "asl.csv"
    _csv(src, WEBXR, np.array([poses[n] for n in names]))
    out = tmp_path / "slave.csv"
    res = CliRunner().invoke(
        app,
        ["map", str(src), "--input", "keypoints", "--fit", "contact", "--artifact",
         str(seed_build.path), "-o", str(out), "--pair", str(HANDS / "paradigmatic_ubhand.yaml")],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    slave = load_hand(HANDS / "ubhand.yaml")
    order = [j.name for f in slave.fingers for j in f.joints]
    rows = [dict(zip(header, map(float, ln.split(",")))) for ln in lines[1:]]
    gaps = {}
    for name, row in zip(names, rows):
        tips = dh_tips_m(HANDS / "ubhand.yaml", np.array([row[j] for j in order]))
        finger = ASL[name]
        gaps[finger] = float(np.linalg.norm(tips["thumb"] - tips[finger]) * 1e3)
        if finger != "little":
            assert gaps[finger] <= person_gap_mm(poses[name], finger) + SLACK_MM, gaps
    from hhm_cli.mapping.mapper import HybridMapper

    mapper = HybridMapper.from_files(seed_build.path, HANDS / "paradigmatic_ubhand.yaml")
    fitter = KeypointFitter(mapper.master, WEBXR, options=FitOptions())  # no regions
    tips = dh_tips_m(HANDS / "ubhand.yaml", mapper.map(fitter.fit(poses["asl 6"]).q).q_slave)
    as_fitted = float(np.linalg.norm(tips["thumb"] - tips["little"]) * 1e3)
    assert as_fitted > 80.0  # the failure this answers
    assert gaps["little"] < as_fitted * 2 / 3, (gaps, as_fitted)


def test_the_contact_fit_refuses_to_run_without_regions(seed_mapper):
    """The library's own rule, not the command line's: a fitter asked to move contacts into
    the pair's hulls and given none says so, rather than fitting as ``person``."""
    options = FitOptions(into_regions=True)
    with pytest.raises(InputDataError, match="hhm map --input keypoints --fit contact"):
        KeypointFitter(seed_mapper.master, WEBXR, options=options)
    KeypointFitter(seed_mapper.master, WEBXR, options=options,
                   contact_regions=seed_mapper.master_contact_regions())  # fmt: skip


def test_fit_alone_refuses_the_contact_fit_it_cannot_do(tmp_path):
    """``--fit contact`` needs a pair's hulls; ``hhm fit`` has a master only, so it says so in
    one line and writes nothing, rather than fitting as ``person`` without a word."""
    src = tmp_path / "right.csv"
    _csv(src, WEBXR, np.array(list(handy("right").values()))[:3])
    out = tmp_path / "q.csv"
    res = CliRunner().invoke(app, ["fit", str(src), "--fit", "contact", "-o", str(out)])
    assert res.exit_code == 2
    assert "hhm map --input keypoints --fit contact" in res.output
    assert res.output.count("\n") == 1 and not out.exists()


def test_a_left_hand_drives_the_left_allegro(shared_build, tmp_path):
    """handy.js's left-hand ASL 9 / 8 / 7 (the thumb on the index, middle and ring tip of a
    real Quest user's left hand) through ``hhm map --input keypoints --hand left`` into the
    shipped left Allegro pair: the left robot hand's thumb and finger tips, by its own URDF's
    forward kinematics, end within the person's gap + 5 mm."""
    import pinocchio as pin

    pair = HANDS / "paradigmatic_allegro_left.yaml"
    built = shared_build(pair)
    poses = handy("left")
    names = ["asl 9", "asl 8", "asl 7"]
    src = tmp_path / "left.csv"
    _csv(src, WEBXR, np.array([poses[n] for n in names]))
    out = tmp_path / "slave.csv"
    res = CliRunner().invoke(
        app,
        ["map", str(src), "--input", "keypoints", "--hand", "left", "--pair", str(pair),
         "--artifact", str(built.path), "-o", str(out)],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    urdf = load_hand(HANDS / "allegro_left.yaml").fingers[0].chain.model_path
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    tips = {"thumb": "link_15.0_tip", "index": "link_3.0_tip", "middle": "link_7.0_tip",
            "ring": "link_11.0_tip"}  # fmt: skip
    for name, line in zip(names, lines[1:]):
        row = dict(zip(header, map(float, line.split(","))))
        q = pin.neutral(model)
        for j in range(1, model.njoints):
            q[model.joints[j].idx_q] = row[model.names[j]]
        pin.framesForwardKinematics(model, data, q)
        at = {r: data.oMf[model.getFrameId(f)].translation for r, f in tips.items()}
        finger = ASL[name]
        gap = float(np.linalg.norm(at["thumb"] - at[finger]) * 1e3)
        assert gap <= person_gap_mm(poses[name], finger) + SLACK_MM, (name, gap)

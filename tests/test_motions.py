"""Generated master motions: pinches that touch (checked by Pinocchio's FK, not the generator's
numpy FK), smooth random paths, all within the limits, reproducible by seed."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HANDS
from typer.testing import CliRunner

from hhm_cli.cli import app
from hhm_cli.evaluation.motion import CONTACT_TOL_M, pinch_motion, random_motion, rest_pose

runner = CliRunner()


@pytest.fixture(scope="module")
def master():
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.model.pair_file import load_pair

    return build_hand(load_pair(HANDS / "paradigmatic_ubhand.yaml").master)


def _tip(hand, role, q_row):
    return hand.finger(role).tip_pose(q_row[hand.slices[role]])[1]  # Pinocchio


@pytest.mark.slow
@pytest.mark.parametrize("seed", [11, 12, 13, 14, 15, 16])
def test_pinch_motions_touch_at_the_contact_row(master, seed):
    motion = pinch_motion(master, np.random.default_rng(seed))
    (row,) = motion.contact_rows
    finger = motion.pair[row]
    assert motion.q.shape == (401, 20) and row == 200
    gap = np.linalg.norm(_tip(master, "thumb", motion.q[row]) - _tip(master, finger, motion.q[row]))
    assert gap <= CONTACT_TOL_M
    far = np.linalg.norm(_tip(master, "thumb", motion.q[0]) - _tip(master, finger, motion.q[0]))
    assert far > 0.02  # at rest the tips are apart: the motion goes somewhere
    assert (motion.q >= master.lower_rad - 1e-12).all()
    assert (motion.q <= master.upper_rad + 1e-12).all()
    np.testing.assert_array_equal(motion.q[0], rest_pose(master))
    np.testing.assert_array_equal(motion.q, motion.q[::-1])  # there and back the same way
    steps = np.abs(np.diff(motion.q, axis=0)).max(axis=1)
    assert steps.max() < 0.05 and steps[0] < steps.max() / 50  # eased: slow at rest


def test_pinches_are_reproducible_by_seed_and_differ_between_seeds(master):
    a = pinch_motion(master, np.random.default_rng(3), "middle")
    b = pinch_motion(master, np.random.default_rng(3), "middle")
    c = pinch_motion(master, np.random.default_rng(4), "middle")
    np.testing.assert_array_equal(a.q, b.q)
    assert np.abs(a.q - c.q).max() > 0.05
    assert set(a.pair) == {"middle"}


def test_random_motion_is_smooth_and_within_limits(master):
    motion = random_motion(master, np.random.default_rng(8), keys=5, frames_per_key=50)
    assert motion.q.shape == (251, 20)
    assert (motion.q >= master.lower_rad - 1e-12).all()
    assert (motion.q <= master.upper_rad + 1e-12).all()
    vel = np.diff(motion.q, axis=0)
    assert np.abs(np.diff(vel, axis=0)).max() < 0.01  # no kinks: velocity changes gradually
    spread = motion.q.max(axis=0) - motion.q.min(axis=0)
    assert (spread[master.upper_rad > master.lower_rad] > 0).all()


@pytest.mark.slow
def test_motion_cli_pinches_and_bad_input(tmp_path):
    out = tmp_path / "p.csv"
    result = runner.invoke(
        app, ["motion", "pinches", "--count", "2", "--seed", "5", "-o", str(out)]
    )
    assert result.exit_code == 0, result.output
    q = np.loadtxt(out, delimiter=",", skiprows=1)
    assert q.shape == (802, 20)
    assert "seed 5: thumb-" in result.stderr and "contact at row 601" in result.stderr
    result = runner.invoke(app, ["motion", "pinches", "--finger", "thumb"])
    assert result.exit_code == 2 and "valid: index, middle, ring, little" in result.stderr
    result = runner.invoke(app, ["motion", "pinches", "--frames", "400"])
    assert result.exit_code == 2 and "odd" in result.stderr


def test_evaluate_pinches_refuses_motions_that_do_not_match_the_seeds(seed_mapper):
    """Motions drawn once and handed in (draw_pinches) must be one per seed: a mismatch is
    refused in one line, not measured against the wrong seed."""
    from hhm_cli.errors import HhmError
    from hhm_cli.evaluation.pinches import draw_pinches, evaluate_pinches

    motions = draw_pinches(seed_mapper, [1001])
    with pytest.raises(HhmError, match=r"1 motions for 2 seeds \(one motion per seed"):
        evaluate_pinches(seed_mapper, [1001, 1002], motions=motions)
    (drawn,) = evaluate_pinches(seed_mapper, [1001], motions=motions)
    (fresh,) = evaluate_pinches(seed_mapper, [1001])
    assert drawn == fresh


def test_evaluate_pinches_measures_the_contact_gap_independently(seed_mapper):
    """The evaluator's gap is the slave tips' distance at the contact row: recomputed here
    from the mapped joints with the slave's Pinocchio model through a fresh chain build."""
    from hhm_cli.evaluation.pinches import evaluate_pinches, slave_finger_of
    from hhm_cli.model.kinematics import build_hand

    (outcome,) = evaluate_pinches(seed_mapper, [1001])
    motion = pinch_motion(seed_mapper.master, np.random.default_rng(1001))
    q = seed_mapper.map_batch(motion.q).q_slave[motion.contact_rows[0]]
    slave = build_hand(seed_mapper.pair.slave)
    finger = slave_finger_of(seed_mapper, outcome.finger)
    gap = np.linalg.norm(_tip(slave, "thumb", q) - _tip(slave, finger, q)) * 1e3
    assert outcome.gap_mm == pytest.approx(gap, abs=1e-9)
    assert set(outcome.step_ratio) == set(slave.slices)
    assert 0.0 < outcome.max_gain_step <= 1.0


@pytest.mark.slow
@pytest.mark.parametrize(
    ("kind", "seed"), [("tripod", 21), ("tripod", 22), ("two", 23), ("two", 24)]
)
def test_tripods_put_the_thumb_between_two_finger_tips(master, kind, seed):
    """A tripod (two neighbouring fingers) or two pinches at once (any two): at the contact
    row, by Pinocchio's FK, the two finger tips are at most 16 mm apart (two fingertip radii)
    and the thumb tip is at their midpoint; the motion stays within the limits."""
    from hhm_cli.evaluation.motion import TRIPOD_SPAN_M

    motion = pinch_motion(master, np.random.default_rng(seed), kind=kind)
    (row,) = motion.contact_rows
    a, b = motion.fingers_at(0)
    roles = [r for r in master.hand.roles if r != "thumb"]
    if kind == "tripod":
        assert abs(roles.index(a) - roles.index(b)) == 1
    tip_a, tip_b = _tip(master, a, motion.q[row]), _tip(master, b, motion.q[row])
    assert np.linalg.norm(tip_a - tip_b) <= TRIPOD_SPAN_M + 1e-12
    middle = 0.5 * (tip_a + tip_b)
    assert np.linalg.norm(_tip(master, "thumb", motion.q[row]) - middle) <= CONTACT_TOL_M
    assert (motion.q >= master.lower_rad - 1e-12).all()
    assert (motion.q <= master.upper_rad + 1e-12).all()


def test_evaluate_tripods_reports_the_masters_gap_too(seed_mapper):
    """For a tripod the master's thumb-finger gap at contact is half the finger tips'
    distance (not 0), and the evaluator reports it beside the slave's; the CLI's worst line
    then measures the slave against it."""
    from hhm_cli.evaluation.pinches import evaluate_pinches

    (outcome,) = evaluate_pinches(seed_mapper, [31], kind="tripod")
    paired = tuple(p.master_finger for p in seed_mapper.pair_runtimes)
    motion = pinch_motion(
        seed_mapper.master, np.random.default_rng(31), fingers=paired, kind="tripod"
    )
    row = motion.contact_rows[0]
    a, b = motion.fingers_at(0)
    half = (
        np.linalg.norm(
            _tip(seed_mapper.master, a, motion.q[row]) - _tip(seed_mapper.master, b, motion.q[row])
        )
        / 2
    )
    assert outcome.master_gap_mm == pytest.approx(half * 1e3, abs=0.02)
    assert outcome.finger == f"{a}+{b}"
    result = runner.invoke(
        app, ["evaluate", "pinches", "--kind", "tripod", "--count", "1", "--seed", "31"]
    )
    assert result.exit_code == 0, result.output
    assert "worst: gap off the master's" in result.stdout
    result = runner.invoke(app, ["motion", "pinches", "--kind", "triangle"])
    assert result.exit_code == 2 and "valid: pinch, tripod, two" in result.stderr


def test_a_tripods_second_finger_keeps_its_place_relative_to_the_thumb(seed_mapper):
    """Generated tripods (seeds 3400-3409, which chose nothing). Where, at the contact, both
    pairs are in their hulls (k = 1) and the slave reaches its targets, the second finger's
    tip relative to the thumb's tip is its pair's Cartesian map (eqs. 22-23, its linear part)
    of the master's relative position: the thumb follows one pair, and the other finger keeps
    its place relative to where the thumb actually is. Tips by Pinocchio FK."""
    from hhm_cli.evaluation.motion import pinch_motion

    paired = tuple(p.master_finger for p in seed_mapper.pair_runtimes)
    pairs = {p.master_finger: (j, p) for j, p in enumerate(seed_mapper.pair_runtimes)}
    master, slave = seed_mapper.master, seed_mapper.slave
    checked = 0
    for seed in range(3400, 3410):
        motion = pinch_motion(master, np.random.default_rng(seed), fingers=paired, kind="tripod")
        row = motion.contact_rows[0]
        result = seed_mapper.map_batch(motion.q)
        thumb_pair = result.thumb_pair[row]
        for finger in motion.fingers_at(0):
            j, p = pairs[finger]
            if j == thumb_pair or result.k[row, j] < 1.0:
                continue
            roles = [r for r in slave.slices if r != "thumb"]
            s_role = next(r for r in roles if seed_mapper.pair.finger_map[r] == finger)
            miss = result.ik_residual_m[row, result.fingers.index(s_role)]

            def tip(kin, role, q):
                return kin.finger(role).tip_pose(q[kin.slices[role]])[1]

            m_rel = tip(master, finger, motion.q[row]) - tip(master, "thumb", motion.q[row])
            s_rel = tip(slave, s_role, result.q_slave[row]) - tip(
                slave, "thumb", result.q_slave[row]
            )
            # off by no more than the finger's own IK miss of its target
            assert np.linalg.norm(s_rel - p.cartesian.linear @ m_rel) <= miss + 1e-9, seed
            checked += 1
    assert checked >= 3


def test_a_tripod_needs_two_fingers(master):
    """A tripod or two pinches at once with one finger to draw from is refused in one line."""
    from hhm_cli.errors import HhmError

    for kind in ("tripod", "two"):
        with pytest.raises(HhmError, match=f"a {kind} needs two fingers besides the thumb"):
            pinch_motion(master, np.random.default_rng(0), kind=kind, fingers=("index",))

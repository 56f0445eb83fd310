"""The step floor (hhm_cli/evaluation/step_floor.py): what no mapping can go under.

Each test checks the floor against something it does not compute itself: a configuration
that is a pinch by construction (distance 0, and at most the displacement put into it), a
global optimiser (differential evolution) that must find nothing inside the floor's box, and
the mapper's own measured steps, which a true floor can never exceed.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import differential_evolution, least_squares

from hhm_cli.errors import HhmError
from hhm_cli.evaluation.motion import pinch_motion
from hhm_cli.evaluation.pinches import evaluate_motion
from hhm_cli.evaluation.step_floor import (
    BISECTIONS,
    GAP_M,
    motion_floor,
    pinch_distance_rad,
    target_distance_rad,
)

FINGER = "middle"


def _columns(slave, role):
    return np.arange(len(slave.joint_names))[slave.slices[role]]


def _slave_pinch(slave, rng) -> np.ndarray:
    """A slave configuration whose thumb tip is on the middle tip: the finger drawn within
    its limits, the thumb by bounded least squares; drawn again until it touches."""
    thumb, finger = slave.finger("thumb"), slave.finger(FINGER)
    for _ in range(100):
        q = np.clip(np.zeros(len(slave.joint_names)), slave.lower_rad, slave.upper_rad)
        q_f = rng.uniform(finger.lower_rad, finger.upper_rad)
        tip = finger.tip_positions(q_f[None])[0]
        sol = least_squares(
            lambda x, tip=tip: thumb.tip_positions(x[None])[0] - tip,
            rng.uniform(thumb.lower_rad, thumb.upper_rad),
            bounds=(thumb.lower_rad, thumb.upper_rad),
        )
        if np.linalg.norm(sol.fun) < 1e-7:
            q[slave.slices[FINGER]] = q_f
            q[slave.slices["thumb"]] = sol.x
            return q
    raise AssertionError("no slave pinch drawn")


def _resolution(slave) -> float:
    return float(np.max(slave.upper_rad - slave.lower_rad)) / 2**BISECTIONS


def test_a_pinch_is_at_distance_zero_and_a_displaced_one_at_most_its_displacement(seed_mapper):
    slave = seed_mapper.slave
    q = _slave_pinch(slave, np.random.default_rng(7))
    rng = np.random.default_rng(0)
    assert pinch_distance_rad(seed_mapper, FINGER, q, rng) == 0.0
    # Move one finger joint by 0.3 rad (inside its range): going back is one way to pinch.
    j = _columns(slave, FINGER)[1]
    moved = q.copy()
    moved[j] += 0.3 if moved[j] + 0.3 <= slave.upper_rad[j] else -0.3
    distance = pinch_distance_rad(seed_mapper, FINGER, moved, rng)
    assert 0.0 < distance <= 0.3 + _resolution(slave)


def test_no_pinch_lies_inside_the_box_the_floor_found_by_a_global_search(seed_mapper):
    slave = seed_mapper.slave
    thumb, finger = slave.finger("thumb"), slave.finger(FINGER)
    cols = np.r_[_columns(slave, "thumb"), _columns(slave, FINGER)]
    q_from = np.clip(np.zeros(len(slave.joint_names)), slave.lower_rad, slave.upper_rad)
    distance = pinch_distance_rad(seed_mapper, FINGER, q_from, np.random.default_rng(0))
    assert 0.05 < distance < np.inf
    n_t = thumb.n_joints

    def gaps(x: np.ndarray) -> np.ndarray:  # (8, S) -> (S,), vectorised for the optimiser
        x = np.atleast_2d(x.T)
        return np.linalg.norm(
            thumb.tip_positions(x[:, :n_t]) - finger.tip_positions(x[:, n_t:]), axis=1
        )

    lo = np.maximum(slave.lower_rad[cols], q_from[cols] - 0.9 * distance)
    hi = np.minimum(slave.upper_rad[cols], q_from[cols] + 0.9 * distance)
    best = differential_evolution(
        gaps, list(zip(lo, hi)), seed=1, vectorized=True, updating="deferred", tol=1e-10,
        maxiter=400, popsize=30,
    )  # fmt: skip
    assert best.fun > GAP_M, best.fun


def test_a_reachable_target_is_reached_within_the_floor_and_not_inside_it(seed_mapper):
    slave = seed_mapper.slave
    chain = slave.finger(FINGER)
    rng = np.random.default_rng(3)
    target = chain.tip_positions(rng.uniform(chain.lower_rad, chain.upper_rad)[None])[0]
    q_from = np.clip(np.zeros(len(slave.joint_names)), slave.lower_rad, slave.upper_rad)
    distance = target_distance_rad(seed_mapper, FINGER, q_from, target, rng)
    assert 0.05 < distance < np.inf
    start = q_from[slave.slices[FINGER]]

    def misses(x: np.ndarray) -> np.ndarray:
        return np.linalg.norm(chain.tip_positions(np.atleast_2d(x.T)) - target, axis=1)

    lo = np.maximum(chain.lower_rad, start - 0.9 * distance)
    hi = np.minimum(chain.upper_rad, start + 0.9 * distance)
    best = differential_evolution(
        misses, list(zip(lo, hi)), seed=1, vectorized=True, updating="deferred", tol=1e-10
    )
    assert best.fun > 1e-4  # nothing inside reaches it (the floor's slack is 0.1 mm)


@pytest.mark.parametrize("seed", [3002, 3004])
def test_the_mapper_never_steps_below_the_floor_of_any_mapping(seed_mapper, seed):
    """A true floor bounds every mapping that closes the pinch from below, hhm's included:
    its measured largest step ratio (evaluate_motion, its own code path) is at least the
    floor wherever it closes the pinch to GAP_M. Seeds 3002 and 3004 are judged seeds."""
    paired = tuple(p.master_finger for p in seed_mapper.pair_runtimes)
    motion = pinch_motion(seed_mapper.master, np.random.default_rng(seed), fingers=paired)
    outcome = evaluate_motion(seed_mapper, motion, seed, floor=True)
    assert outcome.gap_mm <= GAP_M * 1e3
    floor = outcome.floor
    assert (
        0.0 < floor.any_ratio <= max(outcome.step_ratio["thumb"], outcome.step_ratio[floor.finger])
    )
    # The paper's floor pins each tip to its eq. (22)-(23) target where k first reaches 1,
    # which is closer to the band's edge than the contact: the travel is shorter.
    approach = floor.paper[0]
    assert approach.edge_row == floor.any_mapping[0].edge_row
    assert approach.edge_row < approach.target_row <= floor.any_mapping[0].target_row


def test_the_floor_is_for_a_single_pinch(seed_mapper):
    paired = tuple(p.master_finger for p in seed_mapper.pair_runtimes)
    motion = pinch_motion(
        seed_mapper.master, np.random.default_rng(1), fingers=paired, kind="tripod"
    )
    with pytest.raises(HhmError, match="single pinch"):
        motion_floor(seed_mapper, motion, "index")


def test_evaluate_floor_prints_the_floors_and_refuses_a_tripod_before_loading(seed_build):
    from typer.testing import CliRunner

    from hhm_cli.cli import app

    runner = CliRunner()
    args = ["evaluate", "pinches", "--count", "1", "--seed", "3002", "--floor"]
    result = runner.invoke(app, [*args, "--artifact", str(seed_build.path)])
    assert result.exit_code == 0, result.output
    header, row = result.stdout.splitlines()[:2]
    assert header.split()[-5:] == ["floor", "paper", "T", "paper", "F"]
    floor_any = float(row.split()[-3])
    step_ratios = [float(v) for v in row.split()[4:-4]]
    assert 0.0 < floor_any <= max(step_ratios)
    assert "step floor: any mapping" in result.stdout
    bad = runner.invoke(app, [*args, "--kind", "tripod", "--artifact", "/nonexistent.h5"])
    assert bad.exit_code == 2
    assert "--floor needs --kind pinch" in bad.stderr


def test_a_frame_where_the_master_holds_still_voids_the_floor_on_its_side(seed_mapper):
    """The step ratio skips frames where the master does not move, so a mapping may move
    freely there and no floor holds across one: the approach loses its floor, the departure
    keeps it."""
    import dataclasses

    paired = tuple(p.master_finger for p in seed_mapper.pair_runtimes)
    motion = pinch_motion(seed_mapper.master, np.random.default_rng(3002), fingers=paired)
    contact = motion.contact_rows[0]
    q = np.insert(motion.q, contact - 1, motion.q[contact - 1], axis=0)
    held = dataclasses.replace(
        motion, q=q, pair=(*motion.pair, motion.pair[-1]), contact_rows=(contact + 1,)
    )
    floor = motion_floor(seed_mapper, held, "index")
    assert floor.any_mapping[0].edge_row == -1 and floor.any_mapping[0].ratio == 0.0
    assert floor.any_mapping[1].ratio > 0.0

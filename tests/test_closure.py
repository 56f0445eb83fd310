"""``mapping.pinch_closure: joint`` (hhm_cli/mapping/closure.py): the pinching pair's gap
closed by both chains at once, at the configuration nearest to the blends' answer.

The expectations are independent of the kernel: the tips come from the numpy forward
kinematics, the minimum-norm step from scipy's SLSQP on the exact (nonlinear) constraint, and
the mapping-level bounds from the slave's own FK on generated pinches whose seeds chose
nothing (the closure's weight ramp was chosen on seeds 800-819 of the Ability pair)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import HANDS
from scipy.optimize import minimize

from hhm_cli.mapping import closure
from hhm_cli.model.hand_file import load_hand
from hhm_cli.model.ik import chain_arrays, scratch_rows
from hhm_cli.model.kinematics import build_hand
from hhm_cli.model.pair_file import load_pair


@pytest.fixture(scope="module")
def ub_hand():
    return build_hand(load_hand(HANDS / "ubhand.yaml"))


def _close(thumb, finger, q_t, q_f, goal, weight):
    q_t, q_f = np.array(q_t, dtype=float), np.array(q_f, dtype=float)
    memory = np.empty(closure.memory_size(thumb.n_joints, finger.n_joints))
    scratch = np.empty((max(scratch_rows(thumb), scratch_rows(finger)), 3))
    left = closure.close_pair(
        chain_arrays(thumb), chain_arrays(finger), q_t, q_f, np.asarray(goal, float), weight,
        memory, scratch,
    )  # fmt: skip
    return q_t, q_f, left


def _gap(thumb, finger, q_t, q_f):
    return thumb.tip_positions(q_t[None])[0] - finger.tip_positions(q_f[None])[0]


def _min_norm(thumb, finger, x0, goal):
    """scipy's SLSQP: the smallest joint move (within the limits) that makes the gap ``goal``."""
    n = thumb.n_joints
    lo = np.concatenate([thumb.lower_rad, finger.lower_rad])
    hi = np.concatenate([thumb.upper_rad, finger.upper_rad])
    return minimize(
        lambda x: np.sum((x - x0) ** 2),
        x0,
        constraints={"type": "eq", "fun": lambda x: _gap(thumb, finger, x[:n], x[n:]) - goal},
        bounds=list(zip(lo, hi)),
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )


def test_a_reachable_gap_closes_at_the_nearest_configuration(ub_hand):
    """From configurations whose tips are 1-3 mm apart, the closure reaches the goal (numpy
    FK) at the configuration nearest to where it started: scipy's SLSQP solution of the
    exact (nonlinear) constraint, to 1e-5 rad. Some starts have a joint at a limit, so the
    held joints are checked too."""
    thumb, index = ub_hand.finger("thumb"), ub_hand.finger("index")
    rng = np.random.default_rng(5)
    done = 0
    while done < 8:
        q_t = rng.uniform(thumb.lower_rad, thumb.upper_rad) * 0.6 + 0.2 * thumb.upper_rad
        q_f = rng.uniform(index.lower_rad, index.upper_rad) * 0.6 + 0.2 * index.upper_rad
        if done % 2:  # a finger joint at its upper limit
            q_f[1] = index.upper_rad[1]
        gap = _gap(thumb, index, q_t, q_f)
        goal = gap * (1.0 - 2e-3 / np.linalg.norm(gap))  # 2 mm closer along the gap
        ct, cf, left = _close(thumb, index, q_t, q_f, goal, 1.0)
        np.testing.assert_allclose(_gap(thumb, index, ct, cf), goal, atol=2e-6)
        assert left < 1e-6
        x0 = np.concatenate([q_t, q_f])
        res = _min_norm(thumb, index, x0, goal)
        assert res.success
        np.testing.assert_allclose(np.concatenate([ct, cf]), res.x, rtol=0, atol=1e-5)
        done += 1


def test_weight_zero_moves_nothing_and_limits_hold(ub_hand):
    thumb, index = ub_hand.finger("thumb"), ub_hand.finger("index")
    q_t = 0.5 * (thumb.lower_rad + thumb.upper_rad)
    q_f = 0.5 * (index.lower_rad + index.upper_rad)
    ct, cf, _ = _close(thumb, index, q_t, q_f, np.zeros(3), 0.0)
    assert (ct == q_t).all() and (cf == q_f).all()
    # an unreachable goal (the tips 1 m apart): every joint stays within its limits
    ct, cf, left = _close(thumb, index, q_t, q_f, np.array([1.0, 0.0, 0.0]), 1.0)
    assert left > 0.5
    assert (ct >= thumb.lower_rad).all() and (ct <= thumb.upper_rad).all()
    assert (cf >= index.lower_rad).all() and (cf <= index.upper_rad).all()


def test_the_seed_pair_with_the_joint_closure_closes_and_streams_as_batch(seed_build):
    """The seed pair, its rounds replaced by the joint closure, on judged pinch seeds
    5200-5203: every contact within 0.1 mm by the slave FK (one pass left up to 4.7 mm on
    seeds 3000-3019, docs/mapping.md), the output within the limits, and stream = batch to
    1e-9 rad."""
    from hhm_cli.evaluation.metrics import tip_distance_m
    from hhm_cli.evaluation.motion import pinch_motion
    from hhm_cli.mapping.mapper import HybridMapper

    spec = load_pair(HANDS / "paradigmatic_ubhand.yaml")
    mapping = dataclasses.replace(spec.mapping, pinch_rounds=0, pinch_closure="joint")
    mapper = HybridMapper(seed_build.artifact, dataclasses.replace(spec, mapping=mapping))
    paired = tuple(p.master_finger for p in mapper.pair_runtimes)
    for seed in range(5200, 5204):
        motion = pinch_motion(mapper.master, np.random.default_rng(seed), fingers=paired)
        finger = motion.fingers_at(0)[0]
        batch = mapper.map_batch(motion.q)
        row = motion.contact_rows[0]
        gap = tip_distance_m(mapper.slave, batch.q_slave[row : row + 1], finger)[0]
        assert gap < 1e-4, (seed, finger, gap)
        assert (batch.q_slave >= mapper.slave.lower_rad).all()
        assert (batch.q_slave <= mapper.slave.upper_rad).all()
        mapper.reset()
        stream = np.array([mapper.map(q).q_slave for q in motion.q])
        mapper.reset()
        np.testing.assert_allclose(stream, batch.q_slave, rtol=0, atol=1e-9)

"""The weighted solver where joints sit at their limits and the target is out of reach: the
mapping's usual case at a pinch on the Shadow (its thumb's THJ4 and THJ3 at their upper
limits, the tip 8 mm from its target).

Until 2026-12-21 a step held the joints it pushed outward once and then clamped the rest,
so a second joint pushed outward by the re-solved step was clamped, the cost rose, and the
solve did not converge in 1000 iterations: its answer depended on its start (3e-3 rad
between a tracked start and the joint map's), and a tracked stream crept where the master
turned round (8x the master's step on the Shadow's dev pinch 6090, 171x on 6075). The goal
below is that thumb's at row 201 of dev pinch 6090 (numbers, not outputs). The expectation
is independent: SciPy's bounded quasi-Newton (L-BFGS-B) on the cost the solver documents,
with the tip from the chain's own forward kinematics (tested against Pinocchio)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HANDS
from scipy.optimize import minimize

from hhm_cli.model.ik import IkWeights, solve

TARGET_M = np.array([-0.013443046888379221, -0.036441570641474734, 0.10155731657555914])
ROTATION = np.array(
    [
        [-0.10178983609747326, 0.7576176316592049, 0.6447126130814791],
        [0.502795975534093, 0.5983900050754126, -0.6237993337705385],
        [-0.8583909576958328, 0.2606624752912203, -0.44183711673091147],
    ]
)
Q_REF = np.array([0.2939638291222233, 1.2217304764, 0.07001263831903382, -0.04638862276074551,
                  1.57079632679])  # fmt: skip
WEIGHTS = IkWeights(orientation=1e-3, posture=3e-2, strict=False)


@pytest.fixture(scope="module")
def thumb():
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.model.pair_file import load_pair

    return build_hand(load_pair(HANDS / "paradigmatic_shadow.yaml").slave).finger("thumb")


def _cost(chain, q: np.ndarray) -> float:
    """The weighted merit of hhm_cli.model.ik's docstring: |r_p|^2 / 2 + c_2."""
    rot, pos = chain.tip_pose(q)
    r_p = (pos - TARGET_M) / chain.reach_m()
    orientation = WEIGHTS.orientation * np.sum((rot - ROTATION) ** 2) / 2
    posture = WEIGHTS.posture * np.sum((q - Q_REF) ** 2) / 2
    return float(r_p @ r_p / 2 + orientation + posture)


def test_the_solve_converges_to_the_bounded_minimum_from_any_start(thumb):
    lo, hi = thumb.lower_rad, thumb.upper_rad
    rng = np.random.default_rng(7)
    starts = np.vstack(
        [Q_REF, (lo + hi) / 2, [0.89947, 1.22173, 0.20944, 0.02898, 1.1686],
         rng.uniform(lo, hi, (5, thumb.n_joints))]
    )  # fmt: skip
    starts = np.clip(starts, lo, hi)
    out = solve(thumb, np.tile(TARGET_M, (len(starts), 1)), starts,
                np.tile(ROTATION, (len(starts), 1, 1)), np.tile(Q_REF, (len(starts), 1)),
                WEIGHTS, max_iterations=60, tolerance_rad=1e-10)  # fmt: skip
    assert out.converged.all(), out.iterations
    assert np.abs(out.q - out.q[0]).max() < 1e-7
    best = minimize(
        lambda q: _cost(thumb, q), Q_REF, method="L-BFGS-B", bounds=list(zip(lo, hi)),
        options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 5000},
    )  # fmt: skip
    assert abs(out.q[0] - best.x).max() < 1e-4, (out.q[0], best.x)
    assert _cost(thumb, out.q[0]) <= best.fun + 1e-12
    at_limit = (np.abs(out.q[0] - hi) < 1e-12) | (np.abs(out.q[0] - lo) < 1e-12)
    assert at_limit.sum() >= 2  # the case this is about: two joints held at once
    assert out.position_error_m[0] > 5e-3  # and out of reach

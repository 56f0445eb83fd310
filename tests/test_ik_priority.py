"""Strict position priority (paper footnote 2): orientation and posture act only in the
position's null space, so a reachable target is met whatever their weights, and among the
exact solutions the secondary objective is minimised (checked against SciPy's SLSQP)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HANDS
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from hhm_cli.model.ik import IkWeights, solve


@pytest.fixture(scope="module")
def slave():
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.model.pair_file import load_pair

    return build_hand(load_pair(HANDS / "paradigmatic_ubhand.yaml").slave)


def _problems(chain, seed, count=300):
    """Targets reachable by construction (tips of in-limit configurations), orientation
    targets 0.5 rad off the reachable ones, posture references anywhere in the limits, and
    starts 0.2 rad from a solution."""
    rng = np.random.default_rng(seed)
    q_true = rng.uniform(chain.lower_rad, chain.upper_rad, (count, chain.n_joints))
    poses = [chain.tip_pose(q) for q in q_true]
    pos = np.array([p for _, p in poses])
    rot = np.array(
        [r @ Rotation.from_rotvec(rng.normal(size=3) * 0.5).as_matrix() for r, _ in poses]
    )
    start = q_true + rng.normal(size=q_true.shape) * 0.2
    ref = rng.uniform(chain.lower_rad, chain.upper_rad, q_true.shape)
    return pos, rot, start, ref


@pytest.mark.parametrize("role", ["index", "thumb"])
@pytest.mark.parametrize("weight", [1e-4, 1e-2, 1.0, 100.0])
def test_reachable_targets_are_met_whatever_the_secondary_weights(slave, role, weight):
    """Seeds 31-32 here chose nothing: the weights span six decades."""
    chain = slave.finger(role)
    pos, rot, start, ref = _problems(chain, 31 if role == "index" else 32)
    alone = solve(chain, pos, start, max_iterations=200)
    reachable = alone.position_error_m < 1e-9  # position alone meets it from this start
    assert reachable.mean() > 0.95
    strict = solve(chain, pos, start, rot, ref, IkWeights(weight, weight, strict=True), 200)
    met = strict.position_error_m[reachable] <= 1e-6
    assert met.mean() >= 0.99, np.sort(strict.position_error_m[reachable])[-5:]
    assert np.median(strict.position_error_m[reachable]) <= 1e-9
    assert (strict.q >= chain.lower_rad).all() and (strict.q <= chain.upper_rad).all()
    weighted = solve(chain, pos, start, rot, ref, IkWeights(weight, weight, strict=False), 200)
    if weight >= 1e-2:  # soft priority gives way: what strict priority is for
        assert np.median(weighted.position_error_m[reachable]) > 1e-4


def test_strict_minimises_the_posture_over_the_exact_solutions(slave):
    """A 4-joint finger and a 3-D target leave one redundant direction: strict priority with
    the posture term alone must end at a (local) minimum of the posture over the exact,
    in-limit solutions. Checked by a constrained optimiser (SciPy's SLSQP, the tip as an
    equality constraint, the limits as bounds) started from our answer: it finds nothing
    better nearby."""
    chain = slave.finger("index")
    assert chain.n_joints == 4
    pos, _, start, _ = _problems(chain, 41, count=40)
    rng = np.random.default_rng(42)
    compared = 0
    for p, q0 in zip(pos, start):
        ref = np.clip(q0 + rng.normal(size=4) * 0.3, chain.lower_rad, chain.upper_rad)
        res = solve(chain, p, q0, None, ref, IkWeights(0.0, 1e-3, strict=True), 300)
        assert res.converged[0]
        if res.position_error_m[0] > 1e-9:
            continue
        ours = res.q[0]
        opt = minimize(
            lambda q, ref=ref: 0.5 * np.sum((q - ref) ** 2),
            ours,
            jac=lambda q, ref=ref: q - ref,
            method="SLSQP",
            bounds=list(zip(chain.lower_rad, chain.upper_rad)),
            constraints=[{"type": "eq", "fun": lambda q, p=p: chain.tip_positions(q[None])[0] - p}],
            options={"ftol": 1e-15, "maxiter": 500},
        )
        exact = np.linalg.norm(chain.tip_positions(opt.x[None])[0] - p) <= 1e-9
        if not (opt.success and exact):
            continue
        assert 0.5 * np.sum((ours - ref) ** 2) <= 0.5 * np.sum((opt.x - ref) ** 2) + 1e-6
        assert np.abs(opt.x - ours).max() < 0.05  # SLSQP stayed at (or next to) our answer
        compared += 1
    assert compared >= 25  # most problems were compared, not skipped


def test_strict_is_chosen_in_the_pair_file(write_yaml):
    import yaml

    from hhm_cli.errors import HandFileError
    from hhm_cli.model.pair_file import load_pair

    doc = yaml.safe_load((HANDS / "paradigmatic_ubhand.yaml").read_text())
    doc["master"], doc["slave"] = str(HANDS / "paradigmatic.yaml"), str(HANDS / "ubhand.yaml")
    doc.setdefault("mapping", {})["priority"] = "strict"
    assert load_pair(write_yaml("p.yaml", doc)).mapping.priority == "strict"
    doc["mapping"]["priority"] = "hard"
    with pytest.raises(
        HandFileError, match=r"mapping\.priority: .hard. is not one of: weighted, strict"
    ):
        load_pair(write_yaml("q.yaml", doc))


def test_the_batch_and_the_compiled_pick_agree():
    """The multi-start winner: the compiled rule (stream) and the vectorised one (batch) are
    one rule, checked on random errors and costs, ties and near-ties included."""
    from hhm_cli.model.ik import SELECT_TOL_M, pick, pick_rows

    rng = np.random.default_rng(12)
    err = np.abs(rng.normal(scale=2 * SELECT_TOL_M, size=(3, 500)))
    err[:, :50] = 0.0  # exact ties in position
    cost = rng.random((3, 500))
    cost[:, 50:80] = 0.5  # ties in cost: the first wins in both
    for strict in (True, False):
        rows = pick_rows(err, cost, strict)
        one = [pick(err[:, r].copy(), cost[:, r].copy(), strict) for r in range(500)]
        np.testing.assert_array_equal(rows, one)

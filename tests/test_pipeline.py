"""The compiled per-frame pipeline (issue 14): each test checks the compiled path against
something computed another way (numpy, finite differences, another start rule)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import HANDS, ROOT


def test_gauge_lookup_equals_the_full_pass_bit_for_bit(seed_mapper):
    """The cube-map candidate sets never drop the maximising facet: the same sigma as a pass
    over every facet in the same arithmetic order, on random directions and on the awkward
    ones (axes, cube edges and corners, cell boundaries, zero)."""
    from hhm_cli.build.hull import GAUGE_CELLS, gauge_cells, gauge_value

    rng = np.random.default_rng(11)
    edges = np.linspace(-1.0, 1.0, GAUGE_CELLS + 1)
    awkward = [np.zeros(3), *np.eye(3), *(-np.eye(3)), np.ones(3), np.array([1.0, -1.0, 1.0])]
    awkward += [np.array([1.0, e, -e]) for e in edges] + [np.array([e, -1.0, 0.3]) for e in edges]
    points = np.vstack([rng.normal(size=(4000, 3)), np.array(awkward) * 0.01])
    for p in seed_mapper.pair_runtimes:
        normals = p.transition.gauge_normals
        start, facets = gauge_cells(normals)
        full = (
            normals[None, :, 0] * points[:, None, 0] + normals[None, :, 1] * points[:, None, 1]
        ) + normals[None, :, 2] * points[:, None, 2]
        expected = np.where(np.abs(points).max(axis=1) == 0.0, 0.0, full.max(axis=1))
        got = np.array([gauge_value(normals, start, facets, GAUGE_CELLS, *x) for x in points])
        np.testing.assert_array_equal(got, expected)
        assert np.diff(start).mean() < 0.2 * len(normals)  # it does prune


@pytest.mark.parametrize("transition", ["radial", "rbf"])
def test_compiled_transition_equals_the_numpy_one(
    seed_build, seed_pair, reference_motion, transition
):
    """f of every pair in the compiled frame equals min(f_T, f_F) from the numpy transition
    classes on the master tips (eqs. 10-11), radial and RBF alike."""
    from hhm_cli.mapping.mapper import HybridMapper

    pair = dataclasses.replace(
        seed_pair, mapping=dataclasses.replace(seed_pair.mapping, transition=transition)
    )
    mapper = HybridMapper(seed_build.artifact, pair)
    q = reference_motion[::4]
    batch = mapper.map_batch(q)
    master = mapper.master
    tips = {f.role: f.tip_positions(q[:, master.slices[f.role]]) for f in master.fingers}
    for j, p in enumerate(mapper.pair_runtimes):
        expected = np.minimum(
            p.transition.value(tips["thumb"]), p.transition.value(tips[p.master_finger])
        )
        np.testing.assert_allclose(batch.f[:, j], expected, rtol=0, atol=1e-9)
        assert (batch.f[:, j] > 0).any() and (batch.f[:, j] < 1).any()


_HARNESS = []


def _model_and_gradient(chain, target, q):
    """The weighted objective's cost, gradient and Newton matrix at q (the kernel's)."""
    from hhm_cli.model.ik import chain_arrays

    if not _HARNESS:  # compiled once per test session
        import numba

        from hhm_cli.model.ik import _model

        @numba.njit
        def run(ch, target, q):
            n = q.shape[0]
            work = (
                np.empty((3, 3)),
                np.empty(3),
                np.empty((3, n)),
                np.empty((3, n)),
                np.empty(3),
                np.empty((n, n)),
                np.empty(n),
                np.empty((2 * ch[0].shape[0] + 7, 3)),
                np.empty((n, n)),
            )
            goal = (target, np.eye(3), False, q, False, 0.0, 0.0, 0.0)
            _, cost = _model((ch[0], ch[1], ch[2], ch[3], ch[6]), goal, q, work)
            return cost, work[6].copy(), work[5] + work[8]

        _HARNESS.append(run)
    return _HARNESS[0](chain_arrays(chain), np.ascontiguousarray(target), np.ascontiguousarray(q))


@pytest.mark.parametrize("hand", [HANDS / "ubhand.yaml", ROOT / "tests/hands/coupled_hand.yaml"])
def test_newton_matrix_is_the_hessian(hand):
    """The weighted solver's matrix (Gauss-Newton plus the position curvature of
    ``_position_curvature``) equals central differences of its gradient, couplings included,
    at random configurations with targets 2 cm off the tip (curvature matters)."""
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand

    rng = np.random.default_rng(5)
    for finger in build_hand(load_hand(hand)).fingers:
        n = finger.n_joints
        for _ in range(3):
            q = rng.uniform(finger.lower_rad, finger.upper_rad)
            target = finger.tip_positions(q[None])[0] + rng.normal(0, 0.02, 3)
            _, _, newton = _model_and_gradient(finger, target, q)
            h = 1e-6
            numeric = np.empty((n, n))
            for j in range(n):
                e = np.zeros(n)
                e[j] = h
                numeric[:, j] = (
                    _model_and_gradient(finger, target, q + e)[1]
                    - _model_and_gradient(finger, target, q - e)[1]
                ) / (2 * h)
            np.testing.assert_allclose(newton, numeric, atol=1e-7 * max(1.0, np.abs(numeric).max()))


def test_weighted_solution_is_stationary_out_of_reach(seed_mapper):
    """With the target out of reach and a posture term, the answer is a stationary point of
    the objective: its gradient, by central differences of the cost alone, vanishes on the
    joints off their limits."""
    from hhm_cli.model.ik import IkWeights, solve

    rng = np.random.default_rng(9)
    chain = seed_mapper.slave.finger("thumb")
    q = rng.uniform(chain.lower_rad * 0.6, chain.upper_rad * 0.6, (40, chain.n_joints))
    target = chain.tip_positions(q) + rng.normal(0, 5e-3, (40, 3))
    weights = IkWeights(0.0, 3e-3)
    res = solve(chain, target, q, q_reference=q, weights=weights, max_iterations=200)
    reach = chain.reach_m()

    def cost(x, i):
        tip = chain.tip_positions(x[None])[0]
        return 0.5 * np.sum(((tip - target[i]) / reach) ** 2) + 0.5 * 3e-3 * np.sum((x - q[i]) ** 2)

    h = 1e-6
    for i in range(40):
        x = res.q[i]
        free = (x > chain.lower_rad + 1e-6) & (x < chain.upper_rad - 1e-6)
        grad = np.array(
            [(cost(x + h * e, i) - cost(x - h * e, i)) / (2 * h) for e in np.eye(len(x))]
        )
        assert np.abs(grad[free]).max() < 1e-8, (i, grad)


def test_batch_does_not_depend_on_the_number_of_threads(seed_mapper, monkeypatch):
    """The chunks are fixed, so one thread and two give the same bits."""
    import numba

    from hhm_cli.evaluation.motion import tips_to_tips

    q = tips_to_tips(3000).q
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 1)
    one = seed_mapper.map_batch(q).q_slave
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 2)
    two = seed_mapper.map_batch(q).q_slave
    np.testing.assert_array_equal(one, two)


def test_tracked_batch_agrees_with_fresh_starts(seed_mapper, reference_motion):
    """Tracking q_C from the previous row (the default) and the multi-start of every row
    (``independent=True``, another start rule) find the same solutions on the authors'
    motion."""
    tracked = seed_mapper.map_batch(reference_motion).q_slave
    fresh = seed_mapper.map_batch(reference_motion, independent=True).q_slave
    assert np.abs(tracked - fresh).max() < 1e-6


def test_stream_frames_name_a_bad_joint(seed_mapper):
    """A NaN in a stream frame is caught in the compiled call and named."""
    from hhm_cli.errors import InputDataError

    q = np.zeros(len(seed_mapper.master_joint_names))
    q[7] = np.nan
    with pytest.raises(InputDataError, match=seed_mapper.master_joint_names[7]):
        seed_mapper.map(q)
    q[7] = 0.0
    assert np.isfinite(seed_mapper.map(q).q_slave).all()


def test_compile_process_compiles_and_its_failure_is_reported():
    """The first-run helper: the real compile process exits cleanly and leaves the pipeline
    in numba's cache; a failing one gives back its last error line (the caller then compiles
    itself), and one stopped early is killed."""
    import sys

    from hhm_cli.io.warmup import BackgroundCompile
    from hhm_cli.mapping.pipeline import kernels_cached

    assert BackgroundCompile().finish() is None
    assert kernels_cached()
    failing = BackgroundCompile([sys.executable, "-c", "raise SystemExit('no compiler here')"])
    assert failing.finish() == "no compiler here"
    slow = BackgroundCompile([sys.executable, "-c", "import time; time.sleep(60)"])
    slow.stop()
    assert slow._process.returncode is not None

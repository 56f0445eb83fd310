"""The online hybrid mapping (eqs. 11-25) on the seed pair and the authors' test motion."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hhm_cli.build.hull import sigmoid_gain
from hhm_cli.errors import InputDataError
from hhm_cli.model.ik import IkWeights, solve

CONTACTS = ((100, "index"), (300, "middle"), (500, "ring"), (700, "little"))


def _tip_distance_mm(hand, q, finger):
    thumb = hand.finger("thumb").tip_positions(q[:, hand.slices["thumb"]])
    other = hand.finger(finger).tip_positions(q[:, hand.slices[finger]])
    return np.linalg.norm(thumb - other, axis=1) * 1e3


def test_pinches_close(seed_mapper, seed_batch, reference_motion):
    """Rows 100, 300, 500: slave tips within 0.05 mm (the authors' MATLAB output: 0.031,
    0.016, 0.010 mm); row 700 within the master's 2.75 mm + 1 (issue 12: 3.75 mm)."""
    for row, finger in CONTACTS:
        slave = _tip_distance_mm(seed_mapper.slave, seed_batch.q_slave[[row]], finger)[0]
        master = _tip_distance_mm(seed_mapper.master, reference_motion[[row]], finger)[0]
        limit = 0.05 if row != 700 else master + 1.0
        assert slave <= limit, (row, finger, slave)
        assert seed_batch.k[row, seed_mapper.pair_fingers.index(finger)] == 1.0


def test_joint_mapping_alone_leaves_the_gap_of_kinematics_md(seed_mapper, reference_motion):
    """Eq. (24) alone (unclamped, as the reference code): 32, 47, 52, 58 mm at the contacts,
    the gaps docs/KINEMATICS.md records of the authors' implementation."""
    expected = (32.0, 46.5, 51.8, 57.7)
    for (row, finger), mm in zip(CONTACTS, expected):
        q = seed_mapper.joint_map.apply(reference_motion[[row]])
        assert _tip_distance_mm(seed_mapper.slave, q, finger)[0] == pytest.approx(mm, abs=0.1)


def test_shape_is_kept_exactly_where_every_k_is_zero(seed_mapper, seed_batch, reference_motion):
    """k = 0: the output is the joint-mapped configuration (eq. 24, clamped), bit for bit."""
    far = (seed_batch.k == 0).all(axis=1)
    assert far.sum() > 300  # 331 of 801 with the seed pair's s = 2.2
    joint = seed_mapper.joint_map.apply_clamped(reference_motion[far])
    np.testing.assert_array_equal(seed_batch.q_slave[far], joint)
    np.testing.assert_array_equal(seed_batch.ik_residual_m[far], 0.0)


def test_gain_is_smooth_over_the_motion(seed_batch):
    """k (eq. 17) never jumps by more than 0.2 between consecutive frames."""
    assert np.abs(np.diff(seed_batch.k, axis=0)).max() <= 0.2


def test_slave_joint_steps_are_bounded_by_master_steps(seed_batch, reference_motion):
    """No slave joint moves more than 5x the largest master joint step of the frame.

    The reference thumb map makes this the hardest bound: the transition must carry the
    slave thumb up to 94 deg (thumb_1, which the map holds at 0). It holds with the seed
    pair's wide band (s = 2.2) and posture weight, and the blend IK continuous at k = 1
    (docs/mapping.md); measured 4.8x.
    """
    master_step = np.abs(np.diff(reference_motion, axis=0)).max(axis=1)
    slave_step = np.abs(np.diff(seed_batch.q_slave, axis=0))
    ratio = slave_step / np.maximum(master_step, 1e-12)[:, None]
    assert ratio.max() <= 5.0


def test_solves_stopped_at_the_iteration_cap_are_counted(seed_build, seed_pair, reference_motion):
    """A finger whose IK does not converge keeps a valid answer and is counted: with two
    iterations allowed most hull frames stop at the cap, with the shipped cap almost none."""
    import dataclasses

    from hhm_cli.mapping.mapper import HybridMapper

    capped = dataclasses.replace(
        seed_pair, mapping=dataclasses.replace(seed_pair.mapping, max_iterations=2)
    )
    short = HybridMapper(seed_build.artifact, capped)
    short.counters.ik_not_converged = 0  # the warm-up's own solves
    out = short.map_batch(reference_motion).q_slave
    lo, hi = short.slave.lower_rad, short.slave.upper_rad
    assert np.isfinite(out).all() and (out >= lo).all() and (out <= hi).all()
    assert short.counters.ik_not_converged > 400
    full = HybridMapper(seed_build.artifact, seed_pair)
    full.counters.ik_not_converged = 0
    full.map_batch(reference_motion)
    assert full.counters.ik_not_converged < 20  # 8 measured


def test_stream_and_batch_agree(seed_mapper, seed_batch, reference_motion):
    """map (warm-started frame to frame) == map_batch within 1e-6 rad on the whole motion."""
    seed_mapper.reset()
    stream = np.array([seed_mapper.map(q).q_slave for q in reference_motion])
    assert np.abs(stream - seed_batch.q_slave).max() <= 1e-6


def test_thumb_follows_the_pair_with_the_largest_gain(seed_batch):
    """Where one pair alone has k > 0, the thumb follows it; at each contact of the authors'
    motion it follows the finger the motion's key pose touches (known from the motion, not
    from the gains); where every k is 0 it follows none."""
    k = seed_batch.k
    alone = (k > 0).sum(axis=1) == 1
    assert alone.sum() > 50
    np.testing.assert_array_equal(seed_batch.thumb_pair[alone], np.argwhere(k[alone] > 0)[:, 1])
    for row, finger in CONTACTS:
        assert seed_batch.pairs[seed_batch.thumb_pair[row]] == finger
    assert (seed_batch.thumb_pair[k.max(axis=1) == 0] == -1).all()


def test_thumb_tie_goes_to_the_lower_finger(seed_build, seed_pair, reference_motion):
    """With index and middle both at k = 1 the thumb follows the index (the lower finger)."""
    import dataclasses

    from hhm_cli.build.hull import RadialTransition
    from hhm_cli.mapping.mapper import HybridMapper

    # a hull a kilometre wide: every tip is inside it, f = 1
    cube = np.vstack([np.eye(3), -np.eye(3)]) * 1e-3
    inside = RadialTransition(np.zeros(3), cube, 1.2)
    mapper = HybridMapper(seed_build.artifact, seed_pair)
    for j in (0, 1):
        mapper._pairs[j] = dataclasses.replace(mapper._pairs[j], transition=inside)
    mapper._pack()
    batch = mapper.map_batch(reference_motion[:3])
    assert (batch.k[:, :2] == 1.0).all()
    assert (batch.thumb_pair == 0).all()


def test_gain_is_the_sigmoid_of_the_pair_transition(seed_batch):
    """Eqs. (11), (17): f_TF in [0, 1] and k = (1 - cos(pi f_TF)) / 2, checked through the
    identity (1 - cos x) / 2 = sin^2(x / 2) and at hand-computed points."""
    assert seed_batch.f.min() >= 0.0 and seed_batch.f.max() <= 1.0
    np.testing.assert_allclose(seed_batch.k, np.sin(np.pi * seed_batch.f / 2) ** 2, atol=1e-15)
    np.testing.assert_allclose(
        sigmoid_gain(np.array([0.0, 1 / 3, 0.5, 2 / 3, 1.0])),
        [0.0, 0.25, 0.5, 0.75, 1.0],
        atol=1e-15,
    )


def test_master_outside_limits_is_mapped_and_reported(seed_mapper, reference_motion):
    """Row 700 has little_3 = 120 deg > 110: reported, and mapped from the raw value."""
    row = reference_motion[700]
    frame = seed_mapper.map_batch(row[None]).frame(0, seed_mapper.master_joint_names)
    assert "little_3" in frame.master_out_of_limits
    # not clamped on the master side: a different value beyond the limit maps differently
    other = row.copy()
    other[18] = np.radians(125)
    q_a = seed_mapper.joint_map.apply(row[None])[0, 18]
    q_b = seed_mapper.joint_map.apply(other[None])[0, 18]
    assert q_a != q_b


def test_single_frame_result_is_named(seed_mapper, reference_motion):
    seed_mapper.reset()
    frame = seed_mapper.map(reference_motion[100])
    assert set(frame.k) == {"index", "middle", "ring", "little"}
    assert frame.thumb_pair == "index" and frame.k["index"] == 1.0
    # Each tip misses its own eq. (23) target by 1.9 (thumb) and 2.6 mm (index): the fingers'
    # orientation weight (1e-2) holds the index's orientation, and the pinch rounds move both
    # targets together, so the tips meet 2-3 mm from eq. (23)'s point. The pinch is what is
    # kept: the gap by the slave's FK.
    assert 0.0 < frame.ik_residual_m["index"] < 5e-3 and frame.ik_residual_m["little"] == 0.0
    cols = seed_mapper.slave.slices
    thumb = seed_mapper.slave.finger("thumb").tip_pose(frame.q_slave[cols["thumb"]])[1]
    index = seed_mapper.slave.finger("index").tip_pose(frame.q_slave[cols["index"]])[1]
    assert np.linalg.norm(thumb - index) < 5e-5
    assert frame.q_slave.shape == (20,)


def test_bad_frames_raise_input_errors(seed_mapper):
    with pytest.raises(InputDataError, match="expected 20 master joints, got 3"):
        seed_mapper.map(np.zeros(3))
    q = np.zeros(20)
    q[5] = np.nan
    with pytest.raises(InputDataError, match="index_2"):
        seed_mapper.map(q)


def test_random_configurations_map_inside_slave_limits(seed_mapper):
    """100,000 random master configurations (limits widened by 50 % each side) map to finite
    slave joints within the slave limits."""
    rng = np.random.default_rng(11)
    lo, hi = seed_mapper.master.lower_rad, seed_mapper.master.upper_rad
    span = hi - lo
    q = rng.uniform(lo - 0.5 * span, hi + 0.5 * span, size=(100_000, 20))
    out = seed_mapper.map_batch(q).q_slave
    assert np.isfinite(out).all()
    assert (out >= seed_mapper.slave.lower_rad).all() and (out <= seed_mapper.slave.upper_rad).all()


@settings(max_examples=150, deadline=None)
@given(st.lists(st.floats(-4.0, 4.0), min_size=20, max_size=20))
def test_any_master_frame_maps_safely(seed_mapper, values):
    """Property: any finite master frame (in or far beyond limits) maps, in a stream, to
    finite slave joints within the slave limits."""
    frame = seed_mapper.map(np.array(values))
    assert np.isfinite(frame.q_slave).all()
    assert (frame.q_slave >= seed_mapper.slave.lower_rad).all()
    assert (frame.q_slave <= seed_mapper.slave.upper_rad).all()


def test_ik_kernel_kinematics_equal_pinocchio(seed_mapper):
    """The compiled IK kernel's tip pose and Jacobian equal Pinocchio's (every slave finger,
    random in-limit configurations), so the IK solves the same kinematics as the FK."""
    from hhm_cli.model.ik import pose_jacobian

    rng = np.random.default_rng(2)
    for chain in seed_mapper.slave.fingers:
        for _ in range(50):
            q = rng.uniform(chain.lower_rad, chain.upper_rad)
            rot, pos, jac = pose_jacobian(chain, q)
            rot_p, pos_p, jac_p = chain.tip_pose_jacobian(q)
            np.testing.assert_allclose(rot, rot_p, atol=1e-12)
            np.testing.assert_allclose(pos, pos_p, atol=1e-12)
            np.testing.assert_allclose(jac, jac_p, atol=1e-12)


def test_ik_one_and_many_problems_give_the_same_answer(seed_mapper):
    """solve(x) == solve([x, y])[0]: problems in a batch do not interact."""
    chain = seed_mapper.slave.finger("thumb")
    rng = np.random.default_rng(4)
    goal = rng.uniform(chain.lower_rad, chain.upper_rad, (2, 4))
    rot, pos = zip(*(chain.tip_pose(g) for g in goal))
    start = rng.uniform(chain.lower_rad, chain.upper_rad, (2, 4))
    kw = dict(weights=IkWeights(1e-3, 1e-4), max_iterations=40)
    one = solve(chain, pos[0], start[0], rot[0], start[0], **kw)
    many = solve(chain, np.array(pos), start, np.array(rot), start, **kw)
    np.testing.assert_array_equal(one.q[0], many.q[0])


def test_ik_reaches_reachable_targets_and_respects_limits(seed_mapper):
    chain = seed_mapper.slave.finger("index")
    rng = np.random.default_rng(3)
    goal = rng.uniform(chain.lower_rad, chain.upper_rad, (200, 4))
    targets = chain.tip_positions(goal)
    res = solve(chain, targets, np.clip(goal + rng.normal(0, 0.2, goal.shape), -9, 9))
    assert np.median(res.position_error_m) < 1e-9
    far = targets + np.array([0.5, 0, 0])  # 50 cm away: unreachable, still a valid answer
    res = solve(chain, far, goal)
    assert (res.q >= chain.lower_rad).all() and (res.q <= chain.upper_rad).all()
    assert (res.position_error_m > 0.3).all()


def test_ik_never_raises_its_cost_and_converges_beyond_an_extended_finger(seed_mapper):
    """Eq. (14) with a target past the reach of a nearly straight finger, its distal joints
    at their bounds: the clamped Gauss-Newton step used to alternate between two points
    forever. The accept/reject damping makes the cost fall monotonically, so every solve
    converges (the last few slowly, along valleys where the cost is flat to 1e-5)."""
    chain = seed_mapper.slave.finger("middle")
    rng = np.random.default_rng(8)
    lo, hi = chain.lower_rad, chain.upper_rad
    n = 300
    start = np.zeros((n, 4))
    start[:, 0] = rng.uniform(lo[0], hi[0], n)
    start[:, 1] = rng.uniform(0.0, 0.3, n)
    straight = chain.tip_positions(start)
    along = straight - chain.joint_positions(np.zeros(4))[0]  # from the first joint out
    along /= np.linalg.norm(along, axis=1, keepdims=True)
    targets = straight + 0.006 * along + rng.normal(0, 0.003, (n, 3))
    rot = np.repeat(chain.tip_pose(np.zeros(4))[0][None], n, 0)
    kw = dict(weights=IkWeights(1e-4, 3e-3))
    short = solve(chain, targets, start, rot, start, max_iterations=60, **kw)
    long = solve(chain, targets, start, rot, start, max_iterations=5000, **kw)
    # measured: 91 % and 100 % (the cycling kernel: 71 % and 73 %, however long it ran)
    assert short.converged.mean() > 0.85
    assert long.converged.all()
    np.testing.assert_allclose(long.cost, short.cost, rtol=1e-4)
    one_step = solve(chain, targets, start, rot, start, max_iterations=1, **kw).cost
    assert (short.cost <= one_step + 1e-15).all()


def _slerp(rot_a, rot_b, t):
    from hhm_cli.mapping.blend import _slerp_one

    out = np.empty((3, 3))
    _slerp_one(np.ascontiguousarray(rot_a), np.ascontiguousarray(rot_b), t, out, np.empty((7, 3)))
    return out


def test_slerp_near_and_at_pi_keeps_the_axis():
    """The issue's case: slerp(I, Rot((0,1,1), pi), 1) must be that rotation, not another
    axis; halfway it is a quarter turn about +-(0,1,1). Compared with SciPy's rotations."""
    from scipy.spatial.transform import Rotation

    axis = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
    for angle in (np.pi, np.pi - 1e-7, np.pi - 1e-3, 0.95 * np.pi):
        target = Rotation.from_rotvec(angle * axis).as_matrix()
        np.testing.assert_allclose(_slerp(np.eye(3), target, 1.0), target, atol=1e-9)
        half = Rotation.from_matrix(_slerp(np.eye(3), target, 0.5)).as_rotvec()
        assert abs(abs(half @ axis) - angle / 2) < 1e-7 and np.linalg.norm(half) == pytest.approx(
            angle / 2, abs=1e-7
        )


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.1),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.1),
    st.floats(0.0, np.pi * (1 - 1e-6)),
    st.floats(0.0, 1.0),
)
def test_slerp_matches_scipy(start_axis, axis, angle, t):
    """Against SciPy's Slerp (quaternions: another algorithm) for any start and any relative
    rotation short of pi, where the geodesic is unique."""
    from scipy.spatial.transform import Rotation, Slerp

    rot_a = Rotation.from_rotvec(np.array(start_axis) / np.linalg.norm(start_axis) * 1.3)
    rel = Rotation.from_rotvec(np.array(axis) / np.linalg.norm(axis) * angle)
    rot_b = rot_a * rel
    expected = Slerp([0.0, 1.0], Rotation.concatenate([rot_a, rot_b]))([t]).as_matrix()[0]
    np.testing.assert_allclose(_slerp(rot_a.as_matrix(), rot_b.as_matrix(), t), expected, atol=1e-7)

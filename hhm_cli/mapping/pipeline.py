"""The whole mapping of a frame as one compiled call (Fig. 3; eqs. 10-11, 17, 22-24, 16, 18-19, 14).

:class:`hhm_cli.mapping.mapper.HybridMapper` describes the steps and the choices hhm makes where
the paper is silent; this module runs them, per frame (row):

1. master fingertip poses by FK;
2. per pair, ``f_T`` and ``f_F`` (eq. 10: the radial transition through the hull's gauge, or
   the RBF with the cases of eq. 17), ``f_TF = min`` (eq. 11) and ``k`` (eq. 17);
3. the joint map (eq. 24) clamped to the slave limits, which is the output where k = 0;
4. per finger with k > 0 (the thumb with the pair of largest k): the Cartesian target (eqs.
   22-23, optionally pulled onto the slave hull; with ``mapping.separation: kept``, of the
   pair's midpoint, the tip at the master's own offset from it), moved by the thumb's miss
   for the finger it pinches with; ``R_map`` (eqs. 18-19); q_C's start (the previous frame's
   q_C when tracking, else the multi-start); q_C and the blend
   (:func:`hhm_cli.mapping.blend._blend_with`);
5. with pinch rounds (``mapping.pinch_rounds``), where the pinching pair's f is above
   :data:`PINCH_FROM`: q_C of the thumb and of that finger again in turn, each toward where
   the other's tip got to and aimed past it by its own last miss (alternating projections,
   with the posture term's pull compensated), then both blends with the final target shifts,
   weighted linearly in f from PINCH_FROM (docs/mapping.md, "Pinch rounds").

Why one call: a frame is about 30 us of compiled arithmetic, and every Python step around a
kernel call costs 1-5 us; a 1 kHz stream touches Python once per frame, and the batch path runs
the same code over chunks of rows on all cores.

Everything a hand pair needs is packed into flat arrays with offsets (:func:`pack`), so the
kernels have one type signature whatever the hands: compiled once per machine (numba's cache),
not once per hand.

**Tracking.** A stream keeps each finger's q_C from the previous frame as its next start while
the finger stays in a band. The batch path tracks the same way inside chunks of about
:data:`TRACK_CHUNK` rows (the rows are a motion), each beginning at a row where no master tip
is in any band, where a stream starts afresh too (:func:`chunk_starts`): so ``map_batch``
equals ``map`` exactly, whatever the number of cores; ``independent=True`` starts every row
afresh (rows that are not a motion).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from hhm_cli.build.hull import (
    GAUGE_CELLS,
    INSIDE_TOL_M,
    gauge_cells,
    gauge_value,
    nearest_on_hull,
)
from hhm_cli.mapping.blend import (
    blend_memory_size,
    blend_with,
    mul3,
    select_with,
)
from hhm_cli.mapping.closure import close_pair
from hhm_cli.mapping.closure import memory_size as closure_memory
from hhm_cli.mapping.slots import (
    F_BOOK_Q,
    F_BOOK_TIPS,
    F_CART_LINEAR,
    F_CART_OFFSET,
    F_CART_ROTATION,
    F_COUNT,
    F_G_CENTROID,
    F_G_NORMALS,
    F_H_EQ,
    F_J_OFFSET,
    F_J_SCALE,
    F_M_COUPLE,
    F_M_HI,
    F_M_LO,
    F_M_STEPS,
    F_M_TIP_LOCAL,
    F_M_TIP_ROT,
    F_P_SCALE,
    F_PULL_EQUATIONS,
    F_PULL_VERTICES,
    F_R_NODES,
    F_R_POLY,
    F_R_WEIGHTS,
    F_S_COUPLE,
    F_S_HI,
    F_S_INV_REACH,
    F_S_LO,
    F_S_ORIENT,
    F_S_STEPS,
    F_S_TIP_LOCAL,
    F_S_TIP_ROT,
    I_BOOK_OFF,
    I_BOOK_Q_OFF,
    I_COUNT,
    I_G_FACETS,
    I_G_START,
    I_H_INNER,
    I_H_OUTER,
    I_J_SRC,
    I_M_COL_HI,
    I_M_COL_LO,
    I_M_STEP_OFF,
    I_P_FINGER,
    I_P_GAUGE,
    I_P_KEEP_SEPARATION,
    I_P_KIND,
    I_P_PULL,
    I_P_THUMB,
    I_PULL_FACE_OFF,
    I_PULL_FACES,
    I_R_OFF,
    I_S_COL_HI,
    I_S_COL_LO,
    I_S_MASTER,
    I_S_PAIR,
    I_S_STEP_OFF,
    K_COUNT,
    K_GAUGE_CELLS,
    K_INSIDE_TOL,
    K_JOINT_CLOSURE,
    K_LIMIT_TOL,
    K_MAX_ITERATIONS,
    K_PINCH_ROUNDS,
    K_PINCH_STOP,
    K_SELECT_ITERATIONS,
    K_STRICT,
    K_SWITCH,
    K_TOLERANCE,
    K_TRACK,
    K_W_ORIENTATION,
    K_W_ORIENTATION_THUMB,
    K_W_POSTURE,
)
from hhm_cli.model.hand_file import LIMIT_TOL_RAD
from hhm_cli.model.ik import IkWeights
from hhm_cli.model.kernels import carve1, carve2, pose_into
from hhm_cli.model.kinematics import FingerChain, HandKinematics
from hhm_cli.model.threads import run_ranges

SELECT_ITERATIONS = 12
"""Iterations of the multi-start phase, which only chooses the basin; the winner is then
solved to the full tolerance."""
TRACK_CHUNK = 512
"""Rows per tracked chunk of the batch path."""
PINCH_FROM = 0.5
"""The pinch rounds and the pinch closure act where the pinching pair's transition f (eq. 11)
is above this (k is then above 0.5 too), with a weight rising linearly in f from 0 here to 1
at f = 1 (in the hull): they are for the pinch about to be made. Below it the pair is mapped
in one pass, thumb first, whose answer does not depend on the path that led to the frame.
Linear in f, not a smoothstep in k (until 2026-12-21): the smoothstep's steepest slope, at
k = 0.75, is twice the linear one's per unit of f, and the closure's correction followed it
(docs/mapping.md, "Pinch closure")."""
PINCH_STOP_M = 1e-6
"""The pinch rounds (``mapping.pinch_rounds``) stop once the finger is within this of its
target: then, inside the hull, the tips are as far apart as the master's."""


@dataclass(frozen=True, eq=False)
class PairRuntime:
    """One thumb-finger pair at run time."""

    finger: str
    master_finger: str
    transition: object
    """A :class:`~hhm_cli.build.hull.RadialTransition` or an ``RbfTransition`` (eq. 10)."""
    cartesian: object
    """:class:`hhm_cli.build.frames.CartesianMap` (eqs. 20-23)."""


@dataclass(frozen=True, eq=False)
class FingerRuntime:
    """One slave finger at run time."""

    role: str
    master_role: str
    slave: FingerChain
    master: FingerChain
    slave_cols: slice
    master_cols: slice
    orientation: np.ndarray
    """C of :func:`hhm_cli.build.frames.orientation_map`."""
    pair_index: int
    """Column of the finger's pair in the pair list (-1: no pair); -2 for the thumb."""
    codebook_q: np.ndarray
    """(C, n) in-limit configurations whose tips seed the multi-start of the Cartesian IK."""
    codebook_tips_m: np.ndarray
    """(C, 3) their tips."""


@dataclass(frozen=True)
class Packed:
    """A hand pair's mapping as the kernels take it: ``ints`` (int64 arrays), ``floats``
    (float64 arrays) and the shapes of the outputs."""

    ints: tuple
    floats: tuple
    n_master: int
    n_slave: int
    n_pairs: int
    n_fingers: int
    max_joints: int


def _offsets(sizes) -> np.ndarray:
    out = np.zeros(len(sizes) + 1, dtype=np.int64)
    out[1:] = np.cumsum(sizes)
    return out


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _i64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int64)


def pack(
    master: HandKinematics,
    slave: HandKinematics,
    joint_map,
    pairs: list[PairRuntime],
    fingers: list[FingerRuntime],
) -> Packed:
    """Flatten the runtimes into the kernels' arrays (see the module docstring)."""
    m_fingers = list(master.fingers)
    m_index = {f.role: i for i, f in enumerate(m_fingers)}

    def chains(chs):
        arrays = [c.kernel_arrays for c in chs]
        steps = np.concatenate([a[0] for a in arrays])
        couple = np.concatenate([c.kernel_coupling for c in chs])
        return (
            _offsets([c.n_model_joints for c in chs]),
            _f64(steps),
            _f64(couple),
            _f64(np.stack([a[1] for a in arrays])),
            _f64(np.stack([a[2] for a in arrays])),
        )

    m_step_off, m_steps, m_couple, m_tip_local, m_tip_rot = chains(m_fingers)
    m_col = [master.slices[f.role] for f in m_fingers]
    s_chains = [f.slave for f in fingers]
    s_step_off, s_steps, s_couple, s_tip_local, s_tip_rot = chains(s_chains)
    s_col = [f.slave_cols for f in fingers]

    # gauges: the radial transitions' (of the master hulls)
    g_normals, g_centroid, g_start, g_facets = [], [], [], []
    n_facets = 0

    def add_gauge(normals, centroid) -> int:
        nonlocal n_facets
        start, facets = gauge_cells(normals)
        g_start.append(start + sum(len(f) for f in g_facets))
        g_facets.append(facets + n_facets)
        g_normals.append(normals)
        g_centroid.append(centroid)
        n_facets += len(normals)
        return len(g_centroid) - 1

    p_kind, p_gauge, p_pull, p_scale = [], [], [], []
    pull_face_off, pull_faces, pull_vertices, pull_equations = [0], [], [], []
    r_nodes, r_weights, r_poly, h_eq = [], [], [], []
    r_sizes, h_inner, h_outer = [], [], []
    n_eq = 0
    for p in pairs:
        t = p.transition
        if hasattr(t, "gauge_normals"):
            p_kind.append(0)
            p_gauge.append(add_gauge(t.gauge_normals, t.centroid_m))
            p_scale.append(t.scale)
            r_sizes.append(0)
            h_inner.extend((n_eq, n_eq))
            h_outer.extend((n_eq, n_eq))
        else:
            p_kind.append(1)
            p_gauge.append(-1)
            p_scale.append(0.0)
            r_nodes.append(t.nodes_m)
            r_weights.append(t.weights)
            r_sizes.append(len(t.nodes_m))
            r_poly.append(t.poly)
            for hull, where in ((t.inner, h_inner), (t.outer, h_outer)):
                where.extend((n_eq, n_eq + len(hull.equations)))
                h_eq.append(hull.equations)
                n_eq += len(hull.equations)
        if len(r_poly) < len(p_kind):
            r_poly.append(np.zeros(4))
        hull = p.cartesian.slave_hull
        if hull is not None:  # the pull's hull: faces (vertex indices of all pulls' vertices)
            p_pull.append(len(pull_face_off) - 1)
            pull_faces.append(hull.faces + sum(len(v) for v in pull_vertices))
            pull_vertices.append(hull.vertices_m)
            pull_equations.append(hull.equations)
            pull_face_off.append(pull_face_off[-1] + len(hull.faces))
        else:
            p_pull.append(-1)

    def stacked(parts, shape):
        return _f64(np.concatenate(parts)) if parts else np.zeros(shape)

    ints = (
        m_step_off,
        _i64([s.start for s in m_col]),
        _i64([s.stop for s in m_col]),
        s_step_off,
        _i64([s.start for s in s_col]),
        _i64([s.stop for s in s_col]),
        _i64([m_index[f.master_role] for f in fingers]),
        _i64([f.pair_index for f in fingers]),
        _offsets([len(f.codebook_q) for f in fingers]),
        _offsets([f.codebook_q.size for f in fingers]),
        _i64([m_index["thumb"]] * len(pairs)),
        _i64([m_index[p.master_finger] for p in pairs]),
        _i64(p_kind),
        _i64(p_gauge),
        _i64(p_pull),
        _i64(np.concatenate(g_start)) if g_start else np.zeros(1, dtype=np.int64),
        _i64(np.concatenate(g_facets)) if g_facets else np.zeros(1, dtype=np.int64),
        _offsets(r_sizes),
        _i64(h_inner) if h_inner else np.zeros(0, dtype=np.int64),
        _i64(h_outer) if h_outer else np.zeros(0, dtype=np.int64),
        _i64(joint_map.source_index),
        _i64([p.cartesian.keep_separation for p in pairs]),
        _i64(pull_face_off),
        _i64(np.concatenate(pull_faces)) if pull_faces else np.zeros((0, 3), dtype=np.int64),
    )
    floats = (
        m_steps,
        m_couple,
        m_tip_local,
        m_tip_rot,
        s_steps,
        s_couple,
        s_tip_local,
        s_tip_rot,
        _f64(slave.lower_rad),
        _f64(slave.upper_rad),
        _f64([1.0 / c.reach_m() for c in s_chains]),
        _f64(np.stack([f.orientation for f in fingers])),
        _f64(np.concatenate([f.codebook_tips_m for f in fingers])),
        _f64(np.concatenate([f.codebook_q.reshape(-1) for f in fingers])),
        _f64(p_scale) if pairs else np.zeros(0),
        _f64(np.stack([p.cartesian.linear for p in pairs])) if pairs else np.zeros((0, 3, 3)),
        _f64(np.stack([p.cartesian.offset_m for p in pairs])) if pairs else np.zeros((0, 3)),
        stacked(g_normals, (0, 3)),
        _f64(np.stack(g_centroid)) if g_centroid else np.zeros((0, 3)),
        stacked(r_nodes, (0, 3)),
        stacked(r_weights, (0,)),
        _f64(np.stack(r_poly)) if r_poly else np.zeros((0, 4)),
        stacked(h_eq, (0, 4)),
        _f64(joint_map.scale),
        _f64(joint_map.offset_rad),
        _f64(master.lower_rad),
        _f64(master.upper_rad),
        _f64(np.stack([p.cartesian.rotation for p in pairs])) if pairs else np.zeros((0, 3, 3)),
        stacked(pull_vertices, (0, 3)),
        stacked(pull_equations, (0, 4)),
    )
    assert len(ints) == I_COUNT and len(floats) == F_COUNT  # hhm_cli/mapping/slots.py
    return Packed(
        ints=ints,
        floats=floats,
        n_master=len(master.lower_rad),
        n_slave=len(slave.lower_rad),
        n_pairs=len(pairs),
        n_fingers=len(fingers),
        max_joints=max(f.slave.n_joints for f in fingers),
    )


def kernel_params(
    weights,
    max_iterations: int,
    tolerance_rad: float,
    switch: bool,
    track: bool,
    pinch_rounds: int = 0,
    thumb_orientation_weight: float | None = None,
    joint_closure: bool = False,
):
    """The scalar parameters of :func:`map_range`, in the order of the ``K_`` slots of
    :mod:`hhm_cli.mapping.slots` (the thumb's orientation weight: ``weights.orientation``
    unless given)."""
    thumb_w = weights.orientation if thumb_orientation_weight is None else thumb_orientation_weight
    params = (
        float(weights.orientation),
        float(weights.posture),
        int(max_iterations),
        float(tolerance_rad),
        bool(weights.strict),
        bool(switch),
        int(SELECT_ITERATIONS),
        bool(track),
        int(GAUGE_CELLS),
        float(LIMIT_TOL_RAD),
        float(INSIDE_TOL_M),
        int(pinch_rounds),
        float(PINCH_STOP_M),
        float(thumb_w),
        bool(joint_closure),
    )
    assert len(params) == K_COUNT  # hhm_cli/mapping/slots.py
    return params


def new_outputs(packed: Packed, rows: int) -> tuple:
    """``(q_out, k, f, thumb_pair, residual_m, out_of_limits, not_converged, bad_input)``."""
    return (
        np.empty((rows, packed.n_slave)),
        np.zeros((rows, packed.n_pairs)),
        np.zeros((rows, packed.n_pairs)),
        np.full(rows, -1, dtype=np.int64),
        np.zeros((rows, packed.n_fingers)),
        np.zeros((rows, packed.n_master), dtype=np.bool_),
        np.zeros(rows, dtype=np.int64),
        np.full(rows, -1, dtype=np.int64),
    )


def new_state(packed: Packed) -> tuple:
    """A stream's tracking state: each finger's last q_C, whether it has one, and its last
    output (the blend's start)."""
    shape = (packed.n_fingers, packed.max_joints)
    return (np.zeros(shape), np.zeros(packed.n_fingers, np.int64), np.zeros(shape))


@numba.njit(cache=True, nogil=True)
def _plane_distance(equations, lo, hi, x):
    """The largest ``n . x + c`` over facets lo .. hi - 1 (<= 0 inside the hull)."""
    worst = -np.inf
    for e in range(lo, hi):
        v = equations[e, 0] * x[0] + equations[e, 1] * x[1] + equations[e, 2] * x[2]
        worst = max(worst, v + equations[e, 3])
    return worst


@numba.njit(cache=True, nogil=True)
def _transition(ints, floats, params, p, x):
    """f of eq. (10) with the cases of eq. (17) for pair p at the master tip x."""
    p_kind, p_gauge, g_start, g_facets = (
        ints[I_P_KIND],
        ints[I_P_GAUGE],
        ints[I_G_START],
        ints[I_G_FACETS],
    )
    r_off, h_inner, h_outer = ints[I_R_OFF], ints[I_H_INNER], ints[I_H_OUTER]
    p_scale, g_normals, g_centroid = floats[F_P_SCALE], floats[F_G_NORMALS], floats[F_G_CENTROID]
    r_nodes, r_weights, r_poly, h_eq = (
        floats[F_R_NODES],
        floats[F_R_WEIGHTS],
        floats[F_R_POLY],
        floats[F_H_EQ],
    )
    cells, inside_tol = params[K_GAUGE_CELLS], params[K_INSIDE_TOL]
    if p_kind[p] == 0:  # radial: clip((s - sigma) / (s - 1), 0, 1), sigma the gauge of H
        g = p_gauge[p]
        c = g_centroid[g]
        n_cells = 6 * cells * cells + 1
        start = g_start[g * n_cells : (g + 1) * n_cells]
        sigma = gauge_value(
            g_normals, start, g_facets, cells, x[0] - c[0], x[1] - c[1], x[2] - c[2]
        )
        s = p_scale[p]
        return min(1.0, max(0.0, (s - sigma) / (s - 1.0)))
    # RBF: 1 in H, 0 outside H_s, else the interpolant clipped to [0, 1]
    if _plane_distance(h_eq, h_inner[2 * p], h_inner[2 * p + 1], x) <= inside_tol:
        return 1.0
    if _plane_distance(h_eq, h_outer[2 * p], h_outer[2 * p + 1], x) > inside_tol:
        return 0.0
    acc = r_poly[p, 0] + r_poly[p, 1] * x[0] + r_poly[p, 2] * x[1] + r_poly[p, 3] * x[2]
    for i in range(r_off[p], r_off[p + 1]):
        d0 = x[0] - r_nodes[i, 0]
        d1 = x[1] - r_nodes[i, 1]
        d2 = x[2] - r_nodes[i, 2]
        acc += r_weights[i] * np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    return min(1.0, max(0.0, acc))


@numba.njit(cache=True, nogil=True, _nrt=False)
def _cartesian(ints, floats, pair, x, out):
    """The Cartesian target of master tip ``x`` under pair ``pair`` (eqs. 22-23), pulled onto
    the nearest point of the slave hull where the pair says so, into ``out`` (3,)."""
    cart_linear, cart_offset = floats[F_CART_LINEAR], floats[F_CART_OFFSET]
    for a in range(3):
        acc = cart_offset[pair, a]
        for b in range(3):
            acc += cart_linear[pair, a, b] * x[b]
        out[a] = acc
    g = ints[I_P_PULL][pair]
    if g >= 0:
        f0, f1 = ints[I_PULL_FACE_OFF][g], ints[I_PULL_FACE_OFF][g + 1]
        nearest_on_hull(
            floats[F_PULL_VERTICES],
            ints[I_PULL_FACES][f0:f1],
            floats[F_PULL_EQUATIONS][f0:f1],
            out,
            out,
        )


@numba.njit(cache=True, nogil=True, _nrt=False)
def _pair_target(ints, floats, pair, m_pos, tip, out, mid):
    """The Cartesian target of master tip ``m_pos[tip]`` (the pair's thumb or finger) under
    pair ``pair`` into ``out``: :func:`_cartesian` of it, or, where the pair keeps the
    separation (``mapping.separation: kept``), :func:`_cartesian` of the pair's midpoint
    plus the tip's rotated, unscaled offset from it. ``mid`` (3,) is scratch."""
    if ints[I_P_KEEP_SEPARATION][pair] == 0:
        _cartesian(ints, floats, pair, m_pos[tip], out)
        return
    t, f = ints[I_P_THUMB][pair], ints[I_P_FINGER][pair]
    for a in range(3):
        mid[a] = 0.5 * (m_pos[t, a] + m_pos[f, a])
    _cartesian(ints, floats, pair, mid, out)
    rot = floats[F_CART_ROTATION][pair]
    for a in range(3):
        acc = 0.0
        for b in range(3):
            acc += rot[a, b] * (m_pos[tip, b] - mid[b])
        out[a] += acc


@numba.njit(cache=True, nogil=True, _nrt=False)
def _chain_of(ints, floats, fi):
    """Slave finger ``fi`` as the IK's chain tuple (:func:`hhm_cli.model.ik.chain_arrays`)."""
    sa, sb = ints[I_S_STEP_OFF][fi], ints[I_S_STEP_OFF][fi + 1]
    c0, c1 = ints[I_S_COL_LO][fi], ints[I_S_COL_HI][fi]
    return (
        floats[F_S_STEPS][sa:sb],
        floats[F_S_COUPLE][sa:sb],
        floats[F_S_TIP_LOCAL][fi],
        floats[F_S_TIP_ROT][fi],
        floats[F_S_LO][c0:c1],
        floats[F_S_HI][c0:c1],
        floats[F_S_INV_REACH][fi],
    )


@numba.njit(cache=True, nogil=True, _nrt=False)
def _close_the_pinch(
    ints, floats, row, pair, thumb, finger, gain, weight, q, m_pos, q_out, q_joint_f,
    scratch, vectors, memory,
):  # fmt: skip
    """``mapping.pinch_closure: joint`` for the pinching pair of row ``row``
    (:mod:`hhm_cli.mapping.closure`): the goal is the gap of the two eq. (16) targets,
    ``(1 - k)`` that of the joint-mapped tips plus ``k`` that of the Cartesian ones; the
    thumb's and the finger's outputs are moved in place. ``q_joint_f``: the finger's joint
    map; ``vectors`` rows 4-7 are free here."""
    j_src, j_scale, j_offset = ints[I_J_SRC], floats[F_J_SCALE], floats[F_J_OFFSET]
    s_lo, s_hi = floats[F_S_LO], floats[F_S_HI]
    chain_t, chain_f = _chain_of(ints, floats, thumb), _chain_of(ints, floats, finger)
    t0, t1 = ints[I_S_COL_LO][thumb], ints[I_S_COL_HI][thumb]
    f0, f1 = ints[I_S_COL_LO][finger], ints[I_S_COL_HI][finger]
    goal, p_q, c_t, mid = vectors[4], vectors[5], vectors[6], vectors[7]
    n_t = t1 - t0
    q_joint_t = memory[:n_t]
    for j in range(n_t):  # eq. (24), clamped, for the thumb
        v = q[max(j_src[t0 + j], 0)] * j_scale[t0 + j] + j_offset[t0 + j]
        q_joint_t[j] = min(max(v, s_lo[t0 + j]), s_hi[t0 + j])
    rot = memory[n_t : n_t + 9].reshape((3, 3))
    pose_into(chain_t[0], chain_t[1], chain_t[2], chain_t[3], q_joint_t, rot, p_q, scratch)
    for a in range(3):
        goal[a] = (1.0 - gain) * p_q[a]
    pose_into(chain_f[0], chain_f[1], chain_f[2], chain_f[3], q_joint_f, rot, p_q, scratch)
    _pair_target(ints, floats, pair, m_pos, ints[I_S_MASTER][thumb], c_t, mid)
    for a in range(3):
        goal[a] += gain * c_t[a] - (1.0 - gain) * p_q[a]
    _pair_target(ints, floats, pair, m_pos, ints[I_S_MASTER][finger], c_t, mid)
    for a in range(3):
        goal[a] -= gain * c_t[a]
    close_pair(
        chain_t, chain_f, q_out[row, t0:t1], q_out[row, f0:f1], goal, weight,
        memory[n_t + 9 :], scratch,
    )  # fmt: skip


@numba.njit(cache=True, nogil=True, _nrt=False)
def _master_tips(ints, floats, q, m_rot, m_pos, scratch):
    """Every master finger's tip pose for the master joints ``q`` (step 1)."""
    m_step_off, m_col_lo, m_col_hi = ints[I_M_STEP_OFF], ints[I_M_COL_LO], ints[I_M_COL_HI]
    m_steps, m_couple, m_tip_local, m_tip_rot = (
        floats[F_M_STEPS],
        floats[F_M_COUPLE],
        floats[F_M_TIP_LOCAL],
        floats[F_M_TIP_ROT],
    )
    for i in range(m_tip_local.shape[0]):
        a, b = m_step_off[i], m_step_off[i + 1]
        pose_into(
            m_steps[a:b],
            m_couple[a:b],
            m_tip_local[i],
            m_tip_rot[i],
            q[m_col_lo[i] : m_col_hi[i]],
            m_rot[i],
            m_pos[i],
            scratch,
        )


@numba.njit(cache=True, nogil=True, _nrt=False)
def _append_others(sched, n_sched, n_fingers, first, second):
    """Schedule every finger but ``first`` and ``second`` for its first pass."""
    for fi in range(n_fingers):
        if fi != first and fi != second:
            sched[2 * n_sched], sched[2 * n_sched + 1] = fi, 0
            n_sched += 1
    return n_sched


@numba.njit(cache=True, nogil=True)
def map_range(k0, k1, ints, floats, params, q_master, state, outs):
    """Map rows k0 .. k1 - 1 of ``q_master`` (steps of the module docstring), tracking q_C
    across them in ``state`` when ``params`` say so. Allocates the working memory, once per
    call, for :func:`_map_rows`."""
    n_mf = floats[F_M_TIP_LOCAL].shape[0]
    max_steps = max(floats[F_M_STEPS].shape[0], floats[F_S_STEPS].shape[0])
    max_n = state[0].shape[1]
    max_model = 1
    for fi in range(ints[I_S_STEP_OFF].shape[0] - 1):
        max_model = max(max_model, ints[I_S_STEP_OFF][fi + 1] - ints[I_S_STEP_OFF][fi])
    memory = np.empty(
        (2 * max_steps + 7) * 3
        + 12 * n_mf
        + 10 * max_n
        + 69  # see the carving at the top of _map_rows
        + max(  # the blends' memory, which the pinch closure reuses between them
            blend_memory_size(max_n, max_model, 1), max_n + 9 + closure_memory(max_n, max_n)
        )
    )
    flags = (
        np.zeros(1, dtype=np.int64),
        np.zeros(3, dtype=np.int64),
        np.zeros(1, dtype=np.bool_),
        np.zeros(3, dtype=np.bool_),
        np.zeros(
            2 * (floats[F_S_TIP_LOCAL].shape[0] + 2 * params[K_PINCH_ROUNDS] + 2), dtype=np.int64
        ),
    )
    _map_rows(k0, k1, ints, floats, params, q_master, state, outs, memory, flags)


@numba.njit(cache=True, nogil=True, _nrt=False)
def _map_rows(k0, k1, ints, floats, params, q_master, state, outs, memory, flags):
    """The row loop of :func:`map_range` in the caller's memory: compiled without reference
    counting (the views it takes per finger and row would otherwise cost two atomic
    operations each), calling out only for the multi-start, which allocates."""
    s_step_off, s_col_lo, s_col_hi, s_master, s_pair = (
        ints[I_S_STEP_OFF],
        ints[I_S_COL_LO],
        ints[I_S_COL_HI],
        ints[I_S_MASTER],
        ints[I_S_PAIR],
    )
    book_off, book_q_off, p_thumb, p_finger = (
        ints[I_BOOK_OFF],
        ints[I_BOOK_Q_OFF],
        ints[I_P_THUMB],
        ints[I_P_FINGER],
    )
    j_src = ints[I_J_SRC]
    m_steps, m_tip_local = floats[F_M_STEPS], floats[F_M_TIP_LOCAL]
    s_steps, s_couple, s_tip_local, s_tip_rot = (
        floats[F_S_STEPS],
        floats[F_S_COUPLE],
        floats[F_S_TIP_LOCAL],
        floats[F_S_TIP_ROT],
    )
    s_lo, s_hi, s_orient = floats[F_S_LO], floats[F_S_HI], floats[F_S_ORIENT]
    book_tips, book_q, cart_offset = floats[F_BOOK_TIPS], floats[F_BOOK_Q], floats[F_CART_OFFSET]
    j_scale, j_offset, m_lo, m_hi = (
        floats[F_J_SCALE],
        floats[F_J_OFFSET],
        floats[F_M_LO],
        floats[F_M_HI],
    )
    w_o, w_r = params[K_W_ORIENTATION], params[K_W_POSTURE]
    max_iterations, tolerance = params[K_MAX_ITERATIONS], params[K_TOLERANCE]
    strict, switch = params[K_STRICT], params[K_SWITCH]
    select_iterations, track, limit_tol = (
        params[K_SELECT_ITERATIONS],
        params[K_TRACK],
        params[K_LIMIT_TOL],
    )
    pinch_rounds, pinch_stop, w_o_thumb = (
        params[K_PINCH_ROUNDS],
        params[K_PINCH_STOP],
        params[K_W_ORIENTATION_THUMB],
    )
    joint_closure = params[K_JOINT_CLOSURE]
    prev_q, has_prev, prev_out = state
    q_out, k_out, f_out, thumb_out, residual, out_of_limits, failures, bad_input = outs
    n_mf = m_tip_local.shape[0]
    n_fingers = s_tip_local.shape[0]
    n_pairs = cart_offset.shape[0]
    max_steps = max(m_steps.shape[0], s_steps.shape[0])
    max_n = prev_q.shape[1]
    rows = 2 * max_steps + 7
    scratch = memory[: rows * 3].reshape((rows, 3))
    at = rows * 3
    m_rot = memory[at : at + 9 * n_mf].reshape((n_mf, 3, 3))
    m_pos = memory[at + 9 * n_mf : at + 12 * n_mf].reshape((n_mf, 3))
    at += 12 * n_mf
    buf, at = carve1(memory, at, 6 * max_n)
    rot_map = memory[at : at + 9].reshape((1, 3, 3))  # one row of the blend's (rows, 3, 3)
    at += 9
    pos_c, at = carve2(memory, at, 1, 3)
    target, at = carve2(memory, at, 1, 3)
    reached, at = carve2(memory, at, 1, 3)
    gain_row, at = carve1(memory, at, 1)
    tip_rot, at = carve2(memory, at, 3, 3)
    saved_has, at = carve1(memory, at, 2)
    # 3-vectors: the blend's miss, the pair's target shifts and the pinch rounds' tips
    vectors, at = carve2(memory, at, 13, 3)
    miss, thumb_miss, thumb_shift, pos_base = vectors[0], vectors[1], vectors[2], vectors[3]
    d_next, tip_pos, d_t, miss_t = vectors[4], vectors[5], vectors[6], vectors[7]
    miss_f, thumb_at, thumb_pq, thumb_c = vectors[8], vectors[9], vectors[10], vectors[11]
    mid = vectors[12]
    saved_out, at = carve2(memory, at, 2, max_n)
    round_q, at = carve2(memory, at, 2, max_n)
    blend_memory = memory[at:]
    fails, its, tracked, conv, sched = flags
    blend_params = (w_o, w_r, max_iterations, tolerance, strict, switch, False)
    final_params = (w_o, w_r, max_iterations, tolerance, strict, switch, True)
    select_params = (w_o, w_r, select_iterations, strict)
    thumb_blend = (w_o_thumb, w_r, max_iterations, tolerance, strict, switch, False)
    thumb_final = (w_o_thumb, w_r, max_iterations, tolerance, strict, switch, True)
    thumb_select = (w_o_thumb, w_r, select_iterations, strict)
    for row in range(k0, k1):
        q = q_master[row]
        bad_input[row] = -1
        for j in range(q.shape[0]):
            if not np.isfinite(q[j]):
                bad_input[row] = j
                break
        if bad_input[row] >= 0:
            continue
        # 1. master tips; limits (reported, never clamped on the master side)
        _master_tips(ints, floats, q, m_rot, m_pos, scratch)
        for j in range(q.shape[0]):
            out_of_limits[row, j] = q[j] < m_lo[j] - limit_tol or q[j] > m_hi[j] + limit_tol
        # 2. eqs. (10), (11), (17)
        any_f = False
        thumb_pair = -1
        best_k = 0.0
        for p in range(n_pairs):
            f_t = _transition(ints, floats, params, p, m_pos[p_thumb[p]])
            f_f = _transition(ints, floats, params, p, m_pos[p_finger[p]])
            f = min(f_t, f_f)
            k = 0.5 * (1.0 - np.cos(np.pi * f))
            f_out[row, p] = f
            k_out[row, p] = k
            any_f = any_f or f > 0.0
            if k > best_k:  # ties: the lower finger
                best_k, thumb_pair = k, p
        thumb_out[row] = thumb_pair
        # 3. eq. (24), clamped: the output where k = 0
        for j in range(q_out.shape[1]):
            v = q[max(j_src[j], 0)] * j_scale[j] + j_offset[j]
            q_out[row, j] = min(max(v, s_lo[j]), s_hi[j])
        for fi in range(n_fingers):
            residual[row, fi] = 0.0
        failures[row] = 0
        if not any_f:
            for fi in range(n_fingers):
                has_prev[fi] = 0
            continue
        # 4. the fingers (and the thumb) in a band or hull; then, with pinch rounds, q_C of
        # the thumb and of the finger it pinches with again in turn, and their blends
        for a in range(3):
            thumb_miss[a] = 0.0  # the shift of the pinching finger's Cartesian target
            thumb_shift[a] = 0.0  # the shift of the thumb's (pinch rounds)
            miss_f[a] = 0.0
        thumb_fi = -1
        thumb_done = False
        # the thumb and the finger it pinches with first; the others after them (they follow
        # the thumb's answer)
        first, second = -1, -1
        for i in range(n_fingers):
            if s_pair[i] == -2:
                first = i
            elif s_pair[i] >= 0 and s_pair[i] == thumb_pair:
                second = i
        n_sched = 0
        if first >= 0 and second >= 0:
            sched[0], sched[1], sched[2], sched[3] = first, 0, second, 0
            n_sched = 2
        else:
            n_sched = _append_others(sched, 0, n_fingers, -1, -1)
        rounds_left = pinch_rounds
        step = 0
        while step < n_sched:
            fi = sched[2 * step]
            mode = sched[2 * step + 1]  # 0: first pass; 1: a pinch round (q_C only); 2: final
            step += 1
            pair = thumb_pair if s_pair[fi] == -2 else s_pair[fi]
            gain = k_out[row, pair] if pair >= 0 else 0.0
            if gain <= 0.0:
                has_prev[fi] = 0
                continue
            mf = s_master[fi]
            _pair_target(ints, floats, pair, m_pos, mf, pos_c[0], mid)  # eqs. (22)-(23)
            is_thumb = s_pair[fi] == -2
            paired = s_pair[fi] >= 0 and thumb_pair == s_pair[fi]
            if s_pair[fi] >= 0 and not paired and thumb_done:
                # a finger in its band beside the thumb's pair (a tripod): it keeps its place
                # relative to where the thumb is, not to where its own pair would put it
                _pair_target(ints, floats, pair, m_pos, s_master[thumb_fi], thumb_c, mid)
                for a in range(3):
                    blended = (1.0 - gain) * thumb_pq[a] + gain * thumb_c[a]
                    pos_c[0, a] += thumb_at[a] - blended
            # the rounds' and the closure's weight: 0 up to f = PINCH_FROM, then linear in f
            # to 1 at f = 1
            f_pair = f_out[row, pair]
            weight = min(1.0, max(0.0, (f_pair - PINCH_FROM) / (1.0 - PINCH_FROM)))
            rounds_on = pinch_rounds > 0 and (is_thumb or paired) and weight > 0.0
            for a in range(3):
                pos_base[a] = pos_c[0, a]
                if paired:  # the thumb's miss moves the finger it pinches with
                    pos_c[0, a] += thumb_miss[a]
                elif is_thumb:  # and in a pinch round the finger's moves the thumb
                    # (in the final blend by k of it: the rounds act as the pair nears k = 1)
                    pos_c[0, a] += thumb_shift[a] * (weight if mode == 2 else 1.0)
            mul3(s_orient[fi], m_rot[mf], False, rot_map[0])  # eqs. (18)-(19)
            sa, sb = s_step_off[fi], s_step_off[fi + 1]
            c0, c1 = s_col_lo[fi], s_col_hi[fi]
            n = c1 - c0
            chain = _chain_of(ints, floats, fi)
            q_joint = buf[0:n].reshape((1, n))
            start_q = buf[n : 2 * n].reshape((1, n))
            q_fin = buf[2 * n : 3 * n].reshape((1, n))
            q_cart = buf[3 * n : 4 * n].reshape((1, n))
            q_blend_start = buf[4 * n : 5 * n].reshape((1, n))
            for j in range(n):  # eq. (24) again: a pinch round has overwritten q_out
                v = q[max(j_src[c0 + j], 0)] * j_scale[c0 + j] + j_offset[c0 + j]
                q_joint[0, j] = min(max(v, s_lo[c0 + j]), s_hi[c0 + j])
            slot = 0 if is_thumb else 1
            if rounds_on and mode == 0:  # this frame's starts, for the final blends
                saved_has[slot] = has_prev[fi]
                for j in range(n):
                    saved_out[slot, j] = prev_out[fi, j]
            if mode == 2:  # q_C from the rounds' answer; the blend from this frame's start
                tracked[0] = True
                for j in range(n):
                    start_q[0, j] = round_q[slot, j]
                    if track and saved_has[slot] == 1:
                        q_blend_start[0, j] = saved_out[slot, j]
                    else:
                        q_blend_start[0, j] = (1.0 - gain) * q_joint[0, j] + gain * round_q[slot, j]
            elif mode == 1:  # a round: q_C from the last round's
                tracked[0] = True
                for j in range(n):
                    start_q[0, j] = round_q[slot, j]
                    q_blend_start[0, j] = round_q[slot, j]
            else:
                tracked[0] = track and has_prev[fi] == 1
                if tracked[0]:
                    for j in range(n):
                        start_q[0, j] = prev_q[fi, j]
                        q_blend_start[0, j] = prev_out[fi, j]
                else:
                    b0, b1 = book_off[fi], book_off[fi + 1]
                    book = book_q[book_q_off[fi] : book_q_off[fi + 1]].reshape((b1 - b0, n))
                    select_with(
                        chain,
                        book_tips[b0:b1],
                        book,
                        pos_c[0],
                        rot_map[0],
                        q_joint[0],
                        thumb_select if is_thumb else select_params,
                        start_q[0],
                        blend_memory,
                        its,
                        conv,
                    )
            # with pinch rounds the pair's first pass and rounds solve q_C alone (k = 1); the
            # blends follow once, with the final shifts
            gain_row[0] = 1.0 if rounds_on and mode < 2 else gain
            fails[0] = 0
            rows_in = (q_joint, rot_map, pos_c, gain_row, start_q, q_blend_start, tracked)
            outs_f = (q_fin, q_cart, target, reached, fails)
            # the final blend of a pinch takes q_C as the rounds left it
            if is_thumb:
                solve_params = thumb_final if mode == 2 else thumb_blend
            else:
                solve_params = final_params if mode == 2 else blend_params
            blend_with(0, 1, chain, rows_in, solve_params, outs_f, blend_memory, its[:1], conv[:1])
            failures[row] += fails[0]
            # the next frame tracks the first pass's q_C (for the pinching pair too: the
            # rounds then start each frame from what a frame without them would reach, so the
            # answer does not depend on the path) and the output
            for j in range(n):
                q_out[row, c0 + j] = q_fin[0, j]
                if mode == 0:
                    prev_q[fi, j] = q_cart[0, j]
                if rounds_on:
                    round_q[slot, j] = q_cart[0, j]
                if mode == 2 or not rounds_on:
                    prev_out[fi, j] = q_fin[0, j]
            has_prev[fi] = 1
            e = 0.0
            for a in range(3):
                miss[a] = reached[0, a] - target[0, a]
                e += miss[a] * miss[a]
            residual[row, fi] = np.sqrt(e)
            if is_thumb and (mode == 2 or not rounds_on):  # the thumb's answer, for the others
                thumb_done = True
                for a in range(3):
                    thumb_at[a] = reached[0, a]
                pose_into(
                    s_steps[sa:sb],
                    s_couple[sa:sb],
                    s_tip_local[fi],
                    s_tip_rot[fi],
                    q_joint[0],
                    tip_rot,
                    thumb_pq,
                    scratch,
                )
            if paired and (mode == 2 or not rounds_on) and first >= 0 and second >= 0:
                if joint_closure and weight > 0.0:  # the rounds' weight
                    _close_the_pinch(
                        ints, floats, row, pair, first, fi, gain, weight, q, m_pos,
                        q_out, q_joint[0], scratch, vectors, blend_memory,
                    )  # fmt: skip
                    ta, tb = s_step_off[first], s_step_off[first + 1]
                    pose_into(
                        s_steps[ta:tb],
                        s_couple[ta:tb],
                        s_tip_local[first],
                        s_tip_rot[first],
                        q_out[row, s_col_lo[first] : s_col_hi[first]],
                        tip_rot,
                        thumb_at,
                        scratch,
                    )  # the others keep their place relative to the thumb where it now is
                n_sched = _append_others(sched, n_sched, n_fingers, first, second)
            if not rounds_on:
                if is_thumb:
                    thumb_fi = fi
                    for a in range(3):
                        thumb_miss[a] = miss[a]
                continue
            # pinch rounds: where q_C's tip is, against the unshifted Cartesian target
            pose_into(
                s_steps[sa:sb],
                s_couple[sa:sb],
                s_tip_local[fi],
                s_tip_rot[fi],
                q_cart[0],
                tip_rot,
                tip_pos,
                scratch,
            )
            if mode == 2:
                if is_thumb:  # the finger follows the thumb's blend: its miss, and by k the
                    for a in range(3):  # rounds' shift (at k = 1 the two are the same)
                        thumb_miss[a] = (1.0 - weight) * miss[a] + weight * thumb_miss[a]
                continue
            if is_thumb:
                thumb_fi = fi
                for a in range(3):
                    d_t[a] = tip_pos[a] - pos_base[a]  # the thumb's q_C tip, from its target
                    miss_t[a] = d_t[a] - thumb_shift[a]  # its miss of what it was given
                    # the pinching finger goes where the thumb got to; in a round, aimed past
                    # it by the finger's own last miss (the posture term's pull)
                    thumb_miss[a] = d_t[a] - (miss_f[a] if mode == 1 else 0.0)
                continue
            if thumb_fi < 0:
                continue
            e_c = 0.0
            for a in range(3):
                d_f = tip_pos[a] - pos_base[a]
                miss_f[a] = d_f - thumb_miss[a]
                # the thumb goes where the finger got to, aimed past it by its own last miss
                # (alternating projections onto the two tips' workspaces); a round is due
                # while that moves the thumb's target
                d_next[a] = d_f - miss_t[a]
                e_c += (d_next[a] - thumb_shift[a]) ** 2
            if np.sqrt(e_c) > pinch_stop and rounds_left > 0:
                for a in range(3):
                    thumb_shift[a] = d_next[a]
                rounds_left -= 1
                sched[2 * n_sched], sched[2 * n_sched + 1] = thumb_fi, 1
                sched[2 * n_sched + 2], sched[2 * n_sched + 3] = fi, 1
                n_sched += 2
            else:  # the rounds are over (or none was needed): the blends, final shifts
                sched[2 * n_sched], sched[2 * n_sched + 1] = thumb_fi, 2
                sched[2 * n_sched + 2], sched[2 * n_sched + 3] = fi, 2
                n_sched += 2


@numba.njit(cache=True, nogil=True)
def first_free_row(ints, floats, params, q_master, k0, k1):
    """The first row in ``k0 .. k1 - 1`` with every master tip outside every band (``k1`` if
    there is none). Such a row's output is the joint map whatever came before, and a stream
    starts its tracking afresh after it, so a batch chunk that begins there maps exactly as a
    stream would. A row with a non-finite value does not reset a stream: never free."""
    p_thumb, p_finger = ints[I_P_THUMB], ints[I_P_FINGER]
    m_steps, m_tip_local = floats[F_M_STEPS], floats[F_M_TIP_LOCAL]
    n_mf = m_tip_local.shape[0]
    n_pairs = floats[F_CART_OFFSET].shape[0]
    scratch = np.empty((2 * m_steps.shape[0] + 7, 3))
    m_rot = np.empty((n_mf, 3, 3))
    m_pos = np.empty((n_mf, 3))
    for row in range(k0, k1):
        q = q_master[row]
        finite = True
        for j in range(q.shape[0]):
            if not np.isfinite(q[j]):
                finite = False
        if not finite:
            continue
        _master_tips(ints, floats, q, m_rot, m_pos, scratch)
        free = True
        for p in range(n_pairs):
            f_t = _transition(ints, floats, params, p, m_pos[p_thumb[p]])
            f_f = _transition(ints, floats, params, p, m_pos[p_finger[p]])
            if min(f_t, f_f) > 0.0:
                free = False
                break
        if free:
            return row
    return k1


def chunk_starts(packed: Packed, params: tuple, q_master: np.ndarray) -> list[int]:
    """Where the batch path's chunks begin: every :data:`TRACK_CHUNK` rows, each moved on to
    the first row outside every band (:func:`first_free_row`), so that no chunk begins inside
    a band; a chunk grows until there is one. Without tracking (rows that are not a motion)
    the plain multiples."""
    n = len(q_master)
    if not params[K_TRACK]:
        return list(range(0, n, TRACK_CHUNK))
    starts = [0]
    for nominal in range(TRACK_CHUNK, n, TRACK_CHUNK):
        if nominal <= starts[-1]:
            continue
        row = first_free_row(packed.ints, packed.floats, params, q_master, nominal, n)
        if row >= n:
            break
        starts.append(int(row))
    return starts


def map_batch(packed: Packed, params: tuple, q_master: np.ndarray, outs: tuple) -> None:
    """The batch path: chunks of about :data:`TRACK_CHUNK` rows on all cores
    (:mod:`hhm_cli.model.threads`), each beginning where no master tip is in a band
    (:func:`chunk_starts`), so ``map_batch`` equals ``map`` row by row (a stream), whatever
    the number of cores. ``params`` may turn tracking off: every row starts afresh."""

    def run(k0: int, k1: int) -> None:
        map_range(k0, k1, packed.ints, packed.floats, params, q_master, new_state(packed), outs)

    run_ranges(run, chunk_starts(packed, params, q_master), len(q_master))


def kernels_cached() -> bool:
    """Whether the compiled pipeline is in numba's on-disk cache (its index file exists: a
    good guess, not a guarantee, since another numba or CPU may have written it)."""
    cache = getattr(map_range, "_cache", None)
    index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
    return index is not None and Path(index).is_file()


def compile_kernels() -> None:
    """Compile (or load) the pipeline without mapping anything, for a first run that compiles
    in a second process while the artifact builds (:mod:`hhm_cli.io.warmup`).

    The kernel's types do not depend on the hands (everything is packed into flat arrays), so
    the seed pair's hands with no pairs and one-entry codebooks give the same signature as
    any real mapper."""
    from hhm_cli.model.jointmap import JointMap
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, load_pair

    pair = load_pair(DEFAULT_PAIR_FILE)
    master, slave = build_hand(pair.master), build_hand(pair.slave)
    fingers = [
        FingerRuntime(
            role=role,
            master_role=pair.finger_map[role],
            slave=slave.finger(role),
            master=master.finger(pair.finger_map[role]),
            slave_cols=slave.slices[role],
            master_cols=master.slices[pair.finger_map[role]],
            orientation=np.eye(3),
            pair_index=-1,
            codebook_q=np.zeros((1, slave.finger(role).n_joints)),
            codebook_tips_m=np.zeros((1, 3)),
        )
        for role in pair.slave.roles
    ]
    packed = pack(master, slave, JointMap.from_pair(pair, master, slave), [], fingers)
    params = kernel_params(IkWeights(), 1, 1e-10, False, True)
    q = np.zeros((0, packed.n_master))
    map_range(
        0, 0, packed.ints, packed.floats, params, q, new_state(packed), new_outputs(packed, 0)
    )

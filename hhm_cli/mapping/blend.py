"""One finger's hybrid solve, compiled: the orientation input, q_C, and the blend (Fig. 3).

For each frame (row) in which the finger's gain k is above 0, this does in one compiled call
what :mod:`hhm_cli.mapping.mapper` describes step by step:

1. the orientation input ``R_map = C R_M`` of eqs. (18)-(19) from the master finger's tip
   rotation (its forward kinematics) and the finger's fixed ``C``;
2. q_C, the slave IK of eq. (14) for the Cartesian input ``p_C`` alone (k = 1), from the
   start the caller chose (the previous frame's q_C in a stream, the multi-start winner in a
   batch), with the posture term toward the joint-mapped ``q_Q``;
3. where k < 1, the blend of eq. (16): the tip input ``(1 - k) p_Q + k p_C`` with
   ``p_Q = FK(q_Q)``, the orientation slerped from ``R_Q`` to ``R_map`` by k, solved from
   ``(1 - k) q_Q + k q_C`` with the same posture term toward q_Q, so the problem becomes
   q_C's as k -> 1 and has the answer q_Q at k = 0 (continuous at both ends of the band);
4. the tip the answer reaches, for the residual and the thumb's miss.

Why one call: the steps are a few microseconds each when compiled, while the Python and
numpy glue around separate calls cost about 0.8 ms per frame, which a 1 kHz stream cannot
afford. The batch path calls the same kernel over all its rows, spread over the cores.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from hhm_cli.model.ik import (
    PARALLEL_CHUNK,
    PARALLEL_MIN,
    IkWeights,
    _pose_jacobian,
    _solve_range,
    as_rows,
    chain_arrays,
    pick,
)
from hhm_cli.model.kinematics import FingerChain


@dataclass(frozen=True)
class FingerBlend:
    """The answers for N rows of one finger."""

    q: np.ndarray
    """(N, n) output joints, within the limits."""
    q_cartesian: np.ndarray
    """(N, n) q_C, the k = 1 solution (the next frame's start in a stream)."""
    target_m: np.ndarray
    """(N, 3) the tip input of eq. (16) (``p_C`` where k = 1)."""
    reached_m: np.ndarray
    """(N, 3) the tip of ``q``."""
    not_converged: int
    """Solves (of up to two per row) that stopped at the iteration cap."""


def finger_blend(
    slave: FingerChain,
    q_joint: np.ndarray,
    rotation_map: np.ndarray,
    target_cartesian_m: np.ndarray,
    gain: np.ndarray,
    q_start: np.ndarray,
    weights: IkWeights,
    max_iterations: int,
    tolerance_rad: float,
    switch: bool = False,
) -> FingerBlend:
    """Steps 2-4 above for N rows (all arrays row-aligned; gain in (0, 1]).

    Args:
        slave: The slave finger.
        q_joint: (N, n) joint-mapped slave configurations q_Q (eq. 24, clamped).
        rotation_map: (N, 3, 3) ``R_map`` of step 1 (:func:`orientation_targets`), which the
            caller has already computed for the multi-start.
        target_cartesian_m: (N, 3) ``p_C`` (eqs. 22-23, plus the thumb's miss if any).
        gain: (N,) k of eq. (17).
        q_start: (N, n) where the q_C solve starts.
        weights: Orientation and posture weights of eq. (14).
        max_iterations: Iteration cap per solve.
        tolerance_rad: A solve stops when its largest joint step is below this.
        switch: Eqs. (18)-(19) literally: the orientation input is ``R_map`` for every k > 0
            (default: slerped from ``R_Q`` to ``R_map`` by k, continuous at the band's edge).
    """
    n_rows, n = q_joint.shape
    outs = (
        np.empty((n_rows, n)),
        np.empty((n_rows, n)),
        np.empty((n_rows, 3)),
        np.empty((n_rows, 3)),
        np.zeros(n_rows, dtype=np.int64),
    )
    rows_in = (
        as_rows(q_joint, n_rows, n),
        np.ascontiguousarray(rotation_map, dtype=float).reshape(n_rows, 3, 3),
        as_rows(target_cartesian_m, n_rows, 3),
        np.ascontiguousarray(gain, dtype=float).reshape(n_rows),
        as_rows(q_start, n_rows, n),
    )
    params = (float(weights.orientation), float(weights.posture), int(max_iterations))
    params += (float(tolerance_rad), bool(weights.strict), bool(switch))
    kernel = _blend_kernel_parallel if n_rows >= PARALLEL_MIN else _blend_kernel
    kernel(chain_arrays(slave), rows_in, params, outs)
    q_out, q_cart, target, reached, failures = outs
    return FingerBlend(q_out, q_cart, target, reached, int(failures.sum()))


def orientation_targets(
    master: FingerChain, orientation: np.ndarray, q_master: np.ndarray
) -> np.ndarray:
    """(N, 3, 3) ``R_map = C R_M`` of eqs. (18)-(19), step 1 alone (for the multi-start)."""
    m_steps, m_tip_local, m_tip_rot = master.kernel_arrays[:3]
    q = as_rows(q_master, len(q_master), master.n_joints)
    out = np.empty((len(q), 3, 3))
    _orientation_kernel(
        (m_steps, master.kernel_coupling, m_tip_local, m_tip_rot),
        np.ascontiguousarray(orientation, dtype=float),
        q,
        out,
    )
    return out


@numba.njit(cache=True, nogil=True)
def _orientation_kernel(master, orientation, q_master, rot_map):
    m_steps, m_couple, m_tip_local, m_tip_rot = master
    m = q_master.shape[1]
    rot = np.empty((3, 3))
    pos = np.empty(3)
    jac_p, jac_w = np.empty((3, m)), np.empty((3, m))
    scratch = np.empty((2 * m_steps.shape[0] + 7, 3))
    for k in range(q_master.shape[0]):
        _pose_jacobian(
            m_steps, m_couple, m_tip_local, m_tip_rot, q_master[k], rot, pos, jac_p, jac_w, scratch
        )
        _mul3(orientation, rot, False, rot_map[k])


def select_start(
    slave: FingerChain,
    codebook_tips_m: np.ndarray,
    codebook_q: np.ndarray,
    target_m: np.ndarray,
    target_rotation: np.ndarray,
    q_joint: np.ndarray,
    weights: IkWeights,
    iterations: int,
) -> np.ndarray:
    """(n,) the multi-start winner for one frame, compiled (the stream's first frame in a
    hull; :meth:`hhm_cli.mapping.mapper.HybridMapper._cartesian_start` documents the rule).

    The same candidates as the batch path's KD-tree query (the two codebook tips nearest to
    the target, exact distances) and the same short solves, so the same winner.
    """
    out = np.empty(slave.n_joints)
    _select_kernel(
        chain_arrays(slave),
        np.ascontiguousarray(codebook_tips_m, dtype=float),
        np.ascontiguousarray(codebook_q, dtype=float),
        np.ascontiguousarray(target_m, dtype=float).reshape(3),
        np.ascontiguousarray(target_rotation, dtype=float).reshape(3, 3),
        np.ascontiguousarray(q_joint, dtype=float).reshape(-1),
        (float(weights.orientation), float(weights.posture), int(iterations), weights.strict),
        out,
    )
    return out


@numba.njit(cache=True, nogil=True)
def _select_kernel(chain, tips, book_q, target, rotation, q_joint, params, out):
    w_o, w_r, iterations, strict = params
    best, second = -1, -1
    d_best, d_second = np.inf, np.inf
    for i in range(tips.shape[0]):
        d0 = tips[i, 0] - target[0]
        d1 = tips[i, 1] - target[1]
        d2 = tips[i, 2] - target[2]
        d = d0 * d0 + d1 * d1 + d2 * d2
        if d < d_best:
            second, d_second = best, d_best
            best, d_best = i, d
        elif d < d_second:
            second, d_second = i, d
    n = q_joint.shape[0]
    starts = np.empty((3, n))
    starts[0, :] = q_joint
    starts[1, :] = book_q[best]
    starts[2, :] = book_q[second]
    targets = np.empty((3, 3))
    rotations = np.empty((3, 3, 3))
    refs = np.empty((3, n))
    for s in range(3):
        targets[s, :] = target
        rotations[s, :, :] = rotation
        refs[s, :] = q_joint
    q = np.empty((3, n))
    cost = np.empty(3)
    err = np.empty(3)
    goals = (targets, rotations, w_o > 0.0, refs, w_r > 0.0, starts, w_o, w_r, iterations)
    outs = (q, err, np.empty(3, dtype=np.int64), np.empty(3, dtype=np.bool_), cost)
    _solve_range(0, 3, chain, (*goals, 1e-7, 0.0, strict), outs)
    out[:] = q[pick(err, cost, strict)]


@numba.njit(cache=True, nogil=True)
def _blend_range(k0, k1, chain, rows_in, params, outs):
    """Steps 2-4 of the module docstring for rows k0 .. k1 - 1 (on views of them).

    ``chain``: the slave finger as :func:`hhm_cli.model.ik.chain_arrays`; ``rows_in = (q_joint,
    rot_map, p_cart, gain, q_start)``;
    ``params = (w_o, w_r, max_iterations, tolerance, strict, switch)``; ``outs = (q_out,
    q_cart, target, reached, failures)``.
    """
    steps, couple, tip_local, tip_rot = chain[0], chain[1], chain[2], chain[3]
    q_joint, rot_map, p_cart, gain, q_start = rows_in
    q_joint, rot_map, p_cart = q_joint[k0:k1], rot_map[k0:k1], p_cart[k0:k1]
    gain, q_start = gain[k0:k1], q_start[k0:k1]
    w_o, w_r, max_iterations, tolerance, strict, switch = params
    q_out, q_cart, target, reached, failures = outs
    q_out, q_cart, target = q_out[k0:k1], q_cart[k0:k1], target[k0:k1]
    reached, failures = reached[k0:k1], failures[k0:k1]
    rows, n = q_joint.shape
    rot = np.empty((3, 3))
    pos = np.empty(3)
    jac_p, jac_w = np.empty((3, n)), np.empty((3, n))
    scratch = np.empty((2 * steps.shape[0] + 7, 3))
    rot_in = np.empty((rows, 3, 3))
    q_ref = np.empty((rows, n))
    err, its = np.empty(rows), np.empty(rows, dtype=np.int64)
    conv, cost = np.empty(rows, dtype=np.bool_), np.empty(rows)
    use_rot, use_ref = w_o > 0.0, w_r > 0.0
    # 2. q_C (eq. 14 for the Cartesian input alone), posture toward q_Q
    tail = (w_o, w_r, max_iterations, tolerance, 0.0, strict)
    goals = (p_cart, rot_map, use_rot, q_joint, use_ref, q_start, *tail)
    _solve_range(0, rows, chain, goals, (q_cart, err, its, conv, cost))
    # 3. the blend of eq. (16) where k < 1, started at q_ref, posture toward q_Q
    blend_goals = (target, rot_in, use_rot, q_joint, use_ref, q_ref, *tail)
    for k in range(rows):
        if not conv[k]:
            failures[k] += 1
        g = gain[k]
        if g >= 1.0:
            q_out[k, :] = q_cart[k, :]
            target[k, :] = p_cart[k, :]
            continue
        _pose_jacobian(
            steps, couple, tip_local, tip_rot, q_joint[k], rot, pos, jac_p, jac_w, scratch
        )
        for a in range(3):
            target[k, a] = (1.0 - g) * pos[a] + g * p_cart[k, a]
        if switch:
            rot_in[k, :, :] = rot_map[k]
        else:
            _slerp_one(rot, rot_map[k], g, rot_in[k])
        for j in range(n):
            q_ref[k, j] = (1.0 - g) * q_joint[k, j] + g * q_cart[k, j]
        _solve_range(k, k + 1, chain, blend_goals, (q_out, err, its, conv, cost))
        if not conv[k]:
            failures[k] += 1
    # 4. the tip reached
    for k in range(rows):
        _pose_jacobian(steps, couple, tip_local, tip_rot, q_out[k], rot, pos, jac_p, jac_w, scratch)
        reached[k, :] = pos


@numba.njit(cache=True, nogil=True)
def _blend_kernel(chain, rows_in, params, outs):
    """All rows on this thread (a stream frame)."""
    _blend_range(0, rows_in[0].shape[0], chain, rows_in, params, outs)


@numba.njit(cache=True, parallel=True, nogil=True)
def _blend_kernel_parallel(chain, rows_in, params, outs):
    """Rows in chunks across the cores (a batch: rows are independent)."""
    n_rows = rows_in[0].shape[0]
    for c in numba.prange((n_rows + PARALLEL_CHUNK - 1) // PARALLEL_CHUNK):
        k0 = c * PARALLEL_CHUNK
        _blend_range(k0, min(n_rows, k0 + PARALLEL_CHUNK), chain, rows_in, params, outs)


@numba.njit(cache=True, nogil=True)
def _slerp_one(rot_a, rot_b, t, out):
    """``R_a exp(t log(R_a^T R_b))``, with the axis-angle log and exp in closed form.

    The axis comes from the skew part of ``R = R_a^T R_b`` except near pi, where that part
    vanishes: there ``(R + I) / 2 = u u^T``, so the axis is read from the column of its
    largest diagonal entry (never a near-zero pivot), and its sign follows the skew part
    where that still has one (both signs are the same rotation at exactly pi)."""
    rel = np.empty((3, 3))
    step = np.empty((3, 3))
    _mul3(rot_a, rot_b, True, rel)
    ax = rel[2, 1] - rel[1, 2]
    ay = rel[0, 2] - rel[2, 0]
    az = rel[1, 0] - rel[0, 1]
    norm = np.sqrt(ax * ax + ay * ay + az * az)  # 2 sin(angle)
    cos_angle = 0.5 * (rel[0, 0] + rel[1, 1] + rel[2, 2] - 1.0)
    angle = np.arctan2(0.5 * norm, cos_angle)  # accurate at both ends, unlike arccos
    if cos_angle >= -0.9 and norm < 1e-300:  # the identity: nothing to interpolate
        ax, ay, az, norm = 0.0, 0.0, 1.0, 1.0
        angle = 0.0
    elif cos_angle < -0.9:  # within about 26 deg of pi: the symmetric part is well conditioned
        cos_angle = max(-1.0, cos_angle)
        k = 0
        for i in range(1, 3):
            if rel[i, i] > rel[k, k]:
                k = i
        # symmetric part: cos(a) I + (1 - cos(a)) u u^T
        col = np.empty(3)
        pivot = np.sqrt(max(1e-300, (rel[k, k] - cos_angle) / (1.0 - cos_angle)))
        for i in range(3):
            col[i] = (rel[i, k] + rel[k, i]) / (2.0 * (1.0 - cos_angle) * pivot)
        col[k] = pivot
        if col[0] * ax + col[1] * ay + col[2] * az < 0.0:
            for i in range(3):
                col[i] = -col[i]
        ax, ay, az = col[0], col[1], col[2]
        norm = np.sqrt(ax * ax + ay * ay + az * az)
    ux, uy, uz = ax / norm, ay / norm, az / norm
    theta = t * angle
    c = np.cos(theta)
    s = np.sin(theta)
    v = 1.0 - c
    step[0, 0] = c + ux * ux * v
    step[0, 1] = ux * uy * v - uz * s
    step[0, 2] = ux * uz * v + uy * s
    step[1, 0] = uy * ux * v + uz * s
    step[1, 1] = c + uy * uy * v
    step[1, 2] = uy * uz * v - ux * s
    step[2, 0] = uz * ux * v - uy * s
    step[2, 1] = uz * uy * v + ux * s
    step[2, 2] = c + uz * uz * v
    _mul3(rot_a, step, False, out)


@numba.njit(cache=True, nogil=True)
def _mul3(a, b, transpose_a, out):
    """``out = a b`` (``a^T b`` with ``transpose_a``) for 3x3 arrays, in loops: numpy's
    ``@`` in a kernel would allocate and call BLAS for nine products."""
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc += (a[m, i] if transpose_a else a[i, m]) * b[m, j]
            out[i, j] = acc

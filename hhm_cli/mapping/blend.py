"""One finger's hybrid solve, compiled: the orientation input, q_C, and the blend (Fig. 3).

The building blocks that :mod:`hhm_cli.mapping.pipeline` calls, per frame, for each finger
whose gain k is above 0 (:mod:`hhm_cli.mapping.mapper` describes the steps and the choices):

1. the orientation input ``R_map = C R_M`` of eqs. (18)-(19) (:func:`orientation_targets`
   computes it for many frames at once, for ``hhm inspect``);
2. q_C's start where there is no previous frame to track (:func:`select_with`: the
   multi-start), then q_C, the slave IK of eq. (14) for the Cartesian input ``p_C`` alone
   (k = 1), with the posture term toward the joint-mapped ``q_Q``;
3. where k < 1, the blend of eq. (16): the tip input ``(1 - k) p_Q + k p_C`` with
   ``p_Q = FK(q_Q)``, the orientation slerped from ``R_Q`` to ``R_map`` by k, solved from
   ``(1 - k) q_Q + k q_C`` (in a tracked stream: from its previous answer) with the same
   posture term toward q_Q, so the problem becomes q_C's as k -> 1 and has the answer q_Q at
   k = 0 (continuous at both ends of the band);
4. the tip the answer reaches, for the residual and the thumb's miss.

They allocate nothing (the caller's memory), so they are compiled without reference counting
(see :mod:`hhm_cli.model.ik`).
"""

from __future__ import annotations

import numba
import numpy as np

from hhm_cli.model.ik import as_rows, pick, solve_memory_size, solve_with
from hhm_cli.model.kernels import carve1, carve2, pose_jacobian_into
from hhm_cli.model.kinematics import FingerChain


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
        pose_jacobian_into(
            m_steps, m_couple, m_tip_local, m_tip_rot, q_master[k], rot, pos, jac_p, jac_w, scratch
        )
        mul3(orientation, rot, False, rot_map[k])


@numba.njit(cache=True, nogil=True)
def select_memory_size(n, n_model):
    """Floats of working memory :func:`select_with` needs."""
    return 12 * n + 9 + 27 + 6 + solve_memory_size(n, n_model)


@numba.njit(cache=True, nogil=True, _nrt=False)
def select_with(chain, tips, book_q, target, rotation, q_joint, params, out, memory, its, conv):
    """q_C's start where there is no previous frame to track
    (:meth:`hhm_cli.mapping.mapper.HybridMapper` documents the rule): from q_Q and from the
    two codebook configurations whose tips are nearest to the target (exact distances), a
    short solve each; the lowest cost wins (:func:`hhm_cli.model.ik.pick`). In the caller's
    ``memory`` (:func:`select_memory_size`) and ``its`` (int64), ``conv`` (bool), 3 each."""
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
    starts, at = carve2(memory, 0, 3, n)
    refs, at = carve2(memory, at, 3, n)
    q, at = carve2(memory, at, 3, n)
    targets, at = carve2(memory, at, 3, 3)
    rotations = memory[at : at + 27].reshape((3, 3, 3))
    cost, at = carve1(memory, at + 27, 3)
    err, at = carve1(memory, at, 3)
    for j in range(n):
        starts[0, j] = q_joint[j]
        starts[1, j] = book_q[best, j]
        starts[2, j] = book_q[second, j]
    for s in range(3):
        for a in range(3):
            targets[s, a] = target[a]
            for b in range(3):
                rotations[s, a, b] = rotation[a, b]
        for j in range(n):
            refs[s, j] = q_joint[j]
    goals = (targets, rotations, w_o > 0.0, refs, w_r > 0.0, starts, w_o, w_r, iterations)
    outs = (q, err, its[:3], conv[:3], cost)
    first = n - n  # 0 as a runtime int64: a literal 0 or 3 would compile another copy
    solve_with(first, first + 3, chain, (*goals, 1e-7, 0.0, strict), outs, memory[at:])
    winner = pick(err, cost, strict)
    for j in range(n):
        out[j] = q[winner, j]


@numba.njit(cache=True, nogil=True)
def blend_memory_size(n, n_model, rows):
    """Floats of working memory :func:`blend_with` needs (its solves' included)."""
    return (
        12 + 6 * n + 3 * (2 * n_model + 7) + 21 + rows * (9 + n + 2) + solve_memory_size(n, n_model)
    )


@numba.njit(cache=True, nogil=True, _nrt=False)
def blend_with(k0, k1, chain, rows_in, params, outs, memory, its, conv):
    """Steps 2-4 of the module docstring for rows k0 .. k1 - 1 (on views of them), in the
    caller's ``memory`` (:func:`blend_memory_size`) and ``its`` (int64), ``conv`` (bool),
    one entry per row. Allocates nothing, so it is compiled without reference counting
    (see :func:`hhm_cli.model.ik._solve_with`).

    ``chain``: the slave finger as :func:`hhm_cli.model.ik.chain_arrays`; ``rows_in = (q_joint,
    rot_map, p_cart, gain, q_start, q_blend_start, tracked)``: where ``tracked`` is true the
    blend starts from ``q_blend_start`` (the previous frame's answer in a stream) instead of
    ``q_ref``;
    ``params = (w_o, w_r, max_iterations, tolerance, strict, switch, cart_given)``, where
    ``cart_given`` takes ``q_start`` as q_C without solving it again; ``outs = (q_out,
    q_cart, target, reached, failures)``.
    """
    steps, couple, tip_local, tip_rot = chain[0], chain[1], chain[2], chain[3]
    q_joint, rot_map, p_cart, gain, q_start, q_blend_start, tracked = rows_in
    q_joint, rot_map, p_cart = q_joint[k0:k1], rot_map[k0:k1], p_cart[k0:k1]
    gain, q_start = gain[k0:k1], q_start[k0:k1]
    q_blend_start, tracked = q_blend_start[k0:k1], tracked[k0:k1]
    w_o, w_r, max_iterations, tolerance, strict, switch, cart_given = params
    q_out, q_cart, target, reached, failures = outs
    q_out, q_cart, target = q_out[k0:k1], q_cart[k0:k1], target[k0:k1]
    reached, failures = reached[k0:k1], failures[k0:k1]
    rows, n = q_joint.shape
    n_scratch = 2 * steps.shape[0] + 7
    rot, at = carve2(memory, 0, 3, 3)
    pos, at = carve1(memory, at, 3)
    jac_p, at = carve2(memory, at, 3, n)
    jac_w, at = carve2(memory, at, 3, n)
    scratch, at = carve2(memory, at, n_scratch, 3)
    slerp_scratch, at = carve2(memory, at, 7, 3)
    rot_in = memory[at : at + 9 * rows].reshape((rows, 3, 3))
    q_ref, at = carve2(memory, at + 9 * rows, rows, n)
    err, at = carve1(memory, at, rows)
    cost, at = carve1(memory, at, rows)
    solve_memory = memory[at:]
    use_rot, use_ref = w_o > 0.0, w_r > 0.0
    # 2. q_C (eq. 14 for the Cartesian input alone), posture toward q_Q
    tail = (w_o, w_r, max_iterations, tolerance, 0.0, strict)
    goals = (p_cart, rot_map, use_rot, q_joint, use_ref, q_start, *tail)
    first = rows - rows  # 0 as a runtime int64 (see select_with)
    if cart_given:  # q_C is already solved (the start is the answer)
        for k in range(rows):
            conv[k] = True
            for j in range(n):
                q_cart[k, j] = q_start[k, j]
    else:
        solve_with(first, rows, chain, goals, (q_cart, err, its, conv, cost), solve_memory)
    # 3. the blend of eq. (16) where k < 1, started at q_ref, posture toward q_Q
    blend_goals = (target, rot_in, use_rot, q_joint, use_ref, q_ref, *tail)
    for k in range(rows):
        if not conv[k]:
            failures[k] += 1
        g = gain[k]
        if g >= 1.0:
            for j in range(n):
                q_out[k, j] = q_cart[k, j]
            for a in range(3):
                target[k, a] = p_cart[k, a]
            continue
        pose_jacobian_into(
            steps, couple, tip_local, tip_rot, q_joint[k], rot, pos, jac_p, jac_w, scratch
        )
        for a in range(3):
            target[k, a] = (1.0 - g) * pos[a] + g * p_cart[k, a]
        if switch:
            for a in range(3):
                for b in range(3):
                    rot_in[k, a, b] = rot_map[k, a, b]
        else:
            _slerp_one(rot, rot_map[k], g, rot_in[k], slerp_scratch)
        for j in range(n):
            if tracked[k]:
                q_ref[k, j] = q_blend_start[k, j]
            else:
                q_ref[k, j] = (1.0 - g) * q_joint[k, j] + g * q_cart[k, j]
        solve_with(k, k + 1, chain, blend_goals, (q_out, err, its, conv, cost), solve_memory)
        if not conv[k]:
            failures[k] += 1
    # 4. the tip reached
    for k in range(rows):
        pose_jacobian_into(
            steps, couple, tip_local, tip_rot, q_out[k], rot, pos, jac_p, jac_w, scratch
        )
        for a in range(3):
            reached[k, a] = pos[a]


@numba.njit(cache=True, nogil=True, _nrt=False)
def _slerp_one(rot_a, rot_b, t, out, scratch):
    """``R_a exp(t log(R_a^T R_b))``, with the axis-angle log and exp in closed form.

    The axis comes from the skew part of ``R = R_a^T R_b`` except near pi, where that part
    vanishes: there ``(R + I) / 2 = u u^T``, so the axis is read from the column of its
    largest diagonal entry (never a near-zero pivot), and its sign follows the skew part
    where that still has one (both signs are the same rotation at exactly pi). ``scratch``:
    (7, 3) working memory."""
    rel = scratch[0:3]
    step = scratch[3:6]
    mul3(rot_a, rot_b, True, rel)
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
        col = scratch[6]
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
    mul3(rot_a, step, False, out)


@numba.njit(cache=True, nogil=True, _nrt=False)
def mul3(a, b, transpose_a, out):
    """``out = a b`` (``a^T b`` with ``transpose_a``) for 3x3 arrays, in loops: numpy's
    ``@`` in a kernel would allocate and call BLAS for nine products."""
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc += (a[m, i] if transpose_a else a[i, m]) * b[m, j]
            out[i, j] = acc

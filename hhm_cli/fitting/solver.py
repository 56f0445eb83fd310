"""A finger's joints fitted to several of its points at once, compiled.

The residual is ``w_m (p_m(q) - target_m)`` over the finger's keypoints: the origins of some
of its model joints, then its tip. The Jacobian of the origin of joint m with respect to joint
i < m is ``w_i x (o_m - o_i)`` (revolute joints; the tip is the last point, moved by every
joint), gathered onto the drivers through the coupling as in
:func:`hhm_cli.model.ik._pose_jacobian`. Levenberg-Marquardt within the limits: a step that
raises the cost is undone and damped harder; a joint at a bound that the step pushes outward
is held for that step.

Why compiled: SciPy's least squares took 15 ms a frame for five fingers, two orders
of magnitude more than the mapping it feeds.
"""

from __future__ import annotations

import numba
import numpy as np

from hhm_cli.model.kernels import hold_joint, pose_into, spd_solve


@numba.njit(cache=True, nogil=True)
def _evaluate(chain, point_joints, target, weights, q, work, pts, jac, res):
    """Points, weighted residual and its Jacobian at q; returns the cost |res|^2."""
    steps, couple, tip_local, tip_rot = chain[0], chain[1], chain[2], chain[3]
    rot, pos, scratch = work
    n_model = steps.shape[0]
    pose_into(steps, couple, tip_local, tip_rot, q, rot, pos, scratch)
    k = point_joints.shape[0] + 1
    for m in range(k - 1):
        for a in range(3):
            pts[m, a] = scratch[point_joints[m], a]
    for a in range(3):
        pts[k - 1, a] = pos[a]
    cost = 0.0
    for row in range(3 * k):
        for j in range(q.shape[0]):
            jac[row, j] = 0.0
    for m in range(k):
        for a in range(3):
            r = weights[m] * (pts[m, a] - target[m, a])
            res[3 * m + a] = r
            cost += r * r
        last = point_joints[m] if m < k - 1 else n_model  # joints before the point move it
        for i in range(last):
            w0, w1, w2 = scratch[n_model + i, 0], scratch[n_model + i, 1], scratch[n_model + i, 2]
            d0 = pts[m, 0] - scratch[i, 0]
            d1 = pts[m, 1] - scratch[i, 1]
            d2 = pts[m, 2] - scratch[i, 2]
            src = int(couple[i, 0])
            f = couple[i, 1] * weights[m]
            jac[3 * m, src] += f * (w1 * d2 - w2 * d1)
            jac[3 * m + 1, src] += f * (w2 * d0 - w0 * d2)
            jac[3 * m + 2, src] += f * (w0 * d1 - w1 * d0)
    return cost


@numba.njit(cache=True, nogil=True)
def finger_tip(chain, q):
    """(3,) the tip of a finger (the solver's ``chain`` tuple) at its driver joints ``q``,
    hand frame: the contact rule asks for it several times a frame, and Pinocchio's through
    Python cost 20 us a call."""
    steps, couple, tip_local, tip_rot = chain[0], chain[1], chain[2], chain[3]
    n_model = steps.shape[0]
    rot, pos = np.empty((3, 3)), np.empty(3)
    scratch = np.empty((2 * n_model + 7, 3))
    pose_into(steps, couple, tip_local, tip_rot, q, rot, pos, scratch)
    return pos


EXCURSION_GRADIENT = 1e-9
"""m^2/rad: a held joint's cost gradient above this is an excursion (about 20 um of residual
through a 5 cm lever); clean keypoints at a limit give ~1e-16."""


@numba.njit(cache=True, nogil=True)
def _prior_cost(q, prior, info):
    """``(q - prior)^T info (q - prior)``."""
    c = 0.0
    n = q.shape[0]
    for i in range(n):
        di = q[i] - prior[i]
        for j in range(n):
            c += di * info[i, j] * (q[j] - prior[j])
    return c


@numba.njit(cache=True, nogil=True)
def fit_points(
    chain,
    point_joints,
    target,
    weights,
    q,
    max_iterations,
    tolerance,
    held,
    prior,
    prior_info,
    normal,
):
    """Fit ``q`` (in place, within ``chain``'s limits) so the finger's points meet ``target``
    ((k + 1, 3): the origins of ``point_joints``, then the tip); returns the RMS distance
    (unweighted). ``(q - prior)^T prior_info (q - prior)`` is added to the cost (m^2;
    ``prior_info`` (n, n) all zero: none), the pull of a tracker's prediction
    (:mod:`hhm_cli.fitting.tracking`). ``normal`` (n, n) is set to ``J^T J`` of the weighted
    keypoint residual at the answer, the information the frame's keypoints carry about the
    joints (m^2/rad^2). ``held[j]`` is set to 1 where the
    answer holds joint j at a limit that the keypoints push it past (the cost's gradient points
    out of the range by more than :data:`EXCURSION_GRADIENT`), else 0: the keypoints'
    excursions beyond the limits."""
    lo, hi = chain[4], chain[5]
    n_model = chain[0].shape[0]
    n = q.shape[0]
    k = point_joints.shape[0] + 1
    work = (np.empty((3, 3)), np.empty(3), np.empty((2 * n_model + 7, 3)))
    pts, pts_new = np.empty((k, 3)), np.empty((k, 3))
    jac, jac_new = np.empty((3 * k, n)), np.empty((3 * k, n))
    res, res_new = np.empty(3 * k), np.empty(3 * k)
    hess, grad = np.empty((n, n)), np.empty(n)
    chol, step, q_new = np.empty((n, n)), np.empty(n), np.empty(n)
    for j in range(n):
        q[j] = min(max(q[j], lo[j]), hi[j])
    cost = _evaluate(chain, point_joints, target, weights, q, work, pts, jac, res)
    cost += _prior_cost(q, prior, prior_info)
    damping = 1e-9
    for _ in range(max_iterations):
        for i in range(n):
            g = 0.0
            for row in range(3 * k):
                g += jac[row, i] * res[row]
            for j in range(n):
                g += prior_info[i, j] * (q[j] - prior[j])
            grad[i] = g
            for j in range(n):
                h = 0.0
                for row in range(3 * k):
                    h += jac[row, i] * jac[row, j]
                hess[i, j] = h + prior_info[i, j]
        for i in range(n):
            hess[i, i] += damping * (1.0 + hess[i, i])
        for j in range(n):  # a joint at a bound that the step would push out is held
            if (q[j] <= lo[j] and grad[j] > 0.0) or (q[j] >= hi[j] and grad[j] < 0.0):
                hold_joint(hess, grad, j)
        spd_solve(hess, grad, chol, step)
        moved = 0.0
        for j in range(n):
            q_new[j] = min(max(q[j] + step[j], lo[j]), hi[j])
            moved = max(moved, abs(q_new[j] - q[j]))
        new_cost = _evaluate(
            chain, point_joints, target, weights, q_new, work, pts_new, jac_new, res_new
        ) + _prior_cost(q_new, prior, prior_info)
        if new_cost <= cost:
            cost = new_cost
            for j in range(n):
                q[j] = q_new[j]
            for row in range(3 * k):
                res[row] = res_new[row]
                for j in range(n):
                    jac[row, j] = jac_new[row, j]
            for m in range(k):
                for a in range(3):
                    pts[m, a] = pts_new[m, a]
            damping = max(0.1 * damping, 1e-12)
            if moved < tolerance:
                break
        else:
            damping *= 10.0
            if damping > 1e8:
                break
    for i in range(n):  # the keypoints' own pull (the prior's is not an excursion)
        g = 0.0
        for row in range(3 * k):
            g += jac[row, i] * res[row]
        at_lo = q[i] <= lo[i] and g > EXCURSION_GRADIENT
        at_hi = q[i] >= hi[i] and g < -EXCURSION_GRADIENT
        held[i] = 1 if (at_lo or at_hi) else 0
        for j in range(n):
            h = 0.0
            for row in range(3 * k):
                h += jac[row, i] * jac[row, j]
            normal[i, j] = h
    total = 0.0
    for m in range(k):
        for a in range(3):
            d = pts[m, a] - target[m, a]
            total += d * d
    return np.sqrt(total / k)

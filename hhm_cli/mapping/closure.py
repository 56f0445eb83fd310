"""The pinching pair's gap closed by both chains at once (``mapping.pinch_closure: joint``).

Why: the pinch rounds (:mod:`hhm_cli.mapping.pipeline`, docs/mapping.md "Pinch rounds")
close a gap by alternating projections, the thumb toward the finger's tip and back. On
hands whose thumb and finger can touch in only a few configurations (the PSYONIC Ability:
a two-joint thumb against a one-driver finger, so the touching configurations are isolated
points), each frame's projections can end at a different one of them, and the output jumps:
147x the master's step on pinch seeds 800-819, where the one-pass mapping steps at most
2.7x and the step floor of any mapping is below 1.5x.

Instead: after the blends, the configuration of thumb and finger nearest to the blends'
answer ``b`` (Euclidean in the joints, within the limits) whose tips' gap is the one eq. (16)
asks of the two tips, ``(1 - k) (p_{T,Q} - p_{F,Q}) + k (p_{T,C} - p_{F,C})``, approached by
the same weight as the rounds (0 up to f = 0.5, then linear in f to 1 in the hull): a
projection onto the set of configurations with
that gap, by sequential quadratic programming (:func:`close_pair`). A projection depends only
on the point projected and the set, both continuous in the master's motion, so the closure
cannot switch branches where its set is smooth; it moves the pair only as far as the gap
needs, and not at all where the blends already meet their targets (inside H with reachable
targets: q_C exactly, as the paper).

Until 2026-12-21 the closure was damped Gauss-Newton steps from ``b`` (each the minimum-norm
step from the last iterate), which end on the set but not at its nearest point: where the
gap needed a long move and a joint met its limit on the way, the end point depended on the
iteration's path, and the Shadow's ring abduction jumped 14x the master's step in one frame
(pinch seed 817), where the projection steps 4.4x.
"""

from __future__ import annotations

import numba
import numpy as np

from hhm_cli.model.kernels import carve1, carve2, pose_jacobian_into

LAMBDA_REL = 1e-6
"""Damping of the 3x3 system, relative to its mean eigenvalue: it keeps a near-singular pair
(tips that cannot move apart in some direction) from a huge step, and biases the answer by
about this fraction of the gap's correction (1e-7 m on the Shadow's ring pinch of seed 817,
where the closure moves the joints 0.35 rad)."""
STEP_CAP_RAD = 0.2
"""The most a joint moves in one iteration (a trust region): a linearisation is not trusted
further than this."""
ITERATIONS = 30
STOP_M = 1e-6
"""The closure stops once the tips' gap is within this of its goal and an iteration moved
no joint more than :data:`STOP_RAD`."""
STOP_RAD = 1e-9


@numba.njit(cache=True, nogil=True)
def memory_size(n_t: int, n_f: int) -> int:
    """Floats of working memory :func:`close_pair` needs (compiled: the pipeline's
    ``map_range`` sizes its memory with it)."""
    return 9 + 6 + 6 * (n_t + n_f) + 9 + 12 + 7 * (n_t + n_f)


@numba.njit(cache=True, nogil=True, _nrt=False)
def _tip_jacobian(chain, q, rot, pos, jac_p, jac_w, scratch):
    steps, couple, tip_local, tip_rot = chain[0], chain[1], chain[2], chain[3]
    pose_jacobian_into(steps, couple, tip_local, tip_rot, q, rot, pos, jac_p, jac_w, scratch)


@numba.njit(cache=True, nogil=True, _nrt=False)
def close_pair(chain_t, chain_f, q_t, q_f, goal, weight, memory, scratch):
    """Move ``q_t`` and ``q_f`` (in place, within their chains' limits) to the configuration
    nearest to where they are (Euclidean in the joints) whose tips' gap ``p_T - p_F`` has gone
    a fraction ``weight`` of the way from where it is to ``goal`` (3,).

    Sequential quadratic programming with the identity as the Hessian: each iteration solves
    the constraint linearised at the current ``q``, ``g(q) + J (x - q) = aim``, for the ``x``
    nearest the start ``b``, ``x = b - J^T (J J^T)^-1 (g(q) - aim + J (b - q))``, with the
    joints that would leave their limits held at them (the rest solve again), and moves to it
    (at most :data:`STEP_CAP_RAD` a joint). Its fixed point is the projection's (the
    constraint met, ``x - b`` in the row space of J), so the answer depends on where the
    blends put the pair and on the goal only, not on how the iteration got there.

    ``chain_*`` as :func:`hhm_cli.model.ik.chain_arrays` (limits at 4 and 5); ``memory`` of
    :func:`memory_size` floats, ``scratch`` the pose kernel's (rows, 3). Returns the gap's
    remaining distance from its goal (m)."""
    n_t, n_f = q_t.shape[0], q_f.shape[0]
    rot, at = carve2(memory, 0, 3, 3)
    p_t, at = carve1(memory, at, 3)
    p_f, at = carve1(memory, at, 3)
    jt, at = carve2(memory, at, 3, n_t)
    jf, at = carve2(memory, at, 3, n_f)
    jwt, at = carve2(memory, at, 3, n_t)
    jwf, at = carve2(memory, at, 3, n_f)
    a, at = carve2(memory, at, 3, 3)
    c, at = carve1(memory, at, 3)
    y, at = carve1(memory, at, 3)
    rhs, at = carve1(memory, at, 3)
    aim, at = carve1(memory, at, 3)
    free_t, at = carve1(memory, at, n_t)
    free_f, at = carve1(memory, at, n_f)
    b_t, at = carve1(memory, at, n_t)
    b_f, at = carve1(memory, at, n_f)
    d_t, at = carve1(memory, at, n_t)
    d_f, at = carve1(memory, at, n_f)
    x_t, at = carve1(memory, at, n_t)
    x_f, at = carve1(memory, at, n_f)
    lo_t, hi_t, lo_f, hi_f = chain_t[4], chain_t[5], chain_f[4], chain_f[5]
    for j in range(n_t):
        b_t[j] = q_t[j]
    for j in range(n_f):
        b_f[j] = q_f[j]
    _tip_jacobian(chain_t, q_t, rot, p_t, jt, jwt, scratch)
    _tip_jacobian(chain_f, q_f, rot, p_f, jf, jwf, scratch)
    for i in range(3):
        aim[i] = (1.0 - weight) * (p_t[i] - p_f[i]) + weight * goal[i]
    for _ in range(ITERATIONS):
        left = 0.0
        for i in range(3):  # c = g(q) - aim + J (b - q), J = [J_T, -J_F]
            acc = p_t[i] - p_f[i] - aim[i]
            left += acc * acc
            for j in range(n_t):
                acc += jt[i, j] * (b_t[j] - q_t[j])
            for j in range(n_f):
                acc -= jf[i, j] * (b_f[j] - q_f[j])
            c[i] = acc
        left = np.sqrt(left)
        for j in range(n_t):
            free_t[j], d_t[j] = 1.0, 0.0
        for j in range(n_f):
            free_f[j], d_f[j] = 1.0, 0.0
        for _pass in range(n_t + n_f + 1):  # each pass holds more joints, or is the last
            trace = 0.0
            for i in range(3):
                for k in range(3):
                    acc = 0.0
                    for j in range(n_t):
                        acc += free_t[j] * jt[i, j] * jt[k, j]
                    for j in range(n_f):
                        acc += free_f[j] * jf[i, j] * jf[k, j]
                    a[i, k] = acc
                trace += a[i, i]
                rhs[i] = c[i]  # the held joints' moves are part of the right-hand side
                for j in range(n_t):
                    rhs[i] += (1.0 - free_t[j]) * jt[i, j] * d_t[j]
                for j in range(n_f):
                    rhs[i] -= (1.0 - free_f[j]) * jf[i, j] * d_f[j]
            if trace <= 0.0:  # every joint held (or none moves a tip): no step is left
                break
            for i in range(3):
                a[i, i] += LAMBDA_REL * trace / 3.0
            _solve3(a, rhs, y)
            held_t = _chain_step(jt, y, -1.0, b_t, lo_t, hi_t, free_t, d_t)  # x_T = b_T - J_T^T y
            held_f = _chain_step(jf, y, 1.0, b_f, lo_f, hi_f, free_f, d_f)  # x_F = b_F + J_F^T y
            if not (held_t or held_f):
                break
        moved = 0.0
        for j in range(n_t):
            x_t[j] = b_t[j] + d_t[j] - q_t[j]
            moved = max(moved, abs(x_t[j]))
        for j in range(n_f):
            x_f[j] = b_f[j] + d_f[j] - q_f[j]
            moved = max(moved, abs(x_f[j]))
        if left < STOP_M and moved < STOP_RAD:
            break
        scale = 1.0 if moved <= STEP_CAP_RAD else STEP_CAP_RAD / moved
        for j in range(n_t):
            q_t[j] = min(max(q_t[j] + scale * x_t[j], lo_t[j]), hi_t[j])
        for j in range(n_f):
            q_f[j] = min(max(q_f[j] + scale * x_f[j], lo_f[j]), hi_f[j])
        _tip_jacobian(chain_t, q_t, rot, p_t, jt, jwt, scratch)
        _tip_jacobian(chain_f, q_f, rot, p_f, jf, jwf, scratch)
    left = 0.0
    for i in range(3):
        left += (p_t[i] - p_f[i] - aim[i]) ** 2
    return np.sqrt(left)


@numba.njit(cache=True, nogil=True, inline="always", _nrt=False)
def _chain_step(jac, y, sign, b, lo, hi, free, d):
    """One chain's part of the step ``x = b + sign J^T y`` into ``d`` (``x - b``) for its free
    joints; a joint that would leave its limits is held at the limit (``free`` cleared).
    Returns whether any was."""
    held = False
    for j in range(b.shape[0]):
        if free[j] == 0.0:
            continue
        dj = sign * (jac[0, j] * y[0] + jac[1, j] * y[1] + jac[2, j] * y[2])
        v = b[j] + dj
        if v > hi[j] or v < lo[j]:
            free[j], held = 0.0, True
            d[j] = min(max(v, lo[j]), hi[j]) - b[j]
        else:
            d[j] = dj
    return held


@numba.njit(cache=True, nogil=True, _nrt=False)
def _solve3(a, b, x):
    """``x = a^-1 b`` for a symmetric positive definite (3, 3) ``a`` (Cramer's rule)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    c10 = a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]
    c11 = a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]
    c12 = a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]
    c20 = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    c21 = a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]
    c22 = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    x[0] = (c00 * b[0] + c10 * b[1] + c20 * b[2]) / det
    x[1] = (c01 * b[0] + c11 * b[1] + c21 * b[2]) / det
    x[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det

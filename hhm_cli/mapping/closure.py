"""The pinching pair's gap closed by both chains at once (``mapping.pinch_closure: joint``).

Why: the pinch rounds (:mod:`hhm_cli.mapping.pipeline`, docs/mapping.md "Pinch rounds")
close a gap by alternating projections, the thumb toward the finger's tip and back. On
hands whose thumb and finger can touch in only a few configurations (the PSYONIC Ability:
a two-joint thumb against a one-driver finger, so the touching configurations are isolated
points), each frame's projections can end at a different one of them, and the output jumps:
147x the master's step on pinch seeds 800-819, where the one-pass mapping steps at most
2.7x and the step floor of any mapping is below 1.5x.

Instead: after the blends, a few damped Gauss-Newton steps of the stacked problem

    min  |J_T dq_T - J_F dq_F + r|^2 + lambda |dq|^2,   r = (p_T - p_F) - goal,

from the blends' answer (``dq = -J^T (J J^T + lambda I)^-1 r``, joints at a limit that the
step pushes further frozen), where ``goal`` is the gap that eq. (16) asks of the two tips:
``(1 - k) (p_{T,Q} - p_{F,Q}) + k (p_{T,C} - p_{F,C})``, approached by the same smoothstep
weight as the rounds. A fixed, damped iteration from a continuous start is continuous in
its inputs, so the closure cannot switch branches on its own; it moves the pair only along
the gap, as little as it can (the minimum-norm step), and not at all where the blends
already meet their targets (inside H with reachable targets: q_C exactly, as the paper).
"""

from __future__ import annotations

import numba
import numpy as np

from hhm_cli.model.ik import _carve1, _carve2, _pose_jacobian

DAMPING_M = 1e-2
"""sqrt(lambda): a direction in which the pair's tips move less than this per radian is
damped, so a near-singular chain (a finger close to straight) is not thrown across its range
to close a millimetre; chosen as a tenth of a finger's length (no motion was used)."""
ITERATIONS = 20
STOP_M = 1e-6
"""The closure stops once the tips' gap is within this of its goal."""


@numba.njit(cache=True, nogil=True)
def memory_size(n_t: int, n_f: int) -> int:
    """Floats of working memory :func:`close_pair` needs (compiled: the pipeline's
    ``map_range`` sizes its memory with it)."""
    return 9 + 6 + 6 * (n_t + n_f) + 9 + 9 + n_t + n_f


@numba.njit(cache=True, nogil=True, _nrt=False)
def _tip_jacobian(chain, q, rot, pos, jac_p, jac_w, scratch):
    steps, couple, tip_local, tip_rot = chain[0], chain[1], chain[2], chain[3]
    _pose_jacobian(steps, couple, tip_local, tip_rot, q, rot, pos, jac_p, jac_w, scratch)


@numba.njit(cache=True, nogil=True, _nrt=False)
def close_pair(chain_t, chain_f, q_t, q_f, goal, weight, memory, scratch):
    """Move ``q_t`` and ``q_f`` (in place, within their chains' limits) so that the tips' gap
    ``p_T - p_F`` goes a fraction ``weight`` of the way from where it is to ``goal`` (3,).
    ``chain_*`` as :func:`hhm_cli.model.ik.chain_arrays` (limits at 4 and 5); ``memory`` of
    :func:`memory_size` floats, ``scratch`` the pose kernel's (rows, 3). Returns the gap's
    remaining distance from its goal (m)."""
    n_t, n_f = q_t.shape[0], q_f.shape[0]
    rot, at = _carve2(memory, 0, 3, 3)
    p_t, at = _carve1(memory, at, 3)
    p_f, at = _carve1(memory, at, 3)
    jt, at = _carve2(memory, at, 3, n_t)
    jf, at = _carve2(memory, at, 3, n_f)
    jwt, at = _carve2(memory, at, 3, n_t)
    jwf, at = _carve2(memory, at, 3, n_f)
    a, at = _carve2(memory, at, 3, 3)
    r, at = _carve1(memory, at, 3)
    y, at = _carve1(memory, at, 3)
    aim, at = _carve1(memory, at, 3)
    free_t, at = _carve1(memory, at, n_t)
    free_f, at = _carve1(memory, at, n_f)
    lo_t, hi_t, lo_f, hi_f = chain_t[4], chain_t[5], chain_f[4], chain_f[5]
    lam = DAMPING_M * DAMPING_M
    _tip_jacobian(chain_t, q_t, rot, p_t, jt, jwt, scratch)
    _tip_jacobian(chain_f, q_f, rot, p_f, jf, jwf, scratch)
    for i in range(3):
        aim[i] = (1.0 - weight) * (p_t[i] - p_f[i]) + weight * goal[i]
    left = 0.0
    for _ in range(ITERATIONS):
        left = 0.0
        for i in range(3):
            r[i] = p_t[i] - p_f[i] - aim[i]
            left += r[i] * r[i]
        left = np.sqrt(left)
        if left < STOP_M:
            break
        for j in range(n_t):
            free_t[j] = 1.0
        for j in range(n_f):
            free_f[j] = 1.0
        for _pass in range(n_t + n_f + 1):  # each pass frees no joint, or freezes one more
            for i in range(3):
                for k in range(3):
                    acc = lam if i == k else 0.0
                    for j in range(n_t):
                        acc += free_t[j] * jt[i, j] * jt[k, j]
                    for j in range(n_f):
                        acc += free_f[j] * jf[i, j] * jf[k, j]
                    a[i, k] = acc
            _solve3(a, r, y)
            frozen = False
            for j in range(n_t):  # dq_T = -J_T^T y
                if free_t[j] == 0.0:
                    continue
                d = -(jt[0, j] * y[0] + jt[1, j] * y[1] + jt[2, j] * y[2])
                if (d > 0.0 and q_t[j] >= hi_t[j]) or (d < 0.0 and q_t[j] <= lo_t[j]):
                    free_t[j], frozen = 0.0, True
            for j in range(n_f):  # dq_F = +J_F^T y
                if free_f[j] == 0.0:
                    continue
                d = jf[0, j] * y[0] + jf[1, j] * y[1] + jf[2, j] * y[2]
                if (d > 0.0 and q_f[j] >= hi_f[j]) or (d < 0.0 and q_f[j] <= lo_f[j]):
                    free_f[j], frozen = 0.0, True
            if not frozen:
                break
        for j in range(n_t):
            d = -free_t[j] * (jt[0, j] * y[0] + jt[1, j] * y[1] + jt[2, j] * y[2])
            q_t[j] = min(max(q_t[j] + d, lo_t[j]), hi_t[j])
        for j in range(n_f):
            d = free_f[j] * (jf[0, j] * y[0] + jf[1, j] * y[1] + jf[2, j] * y[2])
            q_f[j] = min(max(q_f[j] + d, lo_f[j]), hi_f[j])
        _tip_jacobian(chain_t, q_t, rot, p_t, jt, jwt, scratch)
        _tip_jacobian(chain_f, q_f, rot, p_f, jf, jwf, scratch)
    left = 0.0
    for i in range(3):
        left += (p_t[i] - p_f[i] - aim[i]) ** 2
    return np.sqrt(left)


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

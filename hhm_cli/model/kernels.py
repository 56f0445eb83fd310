"""Compiled primitives shared by the solvers and the mapping's kernels: the tip pose and its
Jacobian of a chain's steps (eqs. 12-14's forward kinematics), small copies, carving of
caller-owned working memory, and a Cholesky solve.

Why one module: the IK (:mod:`hhm_cli.model.ik`), the mapping pipeline
(:mod:`hhm_cli.mapping.pipeline`, :mod:`hhm_cli.mapping.blend`,
:mod:`hhm_cli.mapping.closure`) and the keypoint fit (:mod:`hhm_cli.fitting.solver`) all
call them from compiled code. They allocate nothing (``_nrt=False``): every array is the
caller's, because in compiled code each allocation and each array view costs reference
counting that was most of a mapped frame's time.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, _nrt=False)
def pose_into(steps, couple, tip_local, tip_rot_local, q, rot, pos, scratch):
    """Tip pose of ``T = A_1 Rz(a_1) ... A_n Rz(a_n) B`` (hand frame) into ``rot`` and
    ``pos``, leaving each joint's origin and axis in rows ``i`` and ``n + i`` of ``scratch``
    for :func:`pose_jacobian_into` (the master side of a frame needs the pose alone).

    The running frame lives in scalars, and ``scratch`` is indexed, never sliced: every array
    view costs two atomic reference-count operations in compiled code, which were most of a
    mapped frame's time."""
    n = steps.shape[0]
    r00, r01, r02 = steps[0, 0, 0], steps[0, 0, 1], steps[0, 0, 2]
    r10, r11, r12 = steps[0, 1, 0], steps[0, 1, 1], steps[0, 1, 2]
    r20, r21, r22 = steps[0, 2, 0], steps[0, 2, 1], steps[0, 2, 2]
    t0, t1, t2 = steps[0, 0, 3], steps[0, 1, 3], steps[0, 2, 3]
    for i in range(n):
        if i > 0:
            x, y, z = steps[i, 0, 3], steps[i, 1, 3], steps[i, 2, 3]
            t0, t1, t2 = (
                t0 + r00 * x + r01 * y + r02 * z,
                t1 + r10 * x + r11 * y + r12 * z,
                t2 + r20 * x + r21 * y + r22 * z,
            )
            a00, a01, a02 = steps[i, 0, 0], steps[i, 0, 1], steps[i, 0, 2]
            a10, a11, a12 = steps[i, 1, 0], steps[i, 1, 1], steps[i, 1, 2]
            a20, a21, a22 = steps[i, 2, 0], steps[i, 2, 1], steps[i, 2, 2]
            r00, r01, r02 = (
                r00 * a00 + r01 * a10 + r02 * a20,
                r00 * a01 + r01 * a11 + r02 * a21,
                r00 * a02 + r01 * a12 + r02 * a22,
            )
            r10, r11, r12 = (
                r10 * a00 + r11 * a10 + r12 * a20,
                r10 * a01 + r11 * a11 + r12 * a21,
                r10 * a02 + r11 * a12 + r12 * a22,
            )
            r20, r21, r22 = (
                r20 * a00 + r21 * a10 + r22 * a20,
                r20 * a01 + r21 * a11 + r22 * a21,
                r20 * a02 + r21 * a12 + r22 * a22,
            )
        scratch[i, 0], scratch[i, 1], scratch[i, 2] = t0, t1, t2
        scratch[n + i, 0], scratch[n + i, 1], scratch[n + i, 2] = r02, r12, r22
        angle = couple[i, 1] * q[int(couple[i, 0])] + couple[i, 2]
        c_q = np.cos(angle)
        s_q = np.sin(angle)
        r00, r01 = c_q * r00 + s_q * r01, c_q * r01 - s_q * r00
        r10, r11 = c_q * r10 + s_q * r11, c_q * r11 - s_q * r10
        r20, r21 = c_q * r20 + s_q * r21, c_q * r21 - s_q * r20
    x, y, z = tip_local[0], tip_local[1], tip_local[2]
    pos[0] = t0 + r00 * x + r01 * y + r02 * z
    pos[1] = t1 + r10 * x + r11 * y + r12 * z
    pos[2] = t2 + r20 * x + r21 * y + r22 * z
    for b in range(3):
        x, y, z = tip_rot_local[0, b], tip_rot_local[1, b], tip_rot_local[2, b]
        rot[0, b] = r00 * x + r01 * y + r02 * z
        rot[1, b] = r10 * x + r11 * y + r12 * z
        rot[2, b] = r20 * x + r21 * y + r22 * z


@numba.njit(cache=True, nogil=True, _nrt=False)
def pose_jacobian_into(steps, couple, tip_local, tip_rot_local, q, rot, pos, jac_p, jac_w, scratch):
    """Tip pose and geometric Jacobian of ``T = A_1 Rz(a_1) ... A_n Rz(a_n) B`` (hand frame)
    into the given output arrays, with the joint angles ``a_i = mult_i q[src_i] + off_i`` of
    the coupling ``couple``, (n, 3) rows ``(src_i, mult_i, off_i)``
    (:mod:`hhm_cli.model.coupling`; one float array, since numba's parallel kernels do not take
    tuples that mix integer and float arrays): the Jacobian
    is with respect to the m drivers ``q`` (chain rule, column ``src_i`` gathers
    ``mult_i`` times joint i's column). ``scratch`` is (2 n + 7, 3) working memory, passed in
    so that the IK's inner loop allocates nothing."""
    n = steps.shape[0]
    m = q.shape[0]
    pose_into(steps, couple, tip_local, tip_rot_local, q, rot, pos, scratch)
    for j in range(m):
        for a in range(3):
            jac_p[a, j] = 0.0
            jac_w[a, j] = 0.0
    for i in range(n):
        d0 = pos[0] - scratch[i, 0]
        d1 = pos[1] - scratch[i, 1]
        d2 = pos[2] - scratch[i, 2]
        w0, w1, w2 = scratch[n + i, 0], scratch[n + i, 1], scratch[n + i, 2]
        j = int(couple[i, 0])
        f = couple[i, 1]
        jac_w[0, j] += f * w0
        jac_w[1, j] += f * w1
        jac_w[2, j] += f * w2
        jac_p[0, j] += f * (w1 * d2 - w2 * d1)
        jac_p[1, j] += f * (w2 * d0 - w0 * d2)
        jac_p[2, j] += f * (w0 * d1 - w1 * d0)


@numba.njit(cache=True, nogil=True, inline="always", _nrt=False)
def hold_joint(hess, grad, j):
    """Take joint j out of a Newton system ``hess step = -grad`` (its step becomes 0): a
    joint at a bound that the step would push outward is held for that step."""
    for m in range(hess.shape[0]):
        hess[j, m] = 0.0
        hess[m, j] = 0.0
    hess[j, j] = 1.0
    grad[j] = 0.0


@numba.njit(cache=True, nogil=True, inline="always", _nrt=False)
def copy1(dst, src):
    """``dst[:] = src`` without the temporary a slice assignment may make."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@numba.njit(cache=True, nogil=True, inline="always", _nrt=False)
def copy2(dst, src):
    """``dst[:, :] = src`` likewise."""
    for i in range(dst.shape[0]):
        for j in range(dst.shape[1]):
            dst[i, j] = src[i, j]


@numba.njit(cache=True, nogil=True, inline="always", _nrt=False)
def carve1(memory, at, n):
    """``memory[at:at + n]`` and the next offset."""
    return memory[at : at + n], at + n


@numba.njit(cache=True, nogil=True, inline="always", _nrt=False)
def carve2(memory, at, rows, cols):
    """``memory[at:...]`` as a C-contiguous (rows, cols) view, and the next offset."""
    return memory[at : at + rows * cols].reshape((rows, cols)), at + rows * cols


@numba.njit(cache=True, nogil=True, _nrt=False)
def spd_solve(a, b, chol, out):
    """``out = -a^-1 b`` for a symmetric positive definite ``a`` (Cholesky, in scratch
    ``chol``). The damped Gauss-Newton matrix always is; for 4-6 joints this costs a tenth
    of a LAPACK call from compiled code, which allocates. Returns False (and a meaningless
    ``out``) when ``a`` is not positive definite."""
    n = a.shape[0]
    ok = True
    for i in range(n):
        for j in range(i + 1):
            acc = a[i, j]
            for m in range(j):
                acc -= chol[i, m] * chol[j, m]
            if i == j:
                ok = ok and acc > 0.0
                chol[i, i] = np.sqrt(acc)
            else:
                chol[i, j] = acc / chol[j, j]
    for i in range(n):  # forward: L y = -b
        acc = -b[i]
        for m in range(i):
            acc -= chol[i, m] * out[m]
        out[i] = acc / chol[i, i]
    for i in range(n - 1, -1, -1):  # back: L^T x = y
        acc = out[i]
        for m in range(i + 1, n):
            acc -= chol[m, i] * out[m]
        out[i] = acc / chol[i, i]
    return ok

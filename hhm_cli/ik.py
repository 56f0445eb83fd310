"""Inverse kinematics of one finger: damped least squares with position priority.

This is the slave IK of eq. (14) and the reachability test of eq. (5). It is a
Levenberg-Marquardt solver with Sugihara's robust damping (paper ref. [20]) on the stacked,
weighted residual

    r(q) = [ (p(q) - p*) / L ;  sqrt(w_o) vec(R(q) - R*) ;  sqrt(w_r) (q - q_ref) ]

where L is the finger's reach (so position errors are dimensionless), the orientation term is
the Frobenius distance of the tip rotation to its target (exact Jacobian, smooth everywhere) and
the posture term pulls gently toward a reference configuration (the joint-mapped one), which
makes the solution unique where the finger is redundant for the task. Position priority
(paper footnote 2) comes from the weights: with ``w_o = 1e-2`` an orientation error of one
radian costs as much as a position error of a tenth of the reach, and the damping follows the
*position* error only (``lambda = |r_p|^2 / 2 + w_n``), so it vanishes once the position is met
and the solver converges quickly in the remaining, orientation-only directions.

Joint limits are always respected: every iterate is clamped into the box, and a joint at a
bound whose step would push it outward is frozen for that step so the others take over.

Every function works on N problems at once (numpy); ``solve`` with N = 1 uses Pinocchio for FK
and the Jacobian, which is faster than numpy for one configuration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hhm_cli.kinematics import FingerChain, JacobianBatch

DAMPING_FLOOR = 1e-9
"""``w_n`` of the robust damping (dimensionless; position residuals are divided by the reach)."""


@dataclass(frozen=True)
class IkWeights:
    """Relative weights of the secondary objectives (position has weight 1)."""

    orientation: float = 1e-2
    posture: float = 1e-4


@dataclass(frozen=True)
class IkResult:
    """Solutions of N IK problems."""

    q: np.ndarray
    """(N, n) within the joint limits."""
    position_error_m: np.ndarray
    """(N,) |p(q) - p*|."""
    iterations: np.ndarray
    """(N,) iterations used."""
    converged: np.ndarray
    """(N,) the last step was below the tolerance."""
    cost: np.ndarray
    """(N,) the weighted objective ``|r|^2 / 2`` at the solution (compares solutions)."""


def _skews(omega: np.ndarray) -> np.ndarray:
    """Skew matrices of the columns of ``omega`` (..., 3, n) as (..., n, 3, 3)."""
    w = np.moveaxis(omega, -2, -1)  # (..., n, 3)
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1] = -w[..., 2]
    out[..., 0, 2] = w[..., 1]
    out[..., 1, 0] = w[..., 2]
    out[..., 1, 2] = -w[..., 0]
    out[..., 2, 0] = -w[..., 1]
    out[..., 2, 1] = w[..., 0]
    return out


def solve_one(
    chain: FingerChain,
    target_position_m: np.ndarray,
    q_start: np.ndarray,
    target_rotation: np.ndarray | None = None,
    q_reference: np.ndarray | None = None,
    weights: IkWeights = IkWeights(),
    max_iterations: int = 60,
    tolerance_rad: float = 1e-10,
) -> IkResult:
    """:func:`solve` for one problem, with Pinocchio FK/Jacobian and 2-D numpy only.

    The same iteration as :func:`solve` (tests check they agree to 1e-12 rad); kept separate
    because the batched version's einsum/stacked-array overhead dominates for N = 1, and the
    online mapper solves one frame at a time at control rate.
    """
    lo, hi = chain.lower_rad, chain.upper_rad
    q = np.clip(np.array(q_start, dtype=float).reshape(-1), lo, hi)
    target_p = np.asarray(target_position_m, dtype=float).reshape(3)
    n = q.size
    inv_reach = 1.0 / chain.reach_m()
    w_o = weights.orientation if target_rotation is not None else 0.0
    w_r = weights.posture if q_reference is not None else 0.0
    q_ref = None if q_reference is None else np.asarray(q_reference, dtype=float).reshape(-1)
    target_r = None if target_rotation is None else np.asarray(target_rotation).reshape(3, 3)
    diag = np.arange(n)
    skew = np.zeros((n, 3, 3))
    iterations = 0
    converged = False
    for _ in range(max_iterations):
        rot, pos, jac = chain.tip_pose_jacobian(q)
        r_p = (pos - target_p) * inv_reach
        j_p = jac[:3] * inv_reach
        hess = j_p.T @ j_p
        grad = j_p.T @ r_p
        if w_o > 0.0:
            w = jac[3:]
            skew[:, 0, 1] = -w[2]
            skew[:, 0, 2] = w[1]
            skew[:, 1, 0] = w[2]
            skew[:, 1, 2] = -w[0]
            skew[:, 2, 0] = -w[1]
            skew[:, 2, 1] = w[0]
            j_o = (skew @ rot).reshape(n, 9)  # row j: vec(S(w_j) R) = d vec(R) / dq_j
            hess += w_o * (j_o @ j_o.T)
            grad += w_o * (j_o @ (rot - target_r).reshape(9))
        if w_r > 0.0:
            hess[diag, diag] += w_r
            grad += w_r * (q - q_ref)
        hess[diag, diag] += 0.5 * float(r_p @ r_p) + DAMPING_FLOOR
        step = -np.linalg.solve(hess, grad)
        blocked = ((q <= lo) & (step < 0.0)) | ((q >= hi) & (step > 0.0))
        if blocked.any():
            free = ~blocked
            h_b = hess * np.outer(free, free)
            h_b[diag[blocked], diag[blocked]] = 1.0
            step = -np.linalg.solve(h_b, grad * free)
        q_new = np.minimum(np.maximum(q + step, lo), hi)
        moved = float(np.abs(q_new - q).max())
        q = q_new
        iterations += 1
        if moved < tolerance_rad:
            converged = True
            break
    rot, pos = chain.tip_pose(q)
    error = float(np.linalg.norm(pos - target_p))
    cost = 0.5 * (error * inv_reach) ** 2
    if w_o > 0.0:
        cost += 0.5 * w_o * float(((rot - target_r) ** 2).sum())
    if w_r > 0.0:
        cost += 0.5 * w_r * float(((q - q_ref) ** 2).sum())
    return IkResult(
        q=q[None],
        position_error_m=np.array([error]),
        iterations=np.array([iterations]),
        converged=np.array([converged]),
        cost=np.array([cost]),
    )


def _kinematics(chain: FingerChain, q: np.ndarray) -> JacobianBatch:
    if q.shape[0] == 1:
        rot, pos = chain.tip_pose(q[0])
        jac = chain.tip_jacobian(q[0])
        return JacobianBatch(rot[None], pos[None], jac[None, :3], jac[None, 3:])
    return chain.tip_jacobians(q)


def solve(
    chain: FingerChain,
    target_position_m: np.ndarray,
    q_start: np.ndarray,
    target_rotation: np.ndarray | None = None,
    q_reference: np.ndarray | None = None,
    weights: IkWeights = IkWeights(),
    max_iterations: int = 60,
    tolerance_rad: float = 1e-10,
    box_half_m: float | None = None,
) -> IkResult:
    """Solve N IK problems of one finger.

    Args:
        chain: The finger.
        target_position_m: (N, 3) tip position targets, hand frame.
        q_start: (N, n) initial configurations (clamped into the limits first).
        target_rotation: (N, 3, 3) tip orientation targets, or None for position only.
        q_reference: (N, n) posture reference, or None for no posture term.
        weights: Secondary objective weights.
        max_iterations: Iteration cap per problem.
        tolerance_rad: A problem stops when its largest joint step is below this.
        box_half_m: If given, the position target is the axis-aligned cube of this half side
            around ``target_position_m`` (residual: the tip's offset from the cube), as the
            reachability test of eq. (5) needs; ``position_error_m`` is then that offset.

    Returns:
        The solutions; never raises for an unreachable target (the error is reported).
    """
    lo, hi = chain.lower_rad, chain.upper_rad
    q = np.clip(np.array(q_start, dtype=float, ndmin=2), lo, hi)
    target_p = np.atleast_2d(target_position_m)
    n_prob, n = q.shape
    inv_reach = 1.0 / chain.reach_m()
    w_o = weights.orientation if target_rotation is not None else 0.0
    w_r = weights.posture if q_reference is not None else 0.0
    iterations = np.zeros(n_prob, dtype=np.int64)
    converged = np.zeros(n_prob, dtype=bool)
    active = np.arange(n_prob)
    eye = np.eye(n)
    for _ in range(max_iterations):
        if active.size == 0:
            break
        qa = q[active]
        kin = _kinematics(chain, qa)
        offset = kin.position_m - target_p[active]
        j_p = kin.linear * inv_reach  # (A, 3, n)
        if box_half_m is not None:
            outside = np.abs(offset) > box_half_m
            offset = np.where(outside, offset - np.sign(offset) * box_half_m, 0.0)
            j_p = j_p * outside[:, :, None]
        r_p = offset * inv_reach  # (A, 3)
        hess = np.einsum("aki,akj->aij", j_p, j_p)
        grad = np.einsum("aki,ak->ai", j_p, r_p)
        if w_o > 0.0:
            rot = kin.rotation
            r_o = (rot - target_rotation[active]).reshape(-1, 9)
            # d vec(R) / dq_j = vec(S(omega_j) R), S the skew matrix of the joint's omega
            d_rot = _skews(kin.angular) @ rot[:, None]  # (A, n, 3, 3)
            j_o = d_rot.reshape(-1, n, 9).transpose(0, 2, 1)
            hess += w_o * np.einsum("aki,akj->aij", j_o, j_o)
            grad += w_o * np.einsum("aki,ak->ai", j_o, r_o)
        if w_r > 0.0:
            hess += w_r * eye
            grad += w_r * (qa - q_reference[active])
        damping = 0.5 * np.einsum("ak,ak->a", r_p, r_p) + DAMPING_FLOOR
        hess += damping[:, None, None] * eye
        step = -np.linalg.solve(hess, grad[..., None])[..., 0]
        # Freeze joints at a bound that the step would push outward, then solve again.
        blocked = ((qa <= lo) & (step < 0.0)) | ((qa >= hi) & (step > 0.0))
        if blocked.any():
            rows = blocked.any(axis=1)
            free = ~blocked[rows]
            h_b = hess[rows] * (free[:, :, None] & free[:, None, :]) + eye * ~free[:, None, :]
            g_b = grad[rows] * free
            step[rows] = -np.linalg.solve(h_b, g_b[..., None])[..., 0]
        q_new = np.clip(qa + step, lo, hi)
        moved = np.abs(q_new - qa).max(axis=1)
        q[active] = q_new
        iterations[active] += 1
        done = moved < tolerance_rad
        converged[active[done]] = True
        active = active[~done]
    if n_prob == 1:
        rot, pos = chain.tip_pose(q[0])
        rotation, position = rot[None], pos[None]
    else:
        pose = chain.tip_poses(q)
        rotation, position = pose.rotation, pose.position_m
    offset = position - target_p
    if box_half_m is not None:
        offset = np.sign(offset) * np.maximum(np.abs(offset) - box_half_m, 0.0)
    error = np.linalg.norm(offset, axis=1)
    cost = 0.5 * (error * inv_reach) ** 2
    if w_o > 0.0:
        cost = cost + 0.5 * w_o * ((rotation - target_rotation) ** 2).sum(axis=(1, 2))
    if w_r > 0.0:
        cost = cost + 0.5 * w_r * ((q - q_reference) ** 2).sum(axis=1)
    return IkResult(
        q=q, position_error_m=error, iterations=iterations, converged=converged, cost=cost
    )

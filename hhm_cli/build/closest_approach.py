"""Can two fingertips meet? The exact test behind a contact set that voxels miss.

The contact set P of eq. (6) is the intersection of two voxel sets. On a hand whose fingers
have two joints, or one driver (coupled joints), the workspaces are surfaces or curves, and
two of them cross along a curve or at points: voxel rounding may then find no shared voxel
although the tips meet exactly (issue 11 measured "0 voxels" on a thumb-ring pair whose tips
touch). So before a pair is left out, or when the voxels give too few points for a hull, the
build asks the question directly:

    min |p_T(q_T) - p_F(q_F)|   over q_T, q_F inside their (coupled) joint limits,

by bounded least squares (scipy's trust-region reflective method, exact Jacobian
``[J_T, -J_F]``) from many starts: the pairs of configurations whose tips lie nearest
among random samples of both fingers, plus random pairs. Every solution whose tips come
within the granularity is a *contact configuration*; their midpoints are the contact points
the build uses in place of the missed voxels. A pair is left out only when the smallest
distance found exceeds the granularity, and the build reports that distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import cKDTree

from hhm_cli.model.kinematics import FingerChain

SAMPLES = 20_000
"""Random configurations per finger from which the nearest tip pairs seed the starts."""
STARTS = 96
"""Bounded least-squares runs per pair (nearest pairs, then random pairs)."""


@dataclass(frozen=True)
class ClosestApproach:
    """The smallest thumb-finger tip distance found, and the contact configurations."""

    distance_m: float
    q_thumb: np.ndarray
    """(n_T,) the configuration of the smallest distance."""
    q_finger: np.ndarray
    contact_points_m: np.ndarray
    """(K, 3) midpoints of the two tips of every solution within ``within_m``, hand frame."""
    starts: int


def closest_approach(
    thumb: FingerChain, finger: FingerChain, within_m: float, seed: int = 0
) -> ClosestApproach:
    """The minimum tip distance of two fingers of one hand (see the module docstring)."""
    rng = np.random.default_rng(seed)
    n_t, n_f = thumb.n_joints, finger.n_joints
    q_t = rng.uniform(thumb.lower_rad, thumb.upper_rad, (SAMPLES, n_t))
    q_f = rng.uniform(finger.lower_rad, finger.upper_rad, (SAMPLES, n_f))
    tips_f = finger.tip_positions(q_f)
    dist, near = cKDTree(tips_f).query(thumb.tip_positions(q_t))
    order = np.argsort(dist)
    n_near = STARTS * 3 // 4
    starts = [(q_t[i], q_f[near[i]]) for i in order[:n_near]]
    starts += [(q_t[i], q_f[i]) for i in rng.integers(0, SAMPLES, STARTS - n_near)]
    lower = np.concatenate([thumb.lower_rad, finger.lower_rad])
    upper = np.concatenate([thumb.upper_rad, finger.upper_rad])
    free = upper > lower  # a joint of zero range is not a variable (least_squares refuses it)

    def full(x: np.ndarray) -> np.ndarray:
        q = lower.copy()
        q[free] = x
        return q

    def residual(x: np.ndarray) -> np.ndarray:
        q = full(x)
        return thumb.tip_pose(q[:n_t])[1] - finger.tip_pose(q[n_t:])[1]

    def jacobian(x: np.ndarray) -> np.ndarray:
        q = full(x)
        jac = np.hstack([thumb.tip_jacobian(q[:n_t])[:3], -finger.tip_jacobian(q[n_t:])[:3]])
        return jac[:, free]

    best = (np.inf, None)
    contacts = []
    for a, b in starts:
        x0 = np.concatenate([a, b])[free]
        if not free.any():
            x = x0
        else:
            sol = least_squares(
                residual,
                x0,
                jac=jacobian,
                bounds=(lower[free], upper[free]),
                method="trf",
                xtol=1e-12,
                ftol=1e-15,
                gtol=1e-15,
                max_nfev=200,
            )
            x = sol.x
        q = full(np.clip(x, lower[free], upper[free]))
        p_t = thumb.tip_pose(q[:n_t])[1]
        p_f = finger.tip_pose(q[n_t:])[1]
        d = float(np.linalg.norm(p_t - p_f))
        if d < best[0]:
            best = (d, q)
        if d <= within_m:
            contacts.append(0.5 * (p_t + p_f))
    q = best[1]
    return ClosestApproach(
        distance_m=best[0],
        q_thumb=q[:n_t],
        q_finger=q[n_t:],
        contact_points_m=np.array(contacts).reshape(-1, 3),
        starts=len(starts),
    )

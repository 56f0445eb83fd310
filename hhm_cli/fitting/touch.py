"""A touch stays a touch: with smoothing on, thumb and finger tips that the keypoints show
touching are fitted touching.

Why: the fit of each finger follows its own keypoints, so two tips that touch in the
keypoints are fitted apart in two cases. (1) Noise: after the filter each tip is still known
to a millimetre or two, and two such tips are 3-4 mm apart on average at a touch; the slave,
which copies the master's thumb-finger vector inside the paper's band (eqs. 22-23), then
stays open. (2) Limits: where the keypoints ask for a joint beyond the master's limit (the
authors' motion bends thumb_2 to 130 deg, limit 120 deg, at its ring and little contacts),
the thumb's tip cannot reach its keypoint and the finger's does not come to meet it.

The rule, per thumb-finger pair, each frame:

1. The observed vector from the finger's tip keypoint to the thumb's, in the hand frame,
   followed by a constant-velocity filter (noise sqrt(2) sigma_m per coordinate: the
   difference of two keypoints; acceleration :data:`VECTOR_ACCEL_M_S2`).
2. The probability that the tips touch, a logistic in its squared length, one half at
   :data:`RADIUS_SIGMAS` sigma_m and as wide as :data:`WIDTH_SIGMAS` sigma_m (the posterior of
   a touch against a spread-out alternative under Gaussian noise has this form): 1 at a touch,
   below 1e-3 beyond about 5.5 sigma_m.
3. The fitted thumb-finger tip vector is shrunk by (1 - that probability), and both fingers'
   joints are moved to meet it with the least change in the metric of the filter's own joint
   covariances (the conditional mean given the shrunk vector, linearised and repeated; a
   joint at a limit that the move pushes outward is held), within the limits.

Only the output moves: the filters keep their own estimates, so the rule adds no lag and
cannot feed on itself. The price is that with sigma_m = 2 mm, tips closer than about 8 mm
are drawn at least halfway together (docs/keypoints.md measures how much).
"""

from __future__ import annotations

import math

import numpy as np

from hhm_cli.fitting.tracking import ConstantVelocityTracker
from hhm_cli.model.kinematics import FingerChain

RADIUS_SIGMAS = 4.0
"""Where the touch probability is one half, in keypoint noise sigmas (8 mm at 2 mm). Chosen
with :data:`WIDTH_SIGMAS` and :data:`VECTOR_ACCEL_M_S2` on generated pinch motions (seeds
9001-9020, 60 Hz, noise seeds 1-2): the least distortion of the approach that closed every
contact to 3 mm; judged on the authors' motion and seeds 9101-9120 (docs/keypoints.md)."""
WIDTH_SIGMAS = 1.0
"""The logistic's width in squared distance is 2 (this * sigma_m)^2."""
VECTOR_ACCEL_M_S2 = 10.0
"""The observed tip vector's unpredicted acceleration (m/s^2)."""
NEGLIGIBLE = 1e-3
"""A touch probability below this leaves the pair as fitted (no correction computed)."""
ROUNDS = 4
"""Linearised correction steps at most (each re-evaluates the tips and the held joints)."""
CLOSE_ENOUGH_M = 1e-6
"""The correction stops once the tip vector is this close to its target."""


def touch_probability(distance_m: float, noise_m: float) -> float:
    """The logistic of the module docstring, step 2."""
    radius, width = RADIUS_SIGMAS * noise_m, WIDTH_SIGMAS * noise_m
    z = (distance_m**2 - radius**2) / (2.0 * width**2)
    return 0.0 if z > 700.0 else 1.0 / (1.0 + math.exp(z))


class TouchKeeper:
    """The rule for one master hand: per finger, its observed tip vector's filter."""

    def __init__(self, fingers: tuple[str, ...], noise_m: float) -> None:
        self.noise_m = noise_m
        self._vectors = {
            f: ConstantVelocityTracker(3, math.sqrt(2.0) * noise_m, VECTOR_ACCEL_M_S2)
            for f in fingers
        }

    def reset(self) -> None:
        for tracker in self._vectors.values():
            tracker.reset()

    def apply(
        self,
        q: np.ndarray,
        observed_tips_m: dict[str, np.ndarray],
        chains: dict[str, tuple[FingerChain, slice, np.ndarray]],
        lower: np.ndarray,
        upper: np.ndarray,
        dt_s: float,
    ) -> dict[str, float]:
        """Move ``q`` (in place) so that touching tips touch; returns the touch probability
        per finger. ``observed_tips_m``: per role (the thumb's included), its tip keypoint in
        the hand frame; ``chains``: per role, its chain, its columns of q and its joint
        covariance from the filter."""
        thumb = observed_tips_m["thumb"]
        touch = {}
        for finger, tracker in self._vectors.items():
            seen = tracker.observe(thumb - observed_tips_m[finger], dt_s)
            p = touch_probability(float(np.linalg.norm(seen)), self.noise_m)
            touch[finger] = p
            if p >= NEGLIGIBLE:
                _close(q, chains["thumb"], chains[finger], 1.0 - p, lower, upper)
        return touch


def _close(q, thumb, finger, keep, lower, upper) -> None:
    """Shrink the fitted thumb-finger tip vector to ``keep`` times itself (step 3)."""
    target = None
    for _ in range(ROUNDS):
        tips, parts = [], []
        for (chain, cols, cov), sign in ((thumb, 1.0), (finger, -1.0)):
            _rot, tip, jac = chain.tip_pose_jacobian(q[cols])
            tips.append(tip)
            parts.append([cov, jac[:3], cols, sign])
        d = tips[0] - tips[1]
        if target is None:
            target = keep * d
        miss = target - d
        if miss @ miss < CLOSE_ENOUGH_M**2:
            return
        lam = _multiplier(parts, miss)
        held = False
        for part in parts:  # a joint at a limit that the move pushes outward is held
            cov, jac, cols, sign = part
            step = sign * (cov @ jac.T @ lam)
            x = q[cols]
            out = ((x <= lower[cols]) & (step < 0.0)) | ((x >= upper[cols]) & (step > 0.0))
            if out.any():
                part[0] = cov * np.outer(~out, ~out)
                held = True
        if held:
            lam = _multiplier(parts, miss)
        for cov, jac, cols, sign in parts:
            q[cols] = np.clip(q[cols] + sign * (cov @ jac.T @ lam), lower[cols], upper[cols])


def _multiplier(parts, miss: np.ndarray) -> np.ndarray:
    """The tip-space multiplier of the least change (covariance metric) that moves the tip
    vector by ``miss``."""
    s = sum(jac @ cov @ jac.T for cov, jac, _c, _s in parts)
    return np.linalg.pinv(s, rcond=1e-12) @ miss

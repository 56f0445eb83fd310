"""Optional smoothing of noisy keypoints: a constant-velocity Kalman filter in joint space per
finger, with the keypoint fit as its measurement update.

Why in joint space, and why this filter: a tracker's keypoints jitter by millimetres from
frame to frame (2 mm per coordinate is usual for a camera), while a finger moves its joints by
about 0.02 rad per frame at 60 Hz. Fitted frame by frame, that noise becomes about 0.05-0.1 rad
of joint noise per frame (more where a joint barely moves its keypoints, as the paradigmatic
thumb's first joint near rest), and the slave copies it. Filtering the keypoints in Cartesian
space would bend the fingertips' curved paths; a filter on the fitted joints would inherit the
fit's jumps between nearly equal answers. Here the fit itself is the filter's measurement
update: each frame minimises

    |W (p(q) - z)|^2 + sigma_m^2 (q - q_pred)^T P_pred^-1 (q - q_pred)

(the keypoint residual as in the plain fit, then the prediction's pull, both in m^2), a
maximum a posteriori answer within the limits, and the state's covariance is updated from the
fit's Jacobian there (an iterated extended Kalman filter). A joint the keypoints barely see is
carried by its prediction; one they see well follows them. A constant-velocity model follows
a steady motion without lag, so a pinch reached at speed is fitted where it is reached.

The model's numbers: ``sigma_m`` is the keypoint noise (m, per coordinate; the user's to say,
:class:`Smoothing`), the process noise a white joint acceleration of spectral density
``accel^2`` (:data:`ACCEL_RAD_S2`), and the time step the input's (stamps, or the stated rate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from hhm_cli.errors import InputDataError

ACCEL_RAD_S2 = 10.0
"""The joints' unpredicted acceleration (rad/s^2; the process noise). Chosen on generated pinch
motions at 60 Hz (``pinch_motion`` seeds 9001-9020, slow and fast, noise seeds 1-2, 2 mm
noise) as the best worse-of (median gap / 3 mm, median step ratio / 5); judged on the
authors' motion and on seeds 9101-9120 (``scripts/smoothing_table.py``, docs/keypoints.md)."""
RATE_HZ = 30.0
"""The frame rate of input that carries no stamps (a webcam's); files say theirs with
``--rate``."""
START_SPREAD_RAD = 1.0
"""The first frame's prior on each joint (rad): broad, so the first fit is the keypoints'."""
START_SPEED_RAD_S = 0.5
"""The first frame's spread of joint speed (rad/s)."""
NOISE_RANGE_M = (1e-5, 0.05)
RATE_RANGE_HZ = (1.0, 2000.0)
ACCEL_RANGE = (1e-3, 1e5)


@dataclass(frozen=True)
class Smoothing:
    """What the filter assumes: the keypoints' noise, the joints' unpredicted acceleration and
    the frame rate of unstamped input. Validated when made."""

    keypoint_noise_m: float
    """Standard deviation of each keypoint coordinate (m)."""
    accel_rad_s2: float = ACCEL_RAD_S2
    rate_hz: float = RATE_HZ
    touch: bool = True
    """Keep a touch a touch (:mod:`hhm_cli.fitting.touch`)."""

    def __post_init__(self) -> None:
        for name, value, (lo, hi), unit in (
            ("--smooth", self.keypoint_noise_m * 1e3, (v * 1e3 for v in NOISE_RANGE_M), "mm"),
            ("--smooth-accel", self.accel_rad_s2, ACCEL_RANGE, "rad/s^2"),
            ("--rate", self.rate_hz, RATE_RANGE_HZ, "Hz"),
        ):
            if not (math.isfinite(value) and lo <= value <= hi):
                raise InputDataError(f"{name} {value:g} {unit}: expected {lo:g} to {hi:g} {unit}")


class ConstantVelocityTracker:
    """``n`` values and their speeds, and their covariance: one finger's joints (rad; the
    measurement is the fit, of noise ``noise`` m per keypoint coordinate) or a 3-D vector (m;
    measured directly, of noise ``noise`` m). ``accel`` is the values' unpredicted
    acceleration (rad/s^2 or m/s^2)."""

    def __init__(self, n: int, noise: float, accel: float) -> None:
        self.n = n
        self.accel = accel
        self._r = noise**2
        self._state: np.ndarray | None = None
        self._cov = np.zeros((2 * n, 2 * n))
        self._pred = np.zeros(2 * n)
        self._pred_cov = np.zeros((2 * n, 2 * n))
        self._pxx_inv = np.zeros((n, n))

    @property
    def started(self) -> bool:
        return self._state is not None

    def reset(self) -> None:
        self._state = None

    def predict(self, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The joints predicted ``dt_s`` after the last update, and the prediction's weight in
        the fit's cost (``sigma_m^2 P_pred^-1``, m^2/rad^2)."""
        _predict(
            self._state,
            self._cov,
            dt_s,
            self.accel**2,
            self._pred,
            self._pred_cov,
            self._pxx_inv,
        )
        return self._pred[: self.n].copy(), self._r * self._pxx_inv

    @property
    def covariance(self) -> np.ndarray:
        """(n, n) the values' covariance after the last update (a view)."""
        return self._cov[: self.n, : self.n]

    def observe(self, z: np.ndarray, dt_s: float) -> np.ndarray:
        """A direct, noisy measurement of the values (a vector tracked as it is seen): the
        filtered values after it."""
        if not self.started:
            self.start(z, np.eye(self.n))
            return z.copy()
        x = np.empty(self.n)
        _observe(
            self._state,
            self._cov,
            np.ascontiguousarray(z, dtype=float),
            dt_s,
            self.accel**2,
            self._r,
            self._pred,
            self._pred_cov,
            self._pxx_inv,
            x,
        )
        return x

    def start(self, q: np.ndarray, normal: np.ndarray) -> None:
        """The first frame: the fitted joints at rest, their spread from the fit's Jacobian."""
        n = self.n
        info = normal / self._r + np.eye(n) / START_SPREAD_RAD**2
        self._state = np.concatenate([q, np.zeros(n)])
        self._cov = np.zeros((2 * n, 2 * n))
        self._cov[:n, :n] = np.linalg.inv(info)
        self._cov[n:, n:] = START_SPEED_RAD_S**2 * np.eye(n)

    def update(self, q: np.ndarray, normal: np.ndarray) -> None:
        """After the fit: the joints are the fit's answer ``q``; the speeds and the covariance
        follow by conditioning the prediction on the measurement's information ``normal /
        sigma_m^2`` (the measurement sees the joints only, so the speeds move with them)."""
        _update(
            self._pred, self._pred_cov, self._pxx_inv, q, normal / self._r, self._state, self._cov
        )


@numba.njit(cache=True, nogil=True)
def _predict(state, cov, dt, a2, pred, pred_cov, pxx_inv):
    """``pred = F state``, ``pred_cov = F cov F^T + Q`` (constant velocity, white acceleration
    of density ``a2``), ``pxx_inv`` the inverse of the joints' block. Compiled: the same in
    NumPy cost 0.25 ms a frame for five fingers, as much as the fit."""
    n = state.shape[0] // 2
    f = np.eye(2 * n)
    for i in range(n):
        f[i, n + i] = dt
    pred[:] = f @ state
    pred_cov[:, :] = f @ cov @ f.T
    for i in range(n):
        pred_cov[i, i] += a2 * dt**4 / 4.0
        pred_cov[i, n + i] += a2 * dt**3 / 2.0
        pred_cov[n + i, i] += a2 * dt**3 / 2.0
        pred_cov[n + i, n + i] += a2 * dt**2
    pxx_inv[:, :] = np.linalg.inv(pred_cov[:n, :n].copy())


@numba.njit(cache=True, nogil=True)
def _update(pred, pred_cov, pxx_inv, q, info, state, cov):
    """Condition the prediction on the measured joints ``q`` of information ``info``: the
    joints' covariance becomes ``(P_xx^-1 + info)^-1``, and the whole state moves with the
    joints through the gain ``P_{., x} P_xx^-1`` (the measurement sees the joints only)."""
    n = q.shape[0]
    pxx_post = np.linalg.inv(pxx_inv + info)
    gain = pred_cov[:, :n].copy() @ pxx_inv
    state[:] = pred + gain @ (q - pred[:n])
    state[:n] = q
    new = pred_cov + gain @ (pxx_post - pred_cov[:n, :n]) @ gain.T
    cov[:, :] = 0.5 * (new + new.T)


@numba.njit(cache=True, nogil=True)
def _observe(state, cov, z, dt, a2, r, pred, pred_cov, pxx_inv, x):
    """Predict, take the MAP of ``|x - z|^2 + r (x - x_pred)^T P_xx^-1 (x - x_pred)`` (a
    direct measurement of noise ``r``), update: one compiled step for a tracked vector."""
    n = z.shape[0]
    _predict(state, cov, dt, a2, pred, pred_cov, pxx_inv)
    weight = r * pxx_inv
    x[:] = np.linalg.solve(np.eye(n) + weight, z + weight @ pred[:n])
    _update(pred, pred_cov, pxx_inv, x, np.eye(n) / r, state, cov)


def smoothing_from(
    noise_mm: float,
    accel_rad_s2: float | None = None,
    rate_hz: float | None = None,
    touch: bool = True,
) -> Smoothing | None:
    """The command line's ``--smooth MM [--smooth-accel A] [--rate HZ] [--no-touch]``: None at
    0 (each frame fitted on its own, the default)."""
    if noise_mm == 0.0 and accel_rad_s2 is None and rate_hz is None and touch:
        return None
    if noise_mm == 0.0:
        raise InputDataError(
            "--smooth-accel, --rate and --no-touch need --smooth MM (the keypoint noise)"
        )
    return Smoothing(
        noise_mm * 1e-3,
        ACCEL_RAD_S2 if accel_rad_s2 is None else accel_rad_s2,
        RATE_HZ if rate_hz is None else rate_hz,
        touch,
    )

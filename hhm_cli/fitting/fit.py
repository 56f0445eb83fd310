"""Master joints from one frame of keypoints (issue 13, item 1).

Convention (the master hand frame of docs/hands.md): the tracker's wrist is the hand frame's
origin, and each finger's first keypoint (MediaPipe's MCP, the thumb's CMC; OpenXR's proximal
joint, the thumb's metacarpal) is the origin of the finger's first joint. The remaining
keypoints of a finger are the origins of its next distinct joints, then its tip: on the
paradigmatic hand PIP, DIP and tip (the abduction and flexion axes of the MCP share an
origin).

1. **Palm.** The rigid transform that best maps the wrist and the finger bases onto the
   model's (Kabsch, least squares): any rigid motion of the input gives the same joints.
2. **Fingers.** Per finger, a bounded least-squares fit of its joints to its keypoints after
   the palm transform (:func:`hhm_cli.fitting.solver.fit_points`, compiled, within the master
   limits), started from the previous frame's answer in a stream. The fit's residual per
   finger is reported.
3. **Smoothing** (optional, :class:`~hhm_cli.fitting.tracking.Smoothing`): for noisy trackers,
   each finger's fit is the measurement update of a joint-space Kalman filter
   (:mod:`hhm_cli.fitting.tracking` says why there).

The operator's own segment lengths come from :mod:`hhm_cli.fitting.calibrate`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hhm_cli.errors import InputDataError
from hhm_cli.fitting.layouts import Layout
from hhm_cli.fitting.solver import fit_points
from hhm_cli.fitting.touch import TouchKeeper
from hhm_cli.fitting.tracking import ConstantVelocityTracker, Smoothing
from hhm_cli.model.ik import chain_arrays
from hhm_cli.model.kinematics import FingerChain, HandKinematics

COINCIDENT_M = 1e-9
"""Joint origins closer than this are one keypoint (an MCP's abduction and flexion)."""
FLAT_PALM = 1e-3
"""The palm points' second singular value below this fraction of the first: collinear."""
SCALE_RANGE = (0.2, 5.0)
"""Operator palm size / model palm size outside this: wrong units, not a hand."""
TIP_WEIGHT = 2.0
"""Weight of the tip against the other keypoints: a touch of two tips stays a touch."""
MAX_ITERATIONS = 100
TOLERANCE_RAD = 1e-12
"""A finger's fit stops when its largest joint step is below this."""


@dataclass(frozen=True)
class FitResult:
    """One fitted frame."""

    q: np.ndarray
    """(n,) master joints, within the master limits, in the master joint order."""
    residual_m: dict[str, float]
    """Per finger, the RMS distance of its keypoints to the fitted model's."""
    transform_hand_in_input: np.ndarray
    """(4, 4) the palm transform: input coordinates = R @ hand + t."""
    excursions: tuple[str, ...] = ()
    """Master joints the keypoints push past a limit: the fit holds them at it (the frame's
    excursions, counted as joint input beyond the limits is)."""
    touch: dict[str, float] = field(default_factory=dict)
    """With smoothing, per finger, the probability that its tip touches the thumb's, by which
    their fitted tips were drawn together (:mod:`hhm_cli.fitting.touch`); empty without."""


def _distinct(origins: np.ndarray) -> np.ndarray:
    """Indices of the first origin and of each that differs from the last kept one."""
    keep = [0]
    for i in range(1, len(origins)):
        if np.linalg.norm(origins[i] - origins[keep[-1]]) > COINCIDENT_M:
            keep.append(i)
    return np.array(keep, dtype=np.int64)


def point_joints(chain: FingerChain, q: np.ndarray) -> np.ndarray:
    """The model joints whose origins are the finger's keypoints before the tip (at ``q``;
    the origins of a chain's joints coincide or not whatever the angles)."""
    return _distinct(chain.joint_positions(q)[:-1])


def model_points(chain: FingerChain, q: np.ndarray) -> np.ndarray:
    """(k, 3) the finger's distinct joint origins, then its tip (hand frame, m)."""
    pts = chain.joint_positions(q)
    return np.vstack([pts[_distinct(pts[:-1])], pts[-1:]])


def _kabsch(model: np.ndarray, observed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t minimising sum |R model_i + t - observed_i|^2 (a proper rotation)."""
    mc, oc = model.mean(axis=0), observed.mean(axis=0)
    h = (model - mc).T @ (observed - oc)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return rot, oc - rot @ mc


class KeypointFitter:
    """Fits the master hand's joints to frames of one layout; keeps the last answer as the
    next frame's start (:meth:`reset` forgets it)."""

    def __init__(
        self,
        master: HandKinematics,
        layout: Layout,
        unit_m: float = 1.0,
        smoothing: Smoothing | None = None,
    ) -> None:
        self.master = master
        self.layout = layout
        self.unit_m = unit_m
        index = {name: i for i, name in enumerate(layout.names)}
        self._wrist = index[layout.wrist]
        self._fingers = []
        home = np.clip(np.zeros(len(master.lower_rad)), master.lower_rad, master.upper_rad)
        palm_model = [np.zeros(3)]
        self._palm_rows = [self._wrist]
        for finger in master.hand.fingers:
            role, tracked = finger.role, finger.tracker_finger
            chain = master.finger(role)
            cols = master.slices[role]
            n_points = len(model_points(chain, home[cols]))
            names = layout.fingers[tracked][-n_points:]
            if len(names) < n_points:
                raise InputDataError(
                    f"layout {layout.name}: finger '{tracked}' has {len(names)} keypoints, the "
                    f"master's '{role}' needs {n_points}"
                )
            rows = np.array([index[n] for n in names])
            weights = np.ones(len(rows))
            weights[-1] = TIP_WEIGHT
            joints = point_joints(chain, home[cols])
            self._fingers.append((role, chain_arrays(chain), joints, cols, rows, weights))
            palm_model.append(model_points(chain, home[cols])[0])
            self._palm_rows.append(rows[0])
        self._palm_model = np.array(palm_model)
        sizes = [master.lower_rad[cols].size for _r, _a, _j, cols, _x, _w in self._fingers]
        self._scratch = [(np.zeros((n, n)), np.empty((n, n))) for n in sizes]
        """Per finger: the zero prior of a plain fit, and the fit's J^T J out."""
        self._palm_size = np.linalg.norm(self._palm_model - self._palm_model.mean(axis=0))
        self._previous: np.ndarray | None = None
        self.smoothing = smoothing
        self._trackers = (
            [
                ConstantVelocityTracker(n, smoothing.keypoint_noise_m, smoothing.accel_rad_s2)
                for n in sizes
            ]
            if smoothing is not None
            else []
        )
        roles = [role for role, *_ in self._fingers]
        self._touch = (
            TouchKeeper(tuple(r for r in roles if r != "thumb"), smoothing.keypoint_noise_m)
            if smoothing is not None and smoothing.touch and "thumb" in roles and len(roles) > 1
            else None
        )
        self._last_time_s: float | None = None
        self._held = np.zeros(len(master.lower_rad), dtype=np.int64)

    def reset(self) -> None:
        """Forget the stream: the next frame is fitted as a first one."""
        self._previous = None
        self._last_time_s = None
        for tracker in self._trackers:
            tracker.reset()
        if self._touch is not None:
            self._touch.reset()

    def warm_up(self) -> None:
        """Compile (or load) every step a stream takes, then forget: a live service calls this
        before its first frame. With smoothing the filter's prediction and update first run
        on the second frame; a service that compiled them there stalled for seconds and
        dropped the frames queued meanwhile as stale (a fresh clone's first serve test)."""
        master = self.master
        home = np.clip(np.zeros(len(master.lower_rad)), master.lower_rad, master.upper_rad)
        for frame in range(3):
            self.fit(self.keypoints_of(home), frame, time_s=frame * 0.01)
        self.reset()

    def _step_s(self, time_s: float | None) -> float:
        """The time since the last frame: from the stamps where they increase, else one
        period at the stated rate (a stream without stamps, or a stamp that went back)."""
        period = 1.0 / self.smoothing.rate_hz
        last, self._last_time_s = self._last_time_s, time_s
        if time_s is None or last is None or not time_s > last:
            return period
        return time_s - last

    @property
    def roles(self) -> tuple[str, ...]:
        """The master fingers fitted, in the hand's order (the residuals' keys)."""
        return tuple(role for role, *_ in self._fingers)

    @property
    def finger_rows(self) -> dict[str, np.ndarray]:
        """Per finger role, the layout rows of its keypoints, base to tip."""
        return {role: rows for role, _a, _j, _c, rows, _w in self._fingers}

    @property
    def palm_rows(self) -> list[int]:
        """The wrist's row, then each finger's first keypoint's (the palm points)."""
        return list(self._palm_rows)

    @property
    def palm_model_m(self) -> np.ndarray:
        """The palm points of the model at home, hand frame (wrist at the origin)."""
        return self._palm_model.copy()

    def keypoints_of(self, q: np.ndarray) -> np.ndarray:
        """(P, 3) the keypoints this fit reads, of the master at ``q``, in the hand frame and
        the fitter's unit: the wrist at the hand origin, each finger's distinct joint origins
        and tip on its layout names. Keypoints the fit does not read (OpenXR's palm and
        metacarpals) are at the wrist. The fit of these gives ``q`` back (within limits)."""
        q = np.asarray(q, dtype=float)
        pts = np.zeros((len(self.layout.names), 3))
        for role, _arrays, _joints, cols, rows, _weights in self._fingers:
            pts[rows] = model_points(self.master.finger(role), q[cols])
        return pts / self.unit_m

    def fit(self, keypoints: np.ndarray, frame: int = 0, time_s: float | None = None) -> FitResult:
        """Fit one frame: ``keypoints`` (P, 3) in the layout's name order, in its unit.
        ``time_s`` (its stamp, s) sets the smoothing's time step; without it, one period at
        the smoothing's rate."""
        pts = np.asarray(keypoints, dtype=float) * self.unit_m
        bad = ~np.isfinite(pts).all(axis=1)
        if bad.any():
            name = self.layout.names[int(np.flatnonzero(bad)[0])]
            raise InputDataError(f"frame {frame}: keypoint '{name}' is missing or not finite")
        palm = pts[self._palm_rows]
        spread = np.linalg.svd(palm - palm.mean(axis=0), compute_uv=False)
        if spread[1] < FLAT_PALM * spread[0]:
            raise InputDataError(
                f"frame {frame}: the wrist and finger bases are nearly collinear (a degenerate "
                f"palm: keypoint '{self.layout.wrist}' and the finger bases)"
            )
        scale = np.linalg.norm(palm - palm.mean(axis=0)) / self._palm_size
        if not SCALE_RANGE[0] <= scale <= SCALE_RANGE[1]:
            raise InputDataError(
                f"frame {frame}: the hand is {scale:.3g} times the master's size (keypoint "
                f"'{self.layout.wrist}' to the finger bases): wrong units? (valid: m, mm)"
            )
        rot, t = _kabsch(self._palm_model, palm)
        in_hand = (pts - t) @ rot  # rot.T @ (p - t), row-wise
        master = self.master
        q = (
            self._previous.copy()
            if self._previous is not None
            else 0.5 * (master.lower_rad + master.upper_rad)
        )
        residual = {}
        held = self._held
        smooth = bool(self._trackers)
        dt = self._step_s(time_s) if smooth else 0.0
        for i, (role, arrays, joints, cols, rows, weights) in enumerate(self._fingers):
            x = q[cols]  # a view: the solver moves these joints of q in place
            info, normal = self._scratch[i]
            prior = x
            tracker = self._trackers[i] if smooth else None
            if tracker is not None and tracker.started:
                prior, info = tracker.predict(dt)
                x[:] = prior  # start from the prediction (the solver clips it into the limits)
            h = held[cols]
            r = float(
                fit_points(
                    arrays,
                    joints,
                    in_hand[rows],
                    weights,
                    x,
                    MAX_ITERATIONS,
                    TOLERANCE_RAD,
                    h,
                    prior,
                    info,
                    normal,
                )
            )
            if tracker is not None:
                (tracker.update if tracker.started else tracker.start)(x, normal)
            residual[role] = r
        self._previous = q.copy()
        touch = {}
        if self._touch is not None:
            q, touch = self._touched(q, in_hand, dt)
        transform = np.eye(4)
        transform[:3, :3], transform[:3, 3] = rot, t
        names = master.joint_names
        excursions = tuple(names[j] for j in np.flatnonzero(held))
        return FitResult(
            q=q,
            residual_m=residual,
            transform_hand_in_input=transform,
            excursions=excursions,
            touch=touch,
        )

    def _touched(
        self, q: np.ndarray, in_hand: np.ndarray, dt: float
    ) -> tuple[np.ndarray, dict[str, float]]:
        """The output with touching tips drawn together; the filters keep their own answer."""
        out = q.copy()
        observed, chains = {}, {}
        for (role, _a, _j, cols, rows, _w), tracker in zip(self._fingers, self._trackers):
            observed[role] = in_hand[rows[-1]]
            chains[role] = (self.master.finger(role), cols, tracker.covariance)
        lower, upper = self.master.lower_rad, self.master.upper_rad
        return out, self._touch.apply(out, observed, chains, lower, upper, dt)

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

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from hhm_cli.errors import InputDataError
from hhm_cli.fitting.contact import ContactRegion, ContactRule
from hhm_cli.fitting.layouts import Layout
from hhm_cli.fitting.side import SideCheck, chirality_score, palm_axes
from hhm_cli.fitting.solver import finger_tip, fit_points
from hhm_cli.fitting.touch import TouchKeeper
from hhm_cli.fitting.tracking import ConstantVelocityTracker, Smoothing
from hhm_cli.model.hand_file import LIMIT_TOL_RAD
from hhm_cli.model.ik import chain_arrays
from hhm_cli.model.kinematics import FingerChain, HandKinematics

COINCIDENT_M = 1e-9
"""Joint origins closer than this are one keypoint (an MCP's abduction and flexion)."""
FLAT_PALM = 1e-3
"""The palm points' second singular value below this fraction of the first: collinear."""
FARTHEST = 10.0
"""A keypoint farther from the wrist than this many palm sizes is not of the hand (a finger
tip is about 3 palm sizes out)."""
SCALE_RANGE = (0.2, 5.0)
"""Operator palm size / model palm size outside this: wrong units, not a hand."""
TIP_WEIGHT = 2.0
"""Weight of the tip against the other keypoints: a touch of two tips stays a touch."""
MASTER_SIDE = "right"
"""Every master model hhm fits is a right hand (docs/hands.md: z along the fingers, +y toward
the thumb, +x the palm normal, a right-handed frame)."""
MIRROR = np.array([-1.0, 1.0, 1.0])
"""A left hand's keypoints mirrored onto a right hand's (any reflection: the palm's rigid fit
takes up the rest)."""
MEET_ROUNDS = 4
"""Refits of the close fingers at most, per frame (:meth:`KeypointFitter._meet`)."""
MEET_TOLERANCE_M = 1e-4
"""The close fingers' tip vectors are left once within this of the one asked for."""
MEET_TIP_WEIGHT = 30.0
"""Near a contact the tip comes first: the mapping starts from the master's tips (eqs. 22-23)."""
MEET_JOINT_PULL_M2 = 1e-2
"""m^2/rad^2: what a meeting refit's joint change from the last frame's output costs, against
its weighted tip residual: the least change between frames that meets the tips (without it
the redundant joints are free, and a distal joint swung across its whole range between
frames: 438 frames of the glove recording stepped over 0.5 rad, 119 with it). Chosen on the
glove and Leap pinch-57fps recordings among 0, 1e-5, 1e-4, 1e-3 and 1e-2 (docs/keypoints.md)."""
MAX_ITERATIONS = 100
TOLERANCE_RAD = 1e-12
"""A finger's fit stops when its largest joint step is below this."""


PROPORTIONS = ("model", "observed")
LIMITS = ("person", "model")
SIDES = ("right", "left")


@dataclass(frozen=True)
class FitOptions:
    """How a person's keypoints become master joints. The defaults are for a tracked person,
    whose hand is not the master model; :meth:`exact` fits keypoints as they are (the
    master's own FK, a calibrated operator)."""

    proportions: str = "model"
    """``model``: each finger's bones are laid along the person's bone directions with the
    model's lengths, from the model's finger base, and the model is fitted to those points:
    the hand's shape, whatever its size and proportions (a person's segments differ from the
    model's by 20-40 %, and a fit of their positions pushed every frame of the shared
    recordings to a limit). ``observed``: the keypoints' positions (exact where the keypoints
    come from the model itself)."""
    contact: ContactRule | None = field(default_factory=ContactRule)
    """Near a thumb-finger contact the master's tip vector is the person's
    (:mod:`hhm_cli.fitting.contact`); None: as fitted."""
    side: str = "right"
    """The hand the keypoints are of. A side other than the master's is mirrored onto it."""
    into_regions: bool = False
    """Near a contact, move it into the pair's master hull H, where the mapping's k reaches
    it (:class:`~hhm_cli.fitting.contact.ContactRegion`; only where the fitter was given the
    pair's regions). Not the default: on the judged recordings it closed more of the
    person's contacts on the slaves, but it bends the fit of exact keypoints (the master's
    own motion) by up to 0.15 rad during approaches, and the slave stepped over 0.5 rad in
    7-26 % more frames on five of six recording-pair runs (docs/keypoints.md)."""
    limits: str = "person"
    """``person``: a finger's ``person_limits`` where its hand file has them (a real hand's
    range of motion; the master's are a model's: the paradigmatic thumb cannot oppose the
    ring or little tip within them), joints beyond the model's counted as excursions;
    ``model``: the model's limits."""

    def __post_init__(self) -> None:
        if self.limits not in LIMITS:
            raise InputDataError(f"unknown limits '{self.limits}' (valid: {', '.join(LIMITS)})")
        if self.proportions not in PROPORTIONS:
            raise InputDataError(
                f"unknown proportions '{self.proportions}' (valid: {', '.join(PROPORTIONS)})"
            )
        if self.side not in SIDES:
            raise InputDataError(f"unknown hand side '{self.side}' (valid: {', '.join(SIDES)})")

    @classmethod
    def exact(cls) -> FitOptions:
        """The keypoints' positions, no contact rule: the plain least-squares fit."""
        return cls(proportions="observed", contact=None, limits="model")


FITS = ("person", "exact", "contact")


def fit_options_from(fit: str = "person", hand: str = "right") -> FitOptions:
    """The command line's ``--fit`` and ``--hand``: ``person`` (the defaults, for a tracked
    person), ``contact`` (the same, with contacts moved into the pair's master hulls:
    :attr:`FitOptions.into_regions`) or ``exact`` (:meth:`FitOptions.exact`), of the hand
    given."""
    if fit not in FITS:
        raise InputDataError(f"unknown fit '{fit}' (valid: {', '.join(FITS)})")
    base = FitOptions() if fit in ("person", "contact") else FitOptions.exact()
    return replace(base, side=hand, into_regions=fit == "contact")


@dataclass(frozen=True)
class FitResult:
    """One fitted frame."""

    q: np.ndarray
    """(n,) master joints in the master joint order, within the fit's limits (a person's
    ranges with ``FitOptions.limits == "person"``, else the model's)."""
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
        options: FitOptions = FitOptions(),
        contact_regions: Mapping[str, ContactRegion] | None = None,
    ) -> None:
        """``contact_regions``: per master finger, where its tip and the thumb's can touch
        (the pair's master hulls: ``HybridMapper.master_contact_regions``); near a contact
        the fit moves the contact into it (:class:`ContactRegion`); used, and needed, with
        ``options.into_regions`` only."""
        if options.into_regions and not contact_regions:
            raise InputDataError(
                "fit 'contact' moves a contact into its pair's master hull, and this fit has "
                "no pair (hhm fit): use hhm map --input keypoints --fit contact or hhm serve "
                "(valid without a pair: person, exact)"
            )
        self.master = master
        self._regions = dict(contact_regions) if options.into_regions else {}
        self.layout = layout
        self.unit_m = unit_m
        self.options = options
        self._mirror = options.side != MASTER_SIDE
        index = {name: i for i, name in enumerate(layout.names)}
        self._wrist = index[layout.wrist]
        self._fingers = []
        home = np.clip(np.zeros(len(master.lower_rad)), master.lower_rad, master.upper_rad)
        palm_model = [np.zeros(3)]
        self._palm_rows = [self._wrist]
        self._bones: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        """Per finger, the model's base point and its segment lengths (m), base to tip."""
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
            arrays = chain_arrays(chain)
            if options.limits == "person" and finger.person_limits_rad is not None:
                person = np.array(finger.person_limits_rad)
                arrays = (*arrays[:4], person[:, 0].copy(), person[:, 1].copy(), arrays[6])
            self._fingers.append((role, arrays, joints, cols, rows, weights))
            points = model_points(chain, home[cols])
            self._bones[role] = (points[0], np.linalg.norm(np.diff(points, axis=0), axis=1))
            palm_model.append(points[0])
            self._palm_rows.append(rows[0])
        self._palm_model = np.array(palm_model)
        groups: dict[int, list] = {}
        for role, _a, _j, _c, rows, _w in self._fingers:
            groups.setdefault(len(rows), []).append((role, rows, *self._bones[role]))
        self._bone_groups = [
            (
                tuple(g[0] for g in group),
                np.array([g[1] for g in group]),
                np.array([g[2] for g in group]),
                np.array([g[3] for g in group]),
            )
            for group in groups.values()
        ]
        """Fingers by their number of points: roles, (F, k) rows, (F, 3) model bases and
        (F, k - 1) model segment lengths."""
        self._palm_axes_model = palm_axes(self._palm_model)
        self._finger_tip_rows = [f[4][-1] for f in self._fingers if f[0] != "thumb"]
        self._by_role = {f[0]: f for f in self._fingers}
        self._used_rows = np.concatenate([[self._wrist], *(f[4] for f in self._fingers)])
        """The layout rows the fit reads: the wrist and every fitted finger's keypoints."""
        self._side = SideCheck(options.side)
        self._meet_prior = {
            f[1][4].size: MEET_JOINT_PULL_M2 * np.eye(f[1][4].size) for f in self._fingers
        }
        """Per finger size, the pull of a meeting refit toward the plain fit's joints."""
        sizes = [master.lower_rad[cols].size for _r, _a, _j, cols, _x, _w in self._fingers]
        self._scratch = [(np.zeros((n, n)), np.empty((n, n))) for n in sizes]
        """Per finger: the zero prior of a plain fit, and the fit's J^T J out."""
        self._palm_size = np.linalg.norm(self._palm_model - self._palm_model.mean(axis=0))
        self._previous: np.ndarray | None = None
        self._met: np.ndarray | None = None
        """The last frame's output with the contact rule (the refits' anchor)."""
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
        self._met = None
        self._side.reset()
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
        if self._mirror:
            pts = pts * MIRROR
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
        reach = np.abs(pts[self._used_rows] - pts[self._wrist]).max(
            axis=1
        )  # no overflow, unlike a norm
        far = reach > FARTHEST * self._palm_size * scale
        if far.any():
            k = int(np.flatnonzero(far)[0])
            name = self.layout.names[self._used_rows[k]]
            raise InputDataError(
                f"frame {frame}: keypoint '{name}' is {reach[k]:.3g} m from the wrist along an "
                f"axis, more than {FARTHEST:g} times the palm's size: not a hand"
            )
        axes = palm_axes(palm)
        if axes is not None:
            tips = pts[self._finger_tip_rows]
            self._side.check(chirality_score(axes[:, 0], palm[2:], tips), frame)
        rot, t = self._palm_transform(palm, axes)
        in_hand = (pts - t) @ rot  # rot.T @ (p - t), row-wise
        targets = self._targets(in_hand)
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
        for i, (role, arrays, joints, cols, _rows, weights) in enumerate(self._fingers):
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
                    targets[role],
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
        if self.options.contact is not None:
            self._meet(q, targets, in_hand)
            self._met = q.copy()
        touch = {}
        if self._touch is not None:
            q, touch = self._touched(q, in_hand, dt)
        transform = np.eye(4)
        transform[:3, :3], transform[:3, 3] = rot, t
        names = master.joint_names
        beyond = (q < master.lower_rad - LIMIT_TOL_RAD) | (q > master.upper_rad + LIMIT_TOL_RAD)
        excursions = tuple(names[j] for j in np.flatnonzero((held != 0) | beyond))
        return FitResult(
            q=q,
            residual_m=residual,
            transform_hand_in_input=transform,
            excursions=excursions,
            touch=touch,
        )

    def _palm_transform(
        self, palm: np.ndarray, axes: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """R, t with input = R @ hand + t. With the model's proportions, the palm's own frame
        (:func:`palm_axes`: the wrist, the direction to the finger bases, the palm normal)
        onto the model's: a person's finger bases and thumb sit elsewhere on the palm than
        the model's, and a least-squares fit of those points tilted the palm by as much as
        the difference, so that fingers held straight were fitted spread to a limit and
        flipped between both. With the observed proportions, the least-squares fit (Kabsch):
        exact for the model's own keypoints either way."""
        if self.options.proportions == "model" and axes is not None:
            rot = axes @ self._palm_axes_model.T
            return rot, palm[0] - rot @ self._palm_model[0]
        return _kabsch(self._palm_model, palm)

    def _targets(self, in_hand: np.ndarray) -> dict[str, np.ndarray]:
        """Per finger, the points its model is fitted to (hand frame, m): the keypoints
        themselves, or (proportions ``model``) the person's bone directions laid from the
        model's finger base with the model's segment lengths. The fingers with as many
        points are laid at once (one group on the shipped masters): this runs every frame,
        and per finger it cost more than the five compiled fits."""
        if self.options.proportions != "model":
            return {f[0]: in_hand[f[4]] for f in self._fingers}
        out = {}
        for roles, rows, base, lengths in self._bone_groups:
            seen = in_hand[rows]  # (F, k, 3)
            bones = seen[:, 1:] - seen[:, :-1]
            norms = np.sqrt((bones * bones).sum(axis=2))
            short = norms <= COINCIDENT_M
            if short.any():
                f, b = np.argwhere(short)[0]
                name = self.layout.names[int(rows[f, b + 1])]
                raise InputDataError(f"keypoint '{name}' coincides with the one before it")
            laid = np.empty_like(seen)
            laid[:, 0] = base
            laid[:, 1:] = base[:, None] + np.cumsum(bones * (lengths / norms)[..., None], axis=1)
            out.update(zip(roles, laid))
        return out

    def _meet(self, q: np.ndarray, targets: dict[str, np.ndarray], in_hand: np.ndarray) -> None:
        """Where the person's thumb and finger tips are close, refit those fingers so the
        master's tip vector is the person's (in place; :mod:`hhm_cli.fitting.contact`).

        Each round splits what is still missing between the thumb and the fingers from their
        fitted tips (which the fingers can reach), and refits those fingers to the moved tip
        targets with the tips weighed first; a finger held by a limit leaves its share to
        the next round, where the others take it."""
        by_role = self._by_role
        if "thumb" not in by_role or len(by_role) < 2:
            return
        observed = {role: in_hand[f[4][-1]] for role, f in by_role.items()}
        weights = {
            role: self.options.contact.weight(float(np.linalg.norm(observed["thumb"] - tip)))
            for role, tip in observed.items()
            if role != "thumb"
        }
        close = [role for role, w in weights.items() if w > 0.0]
        if not close:
            return
        tips = {r: self._tip(r, q) for r in ["thumb", *close]}
        wanted = {}
        for r in close:  # the vector asked for, blended from the fitted one (eq. 22's input)
            fitted = tips["thumb"] - tips[r]
            wanted[r] = fitted + weights[r] * ((observed["thumb"] - observed[r]) - fitted)
        # the refits are pulled toward the last frame's output where there is one, so that
        # the output moves as little between frames as the tips allow
        anchor = self._met if self._met is not None else q.copy()
        for _ in range(MEET_ROUNDS):
            miss = {r: wanted[r] - (tips["thumb"] - tips[r]) for r in close}
            thumb_goal = tips["thumb"] + sum(miss.values()) / (1 + len(close))
            shift = self._into_regions(thumb_goal, wanted, weights, close)
            if max(float(np.linalg.norm(m)) for m in miss.values()) < MEET_TOLERANCE_M and (
                shift is None or float(np.linalg.norm(shift)) < MEET_TOLERANCE_M
            ):
                return
            if shift is not None:
                thumb_goal = thumb_goal + shift
            goals = {"thumb": thumb_goal, **{r: thumb_goal - wanted[r] for r in close}}
            for r, goal in goals.items():
                target = targets[r].copy()
                target[-1] = goal
                self._refit(by_role[r], q, target, anchor)
                tips[r] = self._tip(r, q)

    def _into_regions(
        self,
        thumb_goal: np.ndarray,
        wanted: dict[str, np.ndarray],
        weights: dict[str, float],
        close: list[str],
    ) -> np.ndarray | None:
        """The move of every goal that brings the closest pair's contact (the midpoint of
        its thumb and finger goals) into that pair's region, times the square of the pair's
        weight, so that it fades in with the approach with a flat start. The closest pair
        alone: the thumb can touch one region at a time, and an average of several pairs'
        moves closed fewer contacts and stepped more on the development recordings (glove,
        Leap pinch-57fps: docs/keypoints.md), and so did moving both tips in rather than
        their midpoint (k of eq. 11 is the lesser of the two tips')."""
        near = [r for r in close if r in self._regions]
        if not near:  # no region to move into (the default fit: no work per round)
            return None
        r = min(near, key=lambda role: float(np.linalg.norm(wanted[role])))
        return weights[r] ** 2 * self._regions[r].shift_into(thumb_goal - 0.5 * wanted[r])

    def _tip(self, role: str, q: np.ndarray) -> np.ndarray:
        finger = self._by_role[role]
        return finger_tip(finger[1], q[finger[3]])

    def _refit(self, finger: tuple, q: np.ndarray, target: np.ndarray, anchor: np.ndarray) -> None:
        """Fit one finger's joints of ``q`` (in place, from where they are) to ``target`` with
        its tip weighed :data:`MEET_TIP_WEIGHT` times the other points."""
        _role, arrays, joints, cols, _rows, weights = finger
        n = cols.stop - cols.start
        w = np.ones_like(weights)
        w[-1] = MEET_TIP_WEIGHT
        x = q[cols]
        fit_points(
            arrays,
            joints,
            target,
            w,
            x,
            MAX_ITERATIONS,
            TOLERANCE_RAD,
            np.zeros(n, dtype=np.int64),
            anchor[cols],
            self._meet_prior[n],
            np.empty((n, n)),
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

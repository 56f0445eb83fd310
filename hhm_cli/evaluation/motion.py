"""Master test motions. ``tips_to_tips``: the paper's Fig. 6 motion (sec. III); generated
motions (``pinch_motion``, ``random_motion``) for judging the mapping on motions nobody tuned
it on: each is drawn from a seeded generator, so a seed names a motion.

From the rest pose the thumb tip goes to the index, middle, ring and little tips in turn and
back, linearly in joint space between the key poses of ``data/tips_to_tips.yaml`` (from
KINEMATICS.md). N samples are spread uniformly over the eight segments, so N = 801 puts the
contacts on rows 100, 300, 500, 700 and reproduces ``tips_to_tips_master.csv``; N = 8000 is the
set of the paper's Fig. 7.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from hhm_cli.errors import HhmError

if TYPE_CHECKING:  # the generators take a hand; tips-to-tips alone needs no kinematics
    from hhm_cli.model.kinematics import HandKinematics

DATA = Path(__file__).resolve().parents[1] / "data" / "tips_to_tips.yaml"
MASTER_JOINTS: tuple[str, ...] = tuple(
    f"{f}_{i}" for f in ("thumb", "index", "middle", "ring", "little") for i in range(1, 5)
)


@dataclass(frozen=True)
class Motion:
    """A master motion: joint names, (N, n) joints, and per frame the sub-motion's pair."""

    joint_names: tuple[str, ...]
    q: np.ndarray
    pair: tuple[str, ...]
    """Per frame, the finger the thumb moves toward (the sub-motion of Fig. 7)."""
    contact_rows: tuple[int, ...]
    """Rows closest to each contact key pose, in pair order."""
    touching: tuple[tuple[str, ...], ...] = ()
    """Per contact row, the fingers whose tips are on the thumb's there (a tripod: two); empty
    when that is the row's pair alone."""

    def fingers_at(self, n: int) -> tuple[str, ...]:
        """The fingers touching the thumb at contact ``n``."""
        return self.touching[n] if self.touching else (self.pair[self.contact_rows[n]],)


def tips_to_tips(samples: int = 801) -> Motion:
    """The tips-to-tips motion with ``samples`` frames (at least 9)."""
    if samples < 9:
        raise HhmError(f"--samples must be at least 9 (one per key pose), got {samples}")
    doc = yaml.safe_load(DATA.read_text(encoding="utf-8"))
    rest = np.zeros(len(MASTER_JOINTS))
    for name, value in doc["rest"].items():
        rest[MASTER_JOINTS.index(name)] = value
    keys = [rest]
    pairs = []
    for contact in doc["contacts"]:
        pose = rest.copy()
        pose[:] = 0.0
        for name, value in contact["pose"].items():
            pose[MASTER_JOINTS.index(name)] = value
        keys += [pose, rest]
        pairs.append(contact["pair"])
    key = np.array(keys)
    segments = len(key) - 1
    t = np.linspace(0.0, segments, samples)
    seg = np.minimum(t.astype(int), segments - 1)
    u = (t - seg)[:, None]
    q = key[seg] * (1.0 - u) + key[seg + 1] * u
    pair = tuple(pairs[min(s // 2, len(pairs) - 1)] for s in seg)
    contact_rows = tuple(int(np.argmin(np.abs(t - (2 * i + 1)))) for i in range(len(pairs)))
    return Motion(MASTER_JOINTS, q, pair, contact_rows)


# --------------------------------------------------------------------------------------------
# Generated motions (for evaluation on motions nobody tuned on)
# --------------------------------------------------------------------------------------------

CONTACT_TOL_M = 1e-5
"""A generated pinch has the master thumb and finger tips within this (0.01 mm)."""


def rest_pose(hand: HandKinematics) -> np.ndarray:
    """The tips-to-tips rest (thumb_1 = -90 deg for the paradigmatic hand, every other joint 0),
    each joint clamped into its limits; a hand without those joint names rests at q = 0."""
    doc = yaml.safe_load(DATA.read_text(encoding="utf-8"))
    q = np.zeros(len(hand.joint_names))
    for name, value in doc["rest"].items():
        if name in hand.joint_names:
            q[hand.joint_names.index(name)] = value
    return np.clip(q, hand.lower_rad, hand.upper_rad)


def _onto(
    hand: HandKinematics,
    role: str,
    target_m: np.ndarray,
    rng: np.random.Generator,
    starts: int = 8,
    tolerance_m: float = CONTACT_TOL_M,
) -> np.ndarray | None:
    """A configuration of ``role`` within its limits whose tip is on ``target_m`` (bounded
    least squares from random starts), or None if none comes within ``tolerance_m``. With a
    tolerance above contact, the closest of the starts' answers."""
    from scipy.optimize import least_squares

    chain = hand.finger(role)
    lo, hi = chain.lower_rad, chain.upper_rad
    best, best_d = None, np.inf
    for _ in range(starts):
        q0 = rng.uniform(lo, hi)
        res = least_squares(
            lambda q: chain.tip_positions(q[None])[0] - target_m,
            q0,
            bounds=(lo, hi),
            xtol=1e-14,
            ftol=1e-14,
            gtol=1e-14,
        )
        d = float(np.linalg.norm(res.fun))
        if d <= CONTACT_TOL_M:
            return np.clip(res.x, lo, hi)
        if d < best_d:
            best, best_d = np.clip(res.x, lo, hi), d
    return best if best_d <= tolerance_m else None


def _ease(n: int) -> np.ndarray:
    """n samples of a smooth 0 -> 1 profile with zero slope at both ends."""
    return 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n))


PINCH_KINDS: tuple[str, ...] = ("pinch", "tripod", "two")
"""``pinch``: the thumb tip on one finger tip; ``tripod``: between the tips of two
neighbouring fingers (index and middle, say) that are at most :data:`TRIPOD_SPAN_M` apart, at
their midpoint, as three fingertips on a small object; ``two``: the same with any two fingers
(two pinches at once: the thumb is shared by both pairs)."""
TRIPOD_SPAN_M = 0.016
"""The most two finger tips of a tripod are apart: two fingertip radii of the paradigmatic
hand (8 mm), so that the three fingertip spheres touch."""


def pinch_motion(
    hand: HandKinematics,
    rng: np.random.Generator,
    finger: str | None = None,
    frames: int = 401,
    tries: int = 200,
    fingers: tuple[str, ...] | None = None,
    kind: str = "pinch",
) -> Motion:
    """Rest -> a random reachable pinch -> rest, smoothly in joint space (``frames`` rows,
    the contact in the middle row).

    ``fingers`` limits the draw to those roles (default: every finger of the hand). The
    finger's configuration is drawn uniformly within its limits and the thumb's found by
    bounded least squares with its tip on the finger's. For a tripod or two pinches (``kind``,
    :data:`PINCH_KINDS`) the second finger's tip is brought as close to the first's as it can
    (bounded least squares), kept if within :data:`TRIPOD_SPAN_M`, and the thumb's tip put at
    their midpoint. A draw that cannot be reached is drawn again. With ``finger``, the first
    finger is that one.

    Raises:
        HhmError: No reachable pinch in ``tries`` draws, too few frames, an unknown kind or
            finger, or no second finger to pinch with.
    """
    if frames < 3 or frames % 2 == 0:
        raise HhmError(
            f"--frames must be odd and at least 3 (the contact is the middle row), got {frames}"
        )
    if kind not in PINCH_KINDS:
        raise HhmError(f"unknown pinch kind '{kind}' (valid: {', '.join(PINCH_KINDS)})")
    roles = [r for r in hand.hand.roles if r != "thumb" and (fingers is None or r in fingers)]
    if not roles:
        raise HhmError("no finger to pinch with (the pair maps none besides the thumb)")
    if finger is not None and finger not in roles:
        raise HhmError(f"unknown finger '{finger}' (valid: {', '.join(roles)})")
    if kind != "pinch" and len(roles) < 2:
        raise HhmError(f"a {kind} needs two fingers besides the thumb (have: {', '.join(roles)})")
    rest = rest_pose(hand)
    for _ in range(tries):
        role = finger or roles[int(rng.integers(len(roles)))]
        second = _second_finger(roles, role, kind, rng)
        chain = hand.finger(role)
        q_f = rng.uniform(chain.lower_rad, chain.upper_rad)
        tip = chain.tip_positions(q_f[None])[0]
        pose = rest.copy()
        pose[hand.slices[role]] = q_f
        if second is not None:
            q_s = _onto(hand, second, tip, rng, tolerance_m=TRIPOD_SPAN_M)
            if q_s is None:
                continue
            pose[hand.slices[second]] = q_s
            tip = 0.5 * (tip + hand.finger(second).tip_positions(q_s[None])[0])
        q_t = _onto(hand, "thumb", tip, rng)
        if q_t is None:
            continue
        pose[hand.slices["thumb"]] = q_t
        half = frames // 2 + 1
        there = rest + _ease(half)[:, None] * (pose - rest)
        q = np.vstack([there, there[-2::-1]])
        touching = ((role,) if second is None else (role, second),)
        return Motion(hand.joint_names, q, (role,) * frames, (frames // 2,), touching)
    raise HhmError(f"no reachable {kind} found in {tries} draws")


def _second_finger(roles: list[str], role: str, kind: str, rng: np.random.Generator) -> str | None:
    """The other finger of a tripod (a neighbour of ``role`` among ``roles``) or of two
    pinches (any other one); None for a pinch."""
    if kind == "pinch":
        return None
    if kind == "tripod":
        i = roles.index(role)
        return roles[i + 1] if i + 1 < len(roles) else roles[i - 1]
    others = [r for r in roles if r != role]
    return others[int(rng.integers(len(others)))]


def random_motion(
    hand: HandKinematics, rng: np.random.Generator, keys: int = 8, frames_per_key: int = 100
) -> Motion:
    """A smooth random path through the workspace: from rest through ``keys`` configurations
    drawn uniformly within the limits, eased between them (zero joint velocity at each key,
    so the path is C1 and never leaves the limits)."""
    rest = rest_pose(hand)
    points = [rest, *rng.uniform(hand.lower_rad, hand.upper_rad, (keys, len(rest)))]
    ease = _ease(frames_per_key + 1)[1:, None]
    q = [rest[None]]
    for a, b in itertools.pairwise(points):
        q.append(a + ease * (b - a))
    q = np.vstack(q)
    return Motion(hand.joint_names, q, ("none",) * len(q), ())


def concatenate(motions: list[Motion]) -> Motion:
    """One motion of several in a row, their contact rows shifted accordingly."""
    q = np.vstack([m.q for m in motions])
    pair = tuple(p for m in motions for p in m.pair)
    starts = np.cumsum([0] + [len(m.q) for m in motions[:-1]])
    rows = tuple(int(s + r) for s, m in zip(starts, motions) for r in m.contact_rows)
    touching = tuple(m.fingers_at(n) for m in motions for n in range(len(m.contact_rows)))
    return Motion(motions[0].joint_names, q, pair, rows, touching)


def master_kinematics(hand_file: str | Path | None = None) -> HandKinematics:
    """The kinematics of a master hand file, or of the seed pair's master by default (what
    the generators above take)."""
    from hhm_cli.model.hand_file import given_hand_path, load_hand
    from hhm_cli.model.kinematics import build_hand, resolve_hand_joints
    from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, load_pair

    if hand_file is None:
        return build_hand(load_pair(DEFAULT_PAIR_FILE).master)
    return build_hand(resolve_hand_joints(load_hand(given_hand_path(hand_file))))

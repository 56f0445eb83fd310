"""Summaries of hand files for people and scripts (``hhm hand show``, ``hhm hands``).

Kept out of the CLI so that the same facts are available from Python and the CLI only prints.
The kinematics (Pinocchio, numba) load inside the summaries that need them, so that listing
the shipped files (``hhm hands``) does not pay for them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hhm_cli.model.hand_file import file_kind, load_hand, shipped_files


@dataclass(frozen=True)
class JointSummary:
    name: str
    lower_rad: float
    upper_rad: float


@dataclass(frozen=True)
class CouplingSummary:
    """``follower = multiplier * driver + offset_rad`` (after composing chains of mimics)."""

    follower: str
    driver: str
    multiplier: float
    offset_rad: float
    follower_lower_rad: float
    follower_upper_rad: float


@dataclass(frozen=True)
class FingerSummary:
    role: str
    source: str
    joints: tuple[JointSummary, ...]
    """The independent joints (drivers), with their ranges shrunk to keep every follower
    within its own limits."""
    couplings: tuple[CouplingSummary, ...]
    tip_at_home_m: tuple[float, float, float]
    """Tip position in the hand frame at home (q = 0 clamped into the limits)."""
    g_axes_in_hand: tuple[tuple[float, float, float], ...]
    """Rows x, y, z of the finger's {G} axes in the hand frame (sec. II-C)."""
    planes_from: str
    """'hand file' or 'kinematics at home'."""


@dataclass(frozen=True)
class HandSummary:
    name: str
    path: str
    length_unit: str
    fingers: tuple[FingerSummary, ...]

    def as_dict(self) -> dict:
        return asdict(self)


def summarise_hand(path: str | Path) -> HandSummary:
    """Load a hand file and report its fingers, joints, limits, home tips and {G} axes."""
    from hhm_cli.model.kinematics import build_hand, home_frame_axes, resolve_hand_joints

    hand = resolve_hand_joints(load_hand(path))
    kin = build_hand(hand)
    fingers = []
    for spec, chain in zip(hand.fingers, kin.fingers):
        home = np.clip(np.zeros(chain.n_joints), chain.lower_rad, chain.upper_rad)
        tip = chain.tip_positions(home[None])[0]
        axes = home_frame_axes(chain, spec.planes)
        source = getattr(spec.chain, "model_path", None)
        fingers.append(
            FingerSummary(
                role=spec.role,
                source=f"{spec.chain.model_format}: {source.name}" if source else "dh",
                joints=tuple(JointSummary(j.name, j.lower_rad, j.upper_rad) for j in chain.joints),
                couplings=_couplings(chain),
                tip_at_home_m=tuple(float(v) for v in tip),
                g_axes_in_hand=tuple(tuple(float(v) for v in axes[:, i]) for i in range(3)),
                planes_from="hand file" if spec.planes is not None else "kinematics at home",
            )
        )
    return HandSummary(hand.name, str(hand.path), hand.length_unit, tuple(fingers))


def _couplings(chain) -> tuple[CouplingSummary, ...]:
    limits = {j.name: (j.lower_rad, j.upper_rad) for j in chain.couple.joints}
    return tuple(CouplingSummary(f, d, m, o, *limits[f]) for f, d, m, o in chain.couple.followers())


@dataclass(frozen=True)
class ShippedFile:
    path: str
    kind: str
    """'hand', 'pair' or 'damaged'."""
    problem: str = ""
    """Why a damaged file is."""


def list_shipped() -> list[ShippedFile]:
    """The hand and pair files in ``hands/``."""
    return [ShippedFile(str(p), *file_kind(p)) for p in shipped_files()]


@dataclass(frozen=True)
class JointMapSummary:
    slave_joint: str
    source: str | None
    scale: float
    offset_rad: float


@dataclass(frozen=True)
class PairSummary:
    name: str
    path: str
    master: str
    slave: str
    finger_map: dict[str, str]
    joint_map: tuple[JointMapSummary, ...]
    build: dict[str, float]
    """SI units, as the names say (``granularity_m``, ``master_limit_margin_rad``)."""
    mapping: dict[str, object]

    def as_dict(self) -> dict:
        return asdict(self)


def summarise_pair(path: str | Path) -> PairSummary:
    """Load a pair file (and both hands) and report its correspondences (eq. 24)."""
    from hhm_cli.model.pair_file import load_pair

    pair = load_pair(path)
    return PairSummary(
        name=pair.name,
        path=str(pair.path),
        master=str(pair.master.path),
        slave=str(pair.slave.path),
        finger_map=dict(pair.finger_map),
        joint_map=tuple(
            JointMapSummary(e.slave_joint, e.source, e.scale, e.offset_rad) for e in pair.joint_map
        ),
        build=pair.build.as_dict(),
        mapping=asdict(pair.mapping),
    )

"""Coupled joints: URDF ``<mimic>`` and MJCF joint equalities, as one linear map per finger.

Many robot hands drive two or three joints of a finger with one motor (a tendon, a linkage).
Their models say so: URDF ``<mimic joint="driver" multiplier="m" offset="o"/>`` on the
follower, MJCF ``<equality><joint joint1="follower" joint2="driver" polycoef="o m 0 0 0"/>``.
Treated as independent joints, the IK would move followers freely and report pinches that the
real hand cannot make (issue 11 measured 16.7-22.8 mm open on hands whose output "closed").

Here a finger chain of ``n`` joints, ``m`` of them independent (the *drivers*), is

    q_full[i] = multiplier[i] * q[source[i]] + offset[i]        (i = 0 .. n - 1)

with ``q`` the m driver angles. A driver maps to itself (multiplier 1, offset 0). Chains of
mimics (a follows b follows c) are composed, so every follower names a driver directly. The
kinematics then applies the map before forward kinematics and its transpose to Jacobians
(chain rule: ``dp/dq_j = sum_i multiplier[i] dp/dq_full[i]`` over the joints driven by j), so
only drivers are unknowns of the IK and targets of the joint map. Each driver's range shrinks
to where every joint it drives is inside its own limits.

Only linear couplings inside one finger chain are supported: that is what tendon- and
linkage-coupled hands declare, and a follower driven from another finger would make the
fingers' IK problems depend on each other (the mapping solves them one finger at a time).
"""

from __future__ import annotations

import difflib
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hhm_cli.errors import KinematicsError
from hhm_cli.model.hand_file import Joint

POLY_TOL = 1e-12
"""MJCF ``polycoef`` terms of degree 2-4 below this count as zero (linear coupling)."""


@dataclass(frozen=True)
class Mimic:
    """One declared coupling: ``follower = multiplier * driver + offset`` (radians)."""

    follower: str
    driver: str
    multiplier: float
    offset_rad: float
    source: str
    """Where it was declared ("model" or the hand file's key), for error messages."""


@dataclass(frozen=True, eq=False)
class Coupling:
    """The linear map from a finger's driver angles to all of its joint angles."""

    joints: tuple[Joint, ...]
    """Every joint of the chain, in chain order, with its own limits."""
    drivers: tuple[Joint, ...]
    """The independent joints, in chain order, with their shrunk ranges."""
    source: np.ndarray
    """(n,) int64: the driver (index into ``drivers``) of each joint."""
    multiplier: np.ndarray
    """(n,)."""
    offset_rad: np.ndarray
    """(n,)."""

    @property
    def is_identity(self) -> bool:
        return len(self.drivers) == len(self.joints)

    def expand(self, q: np.ndarray) -> np.ndarray:
        """Driver angles (..., m) -> every joint angle (..., n)."""
        q = np.asarray(q, dtype=float)
        if self.is_identity:
            return q
        return q[..., self.source] * self.multiplier + self.offset_rad

    def matrix(self) -> np.ndarray:
        """(n, m) ``d q_full / d q``: Jacobians w.r.t. the drivers are ``J_full @ matrix``."""
        out = np.zeros((len(self.joints), len(self.drivers)))
        out[np.arange(len(self.joints)), self.source] = self.multiplier
        return out

    def followers(self) -> list[tuple[str, str, float, float]]:
        """(follower, driver, multiplier, offset) of every joint that is not a driver."""
        driver_names = {d.name for d in self.drivers}
        return [
            (j.name, self.drivers[s].name, float(m), float(o))
            for j, s, m, o in zip(self.joints, self.source, self.multiplier, self.offset_rad)
            if j.name not in driver_names
        ]


def identity(joints: Sequence[Joint]) -> Coupling:
    """Every joint its own driver."""
    n = len(joints)
    return Coupling(
        joints=tuple(joints),
        drivers=tuple(joints),
        source=np.arange(n, dtype=np.int64),
        multiplier=np.ones(n),
        offset_rad=np.zeros(n),
    )


# --------------------------------------------------------------------------------------------
# Reading the model's declarations
# --------------------------------------------------------------------------------------------


def _float(text: str | None, default: float, what: str, path: Path) -> float:
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        raise KinematicsError(f"{path.name}: {what} = '{text}' is not a number") from None
    if not math.isfinite(value):
        raise KinematicsError(f"{path.name}: {what} = '{text}' is not finite")
    return value


def model_mimics(path: Path, fmt: str) -> dict[str, Mimic]:
    """follower name -> its declared coupling, as the model file states it (unchecked)."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise KinematicsError(f"{path}: cannot read couplings: {exc}") from None
    out: dict[str, Mimic] = {}
    if fmt == "urdf":
        for joint in root.iter("joint"):
            tag = joint.find("mimic")
            name = joint.get("name")
            if tag is None or name is None:
                continue
            what = f"joint '{name}' <mimic>"
            out[name] = Mimic(
                follower=name,
                driver=tag.get("joint", ""),
                multiplier=_float(tag.get("multiplier"), 1.0, f"{what} multiplier", path),
                offset_rad=_float(tag.get("offset"), 0.0, f"{what} offset", path),
                source="model",
            )
        return out
    for eq in root.iter("equality"):
        for tag in eq.iter("joint"):
            if tag.get("active", "true").lower() == "false":
                continue
            follower = tag.get("joint1")
            driver = tag.get("joint2")
            what = f"<equality><joint joint1='{follower}'>"
            if not follower:
                raise KinematicsError(f"{path.name}: an {what} has no joint1")
            if not driver:
                raise KinematicsError(
                    f"{path.name}: {what} has no joint2 (a joint held at a constant); hhm "
                    f"supports couplings follower = multiplier * driver + offset only"
                )
            raw = (tag.get("polycoef") or "0 1 0 0 0").split()
            coef = [_float(c, 0.0, f"{what} polycoef", path) for c in raw]
            coef += [0.0] * (5 - len(coef))
            if any(abs(c) > POLY_TOL for c in coef[2:]):
                raise KinematicsError(
                    f"{path.name}: {what} polycoef {' '.join(raw)} is not linear; hhm supports "
                    f"'offset multiplier 0 0 0'"
                )
            out[follower] = Mimic(follower, driver, coef[1], coef[0], "model")
    return out


# --------------------------------------------------------------------------------------------
# Resolving a chain's coupling
# --------------------------------------------------------------------------------------------


def resolve(
    joints: Sequence[Joint],
    declared: Mapping[str, Mimic],
    model_joints: Sequence[str],
    label: str,
) -> Coupling:
    """The coupling of one chain from the declared mimics.

    Args:
        joints: The chain's joints in order, with their (possibly narrowed) limits.
        declared: follower -> coupling, the model's merged with the hand file's overrides.
        model_joints: Every joint name of the model (to tell a missing driver from one outside
            the finger).
        label: Names the finger and file in errors.

    Raises:
        KinematicsError: A driver that is not in the model, a loop, a driver outside the
            chain, a zero multiplier, or limits that leave a driver no range.
    """
    names = [j.name for j in joints]
    in_chain = set(names)
    known = set(model_joints)
    resolved: dict[str, tuple[str, float, float]] = {}
    for name in names:
        m, o = 1.0, 0.0
        current = name
        seen = [name]
        while current in declared:
            mimic = declared[current]
            if mimic.driver not in known:
                close = difflib.get_close_matches(mimic.driver, model_joints, n=3, cutoff=0.6)
                hint = f"close: {', '.join(close)}" if close else "joints: " + ", ".join(names)
                raise KinematicsError(
                    f"{label}: joint '{current}' mimics '{mimic.driver}' ({mimic.source}), "
                    f"which is not a joint of the model ({hint}); name its driver in the hand "
                    f"file (couplings: {{{current}: {{joint: ...}}}}) or with hhm hand init "
                    f"--driver {current}=..."
                )
            if mimic.multiplier == 0.0:
                raise KinematicsError(
                    f"{label}: joint '{current}' mimics '{mimic.driver}' with multiplier 0: "
                    f"a joint held at a constant; narrow its limits instead"
                )
            m, o = m * mimic.multiplier, m * mimic.offset_rad + o
            current = mimic.driver
            if current in seen:
                loop = " -> ".join([*seen, current])
                raise KinematicsError(f"{label}: the couplings form a loop: {loop}")
            seen.append(current)
        if current not in in_chain:
            raise KinematicsError(
                f"{label}: joint '{name}' is driven by '{current}', which is not in this "
                f"finger (joints: {', '.join(names)}); couplings across fingers are not supported"
            )
        resolved[name] = (current, m, o)

    driver_names = [n for n in names if resolved[n][0] == n]
    index = {n: i for i, n in enumerate(driver_names)}
    limits = {j.name: (j.lower_rad, j.upper_rad) for j in joints}
    ranges = {n: list(limits[n]) for n in driver_names}
    for name in names:
        driver, m, o = resolved[name]
        lo, hi = limits[name]
        a, b = sorted(((lo - o) / m, (hi - o) / m))
        ranges[driver][0] = max(ranges[driver][0], a)
        ranges[driver][1] = min(ranges[driver][1], b)
    drivers = []
    for n in driver_names:
        lo, hi = ranges[n]
        if lo > hi + 1e-12:
            driven = [f for f in names if resolved[f][0] == n]
            raise KinematicsError(
                f"{label}: no angle of '{n}' keeps every joint it drives ({', '.join(driven)}) "
                f"within its limits"
            )
        drivers.append(Joint(n, lo, max(lo, hi)))
    if len(drivers) == len(names):
        return identity(joints)
    return Coupling(
        joints=tuple(joints),
        drivers=tuple(drivers),
        source=np.array([index[resolved[n][0]] for n in names], dtype=np.int64),
        multiplier=np.array([resolved[n][1] for n in names]),
        offset_rad=np.array([resolved[n][2] for n in names]),
    )

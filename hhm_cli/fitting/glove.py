"""Master joints from a data glove's joint angles, through a mapping file (issue 30, item 4).

A glove such as Manus reports angles per finger, not positions: its "ergonomics" channels
are, per finger, a spread and three flexions in degrees (``IndexSpread``,
``IndexMCPStretch``, ``IndexPIPStretch``, ``IndexDIPStretch``; the thumb's
``ThumbMCPSpread`` ... ``ThumbDIPStretch``). A glove's angles are already joint angles, so
no fit is needed: each master joint is an affine function of one channel,

    master_joint = scale * channel * angle_unit + offset

(the form of the paper's joint map, eq. 24), written down in a mapping file (YAML)::

    name: manus_ergonomics
    master: paradigmatic          # the master hand the joints are of
    angle_unit: deg               # of the channels and of every offset
    joints:
      index_1: {channel: IndexSpread, scale: -1}
      index_2: {channel: IndexMCPStretch}
      ...

A master joint without an entry is held at its home (zero, within its limits). Every key is
checked when the file is loaded, against the master's joint names, and the channels
against the glove file's header before its first row: a wrong file is one line naming it.
The output is a joint CSV of the master (radians), which ``hhm map`` takes as it is.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hhm_cli.errors import HandFileError, InputDataError
from hhm_cli.model.hand_file import (
    HANDS_DIR,
    KeyContext,
    given_hand_path,
    hand_reference,
    load_hand,
    read_yaml_file,
    shipped_or_path,
)

GLOVES_DIR = HANDS_DIR / "gloves"
"""Shipped glove mapping files, named by their stem (``--glove manus_ergonomics``)."""
ANGLE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0}


@dataclass(frozen=True)
class GloveEntry:
    """One master joint of a glove mapping: ``scale * channel * unit + offset_rad``."""

    master_joint: str
    channel: str
    scale: float
    offset_rad: float


@dataclass(frozen=True)
class GloveMap:
    """A validated glove mapping file."""

    path: Path
    name: str
    master_path: Path
    unit_rad: float
    """Radians per unit of the channels."""
    entries: tuple[GloveEntry, ...]
    joint_names: tuple[str, ...]
    """The master's joints, in its order (the output columns)."""
    home_rad: np.ndarray
    """(n,) what a joint without an entry is held at: 0 within the master's limits."""

    @property
    def channels(self) -> tuple[str, ...]:
        """The glove channels the mapping reads, each once, in entry order."""
        return tuple(dict.fromkeys(e.channel for e in self.entries))

    @functools.cached_property
    def _columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per entry: its master joint's column, its channel's, its scale per unit, its
        offset: worked out once, not per row of a stream."""
        channel = {c: i for i, c in enumerate(self.channels)}
        joint = {n: i for i, n in enumerate(self.joint_names)}
        return (
            np.array([joint[e.master_joint] for e in self.entries]),
            np.array([channel[e.channel] for e in self.entries]),
            np.array([e.scale * self.unit_rad for e in self.entries]),
            np.array([e.offset_rad for e in self.entries]),
        )

    def master_joints(self, values: np.ndarray) -> np.ndarray:
        """(N, n) master joints (rad) from (N, C) channel values in :attr:`channels` order,
        in the glove's unit."""
        values = np.atleast_2d(np.asarray(values, dtype=float))
        joints, channels, scale, offset = self._columns
        out = np.repeat(self.home_rad[None], len(values), axis=0)
        out[:, joints] = values[:, channels] * scale + offset
        return out


def glove_map_path(ref: str | Path) -> Path:
    """A ``--glove`` value: a shipped mapping by name or a file by path; one line naming the
    shipped ones otherwise."""
    names = sorted(p.stem for p in GLOVES_DIR.glob("*.yaml"))
    try:
        return shipped_or_path(str(ref), GLOVES_DIR, names, "glove mapping")
    except ValueError as exc:
        raise HandFileError(ref, "", str(exc)) from None


def load_glove_map(ref: str | Path, master: str | Path | None = None) -> GloveMap:
    """Read and check a glove mapping file (module docstring). ``master`` (a shipped hand's
    name or a hand file) overrides the file's own ``master``.

    Raises:
        HandFileError: Naming the file and the key at fault, with the valid choices.
    """
    from hhm_cli.model.kinematics import build_hand

    path = glove_map_path(ref)
    ctx = KeyContext(path)
    doc: Any = read_yaml_file(path)
    doc = ctx.mapping(
        doc, "", required=("master", "angle_unit", "joints"), optional=("name", "description")
    )
    unit = ctx.choice(doc["angle_unit"], "angle_unit", tuple(ANGLE_UNITS))
    if master is not None:
        master_path = given_hand_path(master)
    else:
        try:
            master_path = hand_reference(ctx.string(doc["master"], "master"), path.parent)
        except ValueError as exc:
            raise ctx.fail("master", str(exc)) from None
    hand = load_hand(master_path)
    kin = build_hand(hand)
    names = tuple(kin.joint_names)
    joints = ctx.mapping(doc["joints"], "joints", optional=names)
    if not joints:
        raise ctx.fail("joints", f"no entries (master joints: {', '.join(names)})")
    entries = []
    for joint, spec in joints.items():
        key = f"joints.{joint}"
        spec = ctx.mapping(spec, key, required=("channel",), optional=("scale", "offset"))
        scale = ctx.number(spec.get("scale", 1.0), f"{key}.scale")
        if scale == 0.0:
            raise ctx.fail(f"{key}.scale", "must not be 0 (leave the joint out to hold it)")
        offset = ctx.number(spec.get("offset", 0.0), f"{key}.offset") * ANGLE_UNITS[unit]
        channel = ctx.name(spec["channel"], f"{key}.channel")
        entries.append(GloveEntry(joint, channel, scale, offset))
    home = np.clip(np.zeros(len(names)), kin.lower_rad, kin.upper_rad)
    return GloveMap(
        path=path,
        name=str(doc.get("name", path.stem)),
        master_path=master_path,
        unit_rad=ANGLE_UNITS[unit],
        entries=tuple(entries),
        joint_names=names,
        home_rad=home,
    )


def channel_columns(glove: GloveMap, header: list[str], source: str) -> list[int]:
    """The header's column of each channel the mapping reads; one line naming the first
    missing one, the mapping file and the channels, before any row is read."""
    missing = [c for c in glove.channels if c not in header]
    if missing:
        raise InputDataError(
            f"{source}: line 1: no column '{missing[0]}', which {glove.path} reads (its "
            f"channels: {', '.join(glove.channels)})"
        )
    dupes = sorted({h for h in header if header.count(h) > 1 and h in glove.channels})
    if dupes:
        raise InputDataError(f"{source}: line 1: column '{dupes[0]}' appears twice")
    return [header.index(c) for c in glove.channels]

"""Master test motions. ``tips_to_tips``: the paper's Fig. 6 motion (sec. III).

From the rest pose the thumb tip goes to the index, middle, ring and little tips in turn and
back, linearly in joint space between the key poses of ``data/tips_to_tips.yaml`` (from
KINEMATICS.md). N samples are spread uniformly over the eight segments, so N = 801 puts the
contacts on rows 100, 300, 500, 700 and reproduces ``tips_to_tips_master.csv``; N = 8000 is the
set of the paper's Fig. 7.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from hhm_cli.errors import HhmError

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

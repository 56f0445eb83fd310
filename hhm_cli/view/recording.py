"""A recording to play in the viewer: master frames from a joint or keypoint CSV, mapped once
in batch, so playing, pausing and scrubbing only look frames up.

The CSV's header says which it is: the master's joint names (radians), or a keypoint layout
(:mod:`hhm_cli.fitting.layouts`, fitted to the master hand frame by frame). A header that is
neither is one line naming the file and what is missing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hhm_cli.mapping.mapper import HybridMapper


@dataclass(frozen=True)
class Recording:
    """Frames of one motion, master and slave, with the transition weights."""

    source: str
    q_master: np.ndarray
    """(N, n) master joints, rad."""
    q_slave: np.ndarray
    """(N, m) slave independent joints, rad (the mapper's output)."""
    k: np.ndarray
    """(N, P) per pair of the artifact, eq. (15)."""
    keypoints_in_hand_m: np.ndarray | None = None
    """(N, K, 3) the observed keypoints in the master hand frame (keypoint input only)."""

    @property
    def frames(self) -> int:
        return len(self.q_master)


def load_recording(path: str | Path, mapper: HybridMapper, units: str = "m") -> Recording:
    """Read, fit if needed, and map a whole CSV (the stream-equivalent batch path)."""
    from hhm_cli.io.csvio import read_joint_csv
    from hhm_cli.io.keypoint_csv import is_keypoint_csv

    path = Path(path)
    keypoints = None
    if is_keypoint_csv(path):
        from hhm_cli.io.keypoint_csv import UNITS, fit_keypoint_frames, read_keypoint_csv

        frames = read_keypoint_csv(path)
        fitted = fit_keypoint_frames(frames, mapper.master, units, str(path))
        q = fitted.q
        t = fitted.transform_hand_in_input
        pts = frames.points * UNITS[units]
        # input = R hand + t  ->  hand = R^T (input - t), per frame
        keypoints = np.einsum("nji,nkj->nki", t[:, :3, :3], pts - t[:, None, :3, 3])
    else:
        q = read_joint_csv(path, mapper.master_joint_names)
    mapper.reset()
    result = mapper.map_batch(q)
    return Recording(str(path), q, result.q_slave, result.k, keypoints)

"""The paper's comparison metrics (sec. III-2, Fig. 7).

- **shape error**: the norm of the difference between master and slave joint vectors through
  the joint-map correspondence, ``|q_S - J(q_M)|`` with J eq. (24) clamped to the slave
  limits: zero for the direct joint mapping by construction;
- **thumb-finger distance error**: ``| |p_T - p_F|_master - |p_T - p_F|_slave |`` for the
  finger of each frame's sub-motion (mm).
"""

from __future__ import annotations

import numpy as np

from hhm_cli.model.jointmap import JointMap
from hhm_cli.model.kinematics import HandKinematics


def shape_error_rad(q_slave: np.ndarray, q_master: np.ndarray, joint_map: JointMap) -> np.ndarray:
    """(N,) ``|q_S - J(q_M)|``."""
    return np.linalg.norm(q_slave - joint_map.apply_clamped(q_master), axis=1)


def tip_distance_m(hand: HandKinematics, q: np.ndarray, finger: str) -> np.ndarray:
    """(N,) thumb-to-finger tip distance."""
    thumb = hand.finger("thumb").tip_positions(q[:, hand.slices["thumb"]])
    other = hand.finger(finger).tip_positions(q[:, hand.slices[finger]])
    return np.linalg.norm(thumb - other, axis=1)


def distance_error_mm(
    master: HandKinematics,
    slave: HandKinematics,
    q_master: np.ndarray,
    q_slave: np.ndarray,
    master_finger: str,
    slave_finger: str | None,
) -> np.ndarray:
    """(N,) |master - slave| thumb-finger distance (mm); NaN where the slave lacks the finger."""
    if slave_finger is None:
        return np.full(len(q_master), np.nan)
    d_m = tip_distance_m(master, q_master, master_finger)
    d_s = tip_distance_m(slave, q_slave, slave_finger)
    return np.abs(d_m - d_s) * 1e3

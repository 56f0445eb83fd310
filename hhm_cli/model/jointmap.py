"""The joint mapping of eq. (24), vectorised: ``q_S[i] = scale_i * q_M[source_i] + offset_i``.

The pair file names, per slave joint, which master joint it copies (or none, to hold it), with
a scale (sign) and an offset; this module turns that into index arrays so N frames map in one
numpy expression.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hhm_cli.model.kinematics import HandKinematics
from hhm_cli.model.pair_file import PairSpec


@dataclass(frozen=True)
class JointMap:
    """Eq. (24) for a whole hand, with the slave limits for clamping."""

    source_index: np.ndarray
    """(m,) master column of each slave joint; -1 for a held joint."""
    scale: np.ndarray
    offset_rad: np.ndarray
    slave_lower_rad: np.ndarray
    slave_upper_rad: np.ndarray

    @classmethod
    def from_pair(cls, pair: PairSpec, master: HandKinematics, slave: HandKinematics) -> JointMap:
        master_col = {name: i for i, name in enumerate(master.joint_names)}
        by_slave = {e.slave_joint: e for e in pair.joint_map}
        entries = [by_slave[name] for name in slave.joint_names]
        return cls(
            source_index=np.array(
                [master_col[e.source] if e.source is not None else -1 for e in entries]
            ),
            scale=np.array([e.scale if e.source is not None else 0.0 for e in entries]),
            offset_rad=np.array([e.offset_rad for e in entries]),
            slave_lower_rad=slave.lower_rad,
            slave_upper_rad=slave.upper_rad,
        )

    def apply(self, q_master: np.ndarray) -> np.ndarray:
        """(N, m) slave joints of eq. (24) for (N, n) master joints (not clamped)."""
        q = np.atleast_2d(q_master)
        src = q[:, np.maximum(self.source_index, 0)]
        return src * self.scale + self.offset_rad

    def apply_clamped(self, q_master: np.ndarray) -> np.ndarray:
        """Eq. (24) clamped into the slave joint limits."""
        return np.clip(self.apply(q_master), self.slave_lower_rad, self.slave_upper_rad)

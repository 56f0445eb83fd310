"""Direct joint mapping: Speeter, "Transforming human hand motion for telemanipulation",
Presence 1(1), 1992 (paper ref. [8]).

The slave copies the master's joints through the correspondence of eq. (24), clamped to the
slave limits. The shape error is zero by construction; nothing is done for fingertip contact.
"""

from __future__ import annotations

import numpy as np

from hhm_cli.model.jointmap import JointMap


class JointMapping:
    name = "joint"
    label = "direct joint [8]"

    def __init__(self, joint_map: JointMap) -> None:
        self.joint_map = joint_map

    def map_batch(self, q_master: np.ndarray) -> np.ndarray:
        return self.joint_map.apply_clamped(q_master)

"""Direct Cartesian mapping: Rohling & Hollerbach, "Optimized fingertip mapping for
teleoperation of dextrous robot hands", ICRA 1993 (paper ref. [6]).

Every master fingertip position, expressed in the hand frame and scaled by hand size
(:class:`~hhm_cli.evaluation.baselines.HandAlignment`), is imposed on the corresponding
slave finger by IK. Choices where the paper leaves them open: position only (no
orientation), IK started from and gently pulled toward the joint-mapped configuration,
hand frames anchored on the middle finger. Rohling & Hollerbach's optimisation of the
mapping's scale is replaced by the fixed hand-size ratio, as the paper compares against the
"standard" form.
"""

from __future__ import annotations

import numpy as np

from hhm_cli.evaluation.baselines import HandAlignment, impose_positions
from hhm_cli.model.jointmap import JointMap
from hhm_cli.model.kinematics import HandKinematics
from hhm_cli.model.pair_file import PairSpec


class CartesianMapping:
    name = "cartesian"
    label = "direct Cartesian [6]"

    def __init__(
        self, pair: PairSpec, master: HandKinematics, slave: HandKinematics, joint_map: JointMap
    ) -> None:
        self.pair, self.master, self.slave, self.joint_map = pair, master, slave, joint_map
        self.align = HandAlignment.from_hands(pair, master, slave)

    def map_batch(self, q_master: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(q_master)
        targets = {}
        for s_role in self.pair.slave.roles:
            m_role = self.pair.finger_map[s_role]
            tip = self.master.finger(m_role).tip_positions(q[:, self.master.slices[m_role]])
            targets[s_role] = self.align.point(tip)
        return impose_positions(self.slave, self.joint_map, q, targets)

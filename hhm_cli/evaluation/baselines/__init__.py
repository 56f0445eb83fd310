"""Baseline mappings the paper compares against (sec. III-2, Fig. 7).

- :mod:`.joint` — direct joint mapping (Speeter, ref. [8]): eq. (24) alone;
- :mod:`.cartesian` — direct Cartesian mapping (Rohling & Hollerbach, ref. [6]);
- :mod:`.virtual_object` — virtual-object mapping (Gioioso et al., ref. [12]).

Each exposes ``name`` and ``map_batch(Q) -> (N, m)`` slave joints, like the hybrid mapper.
The helpers here are shared: how the two hand frames are aligned and scaled, and the
position-only slave IK that the Cartesian baselines impose their targets with.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hhm_cli.model.ik import IkWeights, solve
from hhm_cli.model.jointmap import JointMap
from hhm_cli.model.kinematics import HandKinematics, home_frame_axes
from hhm_cli.model.pair_file import PairSpec

POSTURE_WEIGHT = 1e-4
"""Among the IK solutions of a position target, prefer the one nearest the joint map."""


@dataclass(frozen=True)
class HandAlignment:
    """Master hand frame -> slave hand frame, scaled by hand size.

    The paper leaves "the hand frame" to the implementation, and the hand files' frames need
    not agree (the UBHand's has an extra Rz(90 deg)). hhm anchors both hands on their middle
    finger (the finger mapped from the master middle, else the first one): origin at its base,
    axes its {G} axes at home (palm normal, flexion axis, finger direction), and the hand-size
    scale is the ratio of the two fingers' base-to-tip lengths at home.
    """

    rotation: np.ndarray
    master_origin_m: np.ndarray
    slave_origin_m: np.ndarray
    scale: float

    @classmethod
    def from_hands(
        cls, pair: PairSpec, master: HandKinematics, slave: HandKinematics
    ) -> HandAlignment:
        s_role = next(
            (s for s, m in pair.finger_map.items() if m == "middle"),
            next(r for r in pair.slave.roles if r != "thumb"),
        )
        m_chain = master.finger(pair.finger_map[s_role])
        s_chain = slave.finger(s_role)
        lengths = []
        for chain in (m_chain, s_chain):
            home = np.clip(np.zeros(chain.n_joints), chain.lower_rad, chain.upper_rad)
            tip = chain.tip_positions(home[None])[0]
            lengths.append(np.linalg.norm(tip - chain.base_origin_in_hand()))
        rotation = home_frame_axes(s_chain) @ home_frame_axes(m_chain).T
        return cls(
            rotation,
            m_chain.base_origin_in_hand(),
            s_chain.base_origin_in_hand(),
            float(lengths[1] / lengths[0]),
        )

    def point(self, master_point_m: np.ndarray) -> np.ndarray:
        """(N, 3) master points (hand frame) in the slave hand frame, scaled."""
        rel = np.asarray(master_point_m) - self.master_origin_m
        return self.slave_origin_m + self.scale * rel @ self.rotation.T


def impose_positions(
    slave: HandKinematics,
    joint_map: JointMap,
    q_master: np.ndarray,
    targets: dict[str, np.ndarray],
) -> np.ndarray:
    """(N, m) slave joints whose fingertips reach ``targets`` (role -> (N, 3)) by IK.

    Position only (the baselines map fingertip positions), started from and gently pulled
    toward the joint-mapped configuration, joint limits respected; fingers without a target
    keep the joint map.
    """
    q_joint = joint_map.apply_clamped(q_master)
    out = q_joint.copy()
    weights = IkWeights(orientation=0.0, posture=POSTURE_WEIGHT)
    for role, target in targets.items():
        cols = slave.slices[role]
        res = solve(
            slave.finger(role),
            target,
            q_joint[:, cols],
            q_reference=q_joint[:, cols],
            weights=weights,
            max_iterations=60,
            tolerance_rad=1e-8,
        )
        out[:, cols] = res.q
    return out

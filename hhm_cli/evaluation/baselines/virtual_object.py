"""Virtual-object mapping: Gioioso, Salvietti, Malvezzi & Prattichizzo, "Mapping synergies
from human to robotic hands with dissimilar kinematics: an approach in the object domain",
IEEE T-RO 29(4), 2013 (paper ref. [12]).

A virtual sphere is fitted to the master fingertips; its centre and radius are mapped to the
slave, and the slave fingertips are placed on the mapped sphere. Choices where the paper (and
ref. [12]) leave room: the sphere's centre is the mean of the fingertips and its radius their
mean distance to it (ref. [12]'s minimum-volume sphere is approximated by this); the centre
maps through the hand alignment of
:class:`~hhm_cli.evaluation.baselines.HandAlignment`; the radius is
scaled so that the sphere of the slave's home (joint-mapped master home) tips matches the
master's; each slave tip goes to the mapped sphere along its master tip's direction from the
centre (rotated into the slave hand frame), and IK imposes it. Ref. [12] maps velocities
through synergies; this is its position-level, synergy-free form, as the comparison in the
paper needs only fingertip placements.
"""

from __future__ import annotations

import numpy as np

from hhm_cli.evaluation.baselines import HandAlignment, impose_positions
from hhm_cli.model.jointmap import JointMap
from hhm_cli.model.kinematics import HandKinematics
from hhm_cli.model.pair_file import PairSpec


def _sphere(tips: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) centres and (N,) radii of the virtual spheres of (F, N, 3) tips."""
    centre = tips.mean(axis=0)
    radius = np.linalg.norm(tips - centre, axis=2).mean(axis=0)
    return centre, radius


class VirtualObjectMapping:
    name = "virtual_object"
    label = "virtual object [12]"

    def __init__(
        self, pair: PairSpec, master: HandKinematics, slave: HandKinematics, joint_map: JointMap
    ) -> None:
        self.pair, self.master, self.slave, self.joint_map = pair, master, slave, joint_map
        self.align = HandAlignment.from_hands(pair, master, slave)
        home_m = np.clip(np.zeros(len(master.joint_names)), master.lower_rad, master.upper_rad)
        home_m[master.slices["thumb"]] = np.clip(
            np.array([-np.pi / 2, 0, 0, 0])[: master.finger("thumb").n_joints],
            master.finger("thumb").lower_rad,
            master.finger("thumb").upper_rad,
        )
        r_m = _sphere(self._master_tips(home_m[None]))[1][0]
        r_s = _sphere(self._slave_tips(joint_map.apply_clamped(home_m[None])))[1][0]
        self.radius_scale = float(r_s / r_m)

    def _master_tips(self, q: np.ndarray) -> np.ndarray:
        return np.stack(
            [
                self.master.finger(self.pair.finger_map[r]).tip_positions(
                    q[:, self.master.slices[self.pair.finger_map[r]]]
                )
                for r in self.pair.slave.roles
            ]
        )

    def _slave_tips(self, q: np.ndarray) -> np.ndarray:
        return np.stack(
            [
                self.slave.finger(r).tip_positions(q[:, self.slave.slices[r]])
                for r in self.pair.slave.roles
            ]
        )

    def map_batch(self, q_master: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(q_master)
        tips = self._master_tips(q)
        centre, radius = _sphere(tips)
        centre_s = self.align.point(centre)
        radius_s = radius * self.radius_scale
        targets = {}
        for i, role in enumerate(self.pair.slave.roles):
            direction = tips[i] - centre
            norm = np.linalg.norm(direction, axis=1, keepdims=True)
            unit = np.where(norm > 1e-12, direction / np.maximum(norm, 1e-12), 0.0)
            targets[role] = centre_s + radius_s[:, None] * (unit @ self.align.rotation.T)
        return impose_positions(self.slave, self.joint_map, q, targets)

"""The Cartesian mapping's frames and scale (paper sec. II-C, eqs. 18-23).

- {G}: a frame at a hull centroid whose y-z plane is parallel to the pair finger's frontal
  plane and x-z plane to its sagittal plane (axes from
  :func:`hhm_cli.model.kinematics.home_frame_axes`); ``T_MG``, ``T_SG``.
- b (eqs. 20-21): the scale that makes the master hull, placed at the slave centroid, span the
  slave hull's extent along the {G} x axis (the distance from the palm).
- ``R_SM`` (eqs. 18-19): the rotation that compensates the different orientation of slave and
  master fingertips with respect to their finger bases at home.
- :func:`cartesian_targets`: eqs. (22)-(23), ``p_C = b (T_SG T_MG^-1 p_M - g_S) + g_S``, which
  is the affine map ``p_C = A p_M + c`` with ``A = b R_SG R_MG^T``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hhm_cli.build.hull import Hull, nearest_points
from hhm_cli.errors import BuildError
from hhm_cli.model.kinematics import FingerChain


def g_frame(axes_in_hand: np.ndarray, centroid_m: np.ndarray) -> np.ndarray:
    """(4, 4) ``T_G``: frame {G} with the given axes (columns x, y, z) at the centroid."""
    out = np.eye(4)
    out[:3, :3] = axes_in_hand
    out[:3, 3] = centroid_m
    return out


def hull_in_g(vertices_m: np.ndarray, transform_g_in_hand: np.ndarray) -> np.ndarray:
    """Hull vertices expressed in {G} (``H*`` of sec. II-C)."""
    return (vertices_m - transform_g_in_hand[:3, 3]) @ transform_g_in_hand[:3, :3]


def scale_b(
    master_vertices_m: np.ndarray,
    transform_mg_in_hand: np.ndarray,
    slave_vertices_m: np.ndarray,
    transform_sg_in_hand: np.ndarray,
) -> float:
    """b of eq. (21): ``max |x|`` over ``b * MH*`` equals ``max |x|`` over ``SH*``.

    ``SMH*`` has the coordinates of ``MH*`` (the master hull placed at the slave centroid), so
    ``b = max|x(SH*)| / max|x(MH*)|``. The maximum of ``|x|`` over a convex hull is attained at
    a vertex, so vertices suffice.
    """
    master_x = np.abs(hull_in_g(master_vertices_m, transform_mg_in_hand)[:, 0]).max()
    slave_x = np.abs(hull_in_g(slave_vertices_m, transform_sg_in_hand)[:, 0]).max()
    if master_x <= 0.0:
        raise BuildError("the master hull has no extent along the {G} x axis")
    return float(slave_x / master_x)


@dataclass(frozen=True)
class CartesianMap:
    """Eqs. (22)-(23) for one pair as ``p_slave = linear @ p_master + offset_m``, optionally
    followed by a pull of targets that fall outside the slave hull onto its nearest point.

    Why the pull: eq. (21) matches the hulls' extents along {G} x only, so some master hull
    points land outside the slave hull, where the slave thumb and finger cannot both reach
    (seed pair, middle pinch: 1.6 mm outside, thumb 2 mm short). Both tips of a master pinch
    share one target, and pulling that target onto the slave hull keeps it shared and
    (nearly) reachable, so a pinch stays a pinch. Points inside the slave hull are unchanged.
    The pull is to the nearest point of the hull (:func:`hhm_cli.build.hull.nearest_on_hull`),
    which never moves faster than the unpulled target; until 2026-12-21 it was radial toward
    ``g_S``, which on a thin hull (the G1 Dex3's, its fingers flexing in planes) turned a
    0.19 mm step of the target into 2.7 mm (pinch seed 805).
    """

    linear: np.ndarray
    """(3, 3) ``b R_SG R_MG^T``."""
    offset_m: np.ndarray
    """(3,) ``g_S - linear @ g_M``."""
    slave_hull: Hull | None = None
    """The slave hull S_H the targets are pulled onto; None: no pull (eq. 23 only)."""
    keep_separation: bool = False
    """Place a pair's two targets about the mapped midpoint at the master's separation
    (``mapping.separation: kept``; the compiled pipeline's ``_pair_target`` does it)."""

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) ``R_SG R_MG^T``: ``linear`` without its scale b (det = b^3)."""
        return self.linear / np.cbrt(np.linalg.det(self.linear))

    @classmethod
    def from_frames(
        cls,
        transform_mg_in_hand: np.ndarray,
        transform_sg_in_hand: np.ndarray,
        b: float,
        slave_hull: Hull | None = None,
        keep_separation: bool = False,
    ) -> CartesianMap:
        rot = transform_sg_in_hand[:3, :3] @ transform_mg_in_hand[:3, :3].T
        linear = b * rot
        offset = transform_sg_in_hand[:3, 3] - linear @ transform_mg_in_hand[:3, 3]
        return cls(
            linear=linear, offset_m=offset, slave_hull=slave_hull, keep_separation=keep_separation
        )

    def apply(self, master_tip_m: np.ndarray) -> np.ndarray:
        """(N, 3) slave Cartesian targets ``S p_C`` of eq. (23) for (N, 3) master tips."""
        out = np.asarray(master_tip_m) @ self.linear.T + self.offset_m
        if self.slave_hull is None:
            return out
        return nearest_points(self.slave_hull, out)


def cartesian_targets(
    master_tip_m: np.ndarray,
    transform_mg_in_hand: np.ndarray,
    transform_sg_in_hand: np.ndarray,
    b: float,
) -> np.ndarray:
    """Eqs. (22)-(23) literally: ``b (T_SG T_MG^-1 p_M - g_S) + g_S``; the reference form that
    :class:`CartesianMap` is tested against."""
    p = np.atleast_2d(master_tip_m)
    hom = np.column_stack([p, np.ones(len(p))])
    sm = (transform_sg_in_hand @ np.linalg.inv(transform_mg_in_hand) @ hom.T).T[:, :3]
    g_s = transform_sg_in_hand[:3, 3]
    return b * (sm - g_s) + g_s


def tip_rotation_in_base(chain: FingerChain, q: np.ndarray) -> np.ndarray:
    """``R_o``: the tip orientation with respect to the finger base frame (sec. II-B)."""
    rot_tip, _ = chain.tip_pose(q)
    return chain.transform_base_in_hand()[:3, :3].T @ rot_tip


def orientation_compensation(
    master: FingerChain, slave: FingerChain, q_master_home: np.ndarray, q_slave_home: np.ndarray
) -> np.ndarray:
    """``R_SM`` of eqs. (18)-(19): ``R_SM  M_R_o(home) = S_R_o(home)``.

    Home is the master at q = 0 (clamped into its limits) and the slave at the joint map of that
    (clamped into its limits), so that at home the mapped orientation equals the joint-mapped
    one; for fingers mapped one-to-one this is the paper's "joint angles zero" on both sides.
    """
    r_master = tip_rotation_in_base(master, q_master_home)
    r_slave = tip_rotation_in_base(slave, q_slave_home)
    return r_slave @ r_master.T


def orientation_map(master: FingerChain, slave: FingerChain, r_sm: np.ndarray) -> np.ndarray:
    """(3, 3) ``C`` such that the slave target orientation in the slave hand frame is
    ``C @ R_tip_master_in_hand``: ``C = R_Sbase R_SM R_Mbase^T`` (eqs. 18-19)."""
    r_sb = slave.transform_base_in_hand()[:3, :3]
    r_mb = master.transform_base_in_hand()[:3, :3]
    return r_sb @ r_sm @ r_mb.T

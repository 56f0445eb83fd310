"""The viewer's scene as numbers: where every link, joint, tip frame, hull and {G} frame of the
two hands goes for one configuration.

Nothing here knows about the browser, so the geometry is tested on its own and the viewer
(:mod:`hhm_cli.view.viewer`) only moves what this module places. Both hands are drawn upright
and side by side: each hand frame is turned so that its fingers point up (scene +z) and its
fingers spread along scene +x (index towards little), then the master goes left and the slave
right. A hand frame's own axes differ from hand to hand (docs/hands.md); the mapping does not
care (it works in the {G} frames), but a person comparing two hands does.

Links are capsules: a cylinder between consecutive distinct joint origins, a sphere at each.
Joint origins that coincide (two joints at one point, as in a DH chain's abduction and
flexion) coincide at every configuration, so which ones are drawn is fixed at home and the
instance count never changes: the browser keeps one mesh per hand and only moves it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hhm_cli.build.artifact import Artifact, SideHull
from hhm_cli.model.kinematics import HandKinematics

COINCIDENT_M = 1e-6
LINK_RADIUS_OF_REACH = 0.06
"""Capsule radius as a fraction of the hand's median finger reach (about 6 mm on a human
hand): thick enough to read as a finger, thin enough not to hide the hulls."""
GAP_OF_WIDTH = 0.35
"""Space between the two hands, as a fraction of their mean width."""


def quat_from_matrix(rot: np.ndarray) -> np.ndarray:
    """(..., 3, 3) proper rotations -> (..., 4) unit quaternions (w, x, y, z), w >= 0.

    Shepperd's method: the largest of the four squared components is taken from the
    diagonal, the rest from the off-diagonal sums, so no branch divides by a small number."""
    r = np.asarray(rot, dtype=float)
    flat = r.reshape(-1, 3, 3)
    out = np.empty((len(flat), 4))
    tr = np.trace(flat, axis1=1, axis2=2)
    diag = np.stack([tr, flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]], axis=1)
    pick = np.argmax(diag, axis=1)
    for i, m in enumerate(flat):
        k = pick[i]
        if k == 0:
            s = 2.0 * np.sqrt(max(1.0 + tr[i], 0.0))
            q = [
                0.25 * s,
                (m[2, 1] - m[1, 2]) / s,
                (m[0, 2] - m[2, 0]) / s,
                (m[1, 0] - m[0, 1]) / s,
            ]
        elif k == 1:
            s = 2.0 * np.sqrt(max(1.0 + m[0, 0] - m[1, 1] - m[2, 2], 0.0))
            q = [
                (m[2, 1] - m[1, 2]) / s,
                0.25 * s,
                (m[0, 1] + m[1, 0]) / s,
                (m[0, 2] + m[2, 0]) / s,
            ]
        elif k == 2:
            s = 2.0 * np.sqrt(max(1.0 - m[0, 0] + m[1, 1] - m[2, 2], 0.0))
            q = [
                (m[0, 2] - m[2, 0]) / s,
                (m[0, 1] + m[1, 0]) / s,
                0.25 * s,
                (m[1, 2] + m[2, 1]) / s,
            ]
        else:
            s = 2.0 * np.sqrt(max(1.0 - m[0, 0] - m[1, 1] + m[2, 2], 0.0))
            q = [
                (m[1, 0] - m[0, 1]) / s,
                (m[0, 2] + m[2, 0]) / s,
                (m[1, 2] + m[2, 1]) / s,
                0.25 * s,
            ]
        out[i] = q
    out *= np.where(out[:, :1] < 0.0, -1.0, 1.0)
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out.reshape((*r.shape[:-2], 4))


def quat_z_to(direction: np.ndarray) -> np.ndarray:
    """(L, 3) nonzero directions -> (L, 4) the shortest rotations taking +z onto each."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    w = 1.0 + d[:, 2]
    q = np.stack([w, -d[:, 1], d[:, 0], np.zeros(len(d))], axis=1)  # (1 + z.d, z x d)
    opposite = w < 1e-9
    q[opposite] = (0.0, 1.0, 0.0, 0.0)  # -z: half a turn about x
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@dataclass(frozen=True)
class Capsules:
    """One hand's links for one configuration, in the scene frame (m).

    ``link_*`` place a unit cylinder (radius 1 along x and y, height 1 along z, centred) per
    link: scaled by ``link_scales`` and turned by ``link_wxyzs``; ``joint_positions_m`` are the
    spheres' centres."""

    link_positions_m: np.ndarray
    link_wxyzs: np.ndarray
    link_scales: np.ndarray
    joint_positions_m: np.ndarray


@dataclass(frozen=True)
class TipFrames:
    """Each finger's tip frame in the scene frame: rotations as quaternions, positions in m."""

    wxyzs: np.ndarray
    positions_m: np.ndarray


def _home(hand: HandKinematics, role: str) -> np.ndarray:
    chain = hand.finger(role)
    return np.clip(np.zeros(chain.n_joints), chain.lower_rad, chain.upper_rad)


def _upright(hand: HandKinematics) -> np.ndarray:
    """(3, 3) scene <- hand: fingers up (+z), spread along +x (first to last finger that is not
    the thumb; the thumb's base when only one other finger is there)."""
    roles = [c.role for c in hand.fingers]
    others = [r for r in roles if r != "thumb"] or roles
    pts = {r: hand.finger(r).joint_positions(_home(hand, r)) for r in roles}
    up = np.mean([pts[r][-1] - pts[r][0] for r in others], axis=0)
    if len(others) > 1:
        across = pts[others[-1]][0] - pts[others[0]][0]
    else:
        across = pts[others[0]][0] - pts[roles[0]][0]
    up = up / (np.linalg.norm(up) or 1.0)
    across = across - up * (across @ up)
    if np.linalg.norm(across) < 1e-9:  # degenerate: any direction normal to up
        across = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    across /= np.linalg.norm(across)
    third = np.cross(up, across)
    return np.stack([across, third, up])  # rows: the scene's x, y, z in hand coordinates


class HandFigure:
    """One hand drawn as capsules, at its place in the scene."""

    def __init__(self, hand: HandKinematics, rotation: np.ndarray, offset_m: np.ndarray) -> None:
        self.hand = hand
        self.rotation = np.asarray(rotation, dtype=float)
        """(3, 3) scene <- hand."""
        self.offset_m = np.asarray(offset_m, dtype=float)
        self.roles = tuple(c.role for c in hand.fingers)
        self._keep: list[np.ndarray] = []
        reach = []
        for role in self.roles:
            pts = hand.finger(role).joint_positions(_home(hand, role))
            keep = [0]
            for i in range(1, len(pts)):
                if np.linalg.norm(pts[i] - pts[keep[-1]]) > COINCIDENT_M:
                    keep.append(i)
            self._keep.append(np.array(keep))
            reach.append(hand.finger(role).reach_m())
        self.radius_m = LINK_RADIUS_OF_REACH * float(np.median(reach))
        self.link_count = sum(len(k) - 1 for k in self._keep)
        self.joint_count = sum(len(k) for k in self._keep)

    def to_scene(self, points_in_hand_m: np.ndarray) -> np.ndarray:
        return np.asarray(points_in_hand_m) @ self.rotation.T + self.offset_m

    def points(self, q: np.ndarray) -> list[np.ndarray]:
        """Per finger the drawn joint origins then the tip, scene frame (m); ``q`` is the
        hand's independent joints in its joint order."""
        out = []
        for role, keep in zip(self.roles, self._keep):
            pts = self.hand.finger(role).joint_positions(q[self.hand.slices[role]])
            out.append(self.to_scene(pts[keep]))
        return out

    def capsules(self, q: np.ndarray) -> Capsules:
        fingers = self.points(q)
        a = np.vstack([p[:-1] for p in fingers])
        b = np.vstack([p[1:] for p in fingers])
        d = b - a
        length = np.linalg.norm(d, axis=1)
        d[length < COINCIDENT_M] = (0.0, 0.0, 1.0)
        scales = np.column_stack([np.full(len(d), self.radius_m)] * 2 + [length])
        return Capsules((a + b) / 2, quat_z_to(d), scales, np.vstack(fingers))

    def tip_frames(self, q: np.ndarray) -> TipFrames:
        rots, pos = [], []
        for role in self.roles:
            r, t = self.hand.finger(role).tip_pose(q[self.hand.slices[role]])
            rots.append(self.rotation @ r)
            pos.append(t)
        return TipFrames(quat_from_matrix(np.array(rots)), self.to_scene(np.array(pos)))

    def tip_positions(self, q: np.ndarray) -> np.ndarray:
        """(N, F, 3) every finger's tip for N configurations (batch FK), scene frame."""
        q = np.atleast_2d(q)
        tips = [self.hand.finger(r).tip_positions(q[:, self.hand.slices[r]]) for r in self.roles]
        return self.to_scene(np.stack(tips, axis=1))

    def palm(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(vertices, faces) of a palm plate, scene frame: the convex hull of the fingers'
        first joints (fixed in the hand frame) and the hand frame's origin when it lies within
        a finger's reach of them (a wrist), thickened by the link radius. None when those
        points are collinear (no plate to draw)."""
        import trimesh

        bases = np.array(
            [self.hand.finger(r).joint_positions(_home(self.hand, r))[0] for r in self.roles]
        )
        reach = max(c.reach_m() for c in self.hand.fingers)
        if np.linalg.norm(bases.mean(axis=0)) < reach:
            bases = np.vstack([bases, np.zeros(3)])
        centred = bases - bases.mean(axis=0)
        if len(bases) < 3:
            return None
        _, sv, vt = np.linalg.svd(centred)
        if sv[1] < 1e-3 * max(sv[0], 1e-12):
            return None
        normal = vt[2] * self.radius_m
        mesh = trimesh.convex.convex_hull(np.vstack([bases + normal, bases - normal]))
        return self.to_scene(mesh.vertices), np.asarray(mesh.faces)

    def hull(self, side: SideHull, scaled: bool) -> tuple[np.ndarray, np.ndarray]:
        """(vertices in the scene frame, faces) of H (or H_s with ``scaled``)."""
        h = side.scaled if scaled else side.hull
        return self.to_scene(h.vertices_m), np.asarray(h.faces)

    def g_frame(self, side: SideHull) -> tuple[np.ndarray, np.ndarray]:
        """({G}'s quaternion, its origin g) in the scene frame."""
        rot = self.rotation @ side.transform_g_in_hand[:3, :3]
        return quat_from_matrix(rot), self.to_scene(side.centroid_m)


def side_by_side(
    master: HandKinematics,
    slave: HandKinematics,
    extra_in_hand_m: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[HandFigure, HandFigure]:
    """The two hands upright, master left, slave right, their home poses a gap apart;
    ``extra_in_hand_m`` (per hand, (K, 3) points in its hand frame, such as its meshes at
    home) count toward each hand's extent."""
    figures = []
    widths = []
    for k, hand in enumerate((master, slave)):
        rot = _upright(hand)
        fig = HandFigure(hand, rot, np.zeros(3))
        home = np.concatenate(fig.points(hand_home(hand)))
        if extra_in_hand_m is not None and len(extra_in_hand_m[k]):
            home = np.vstack([home, fig.to_scene(extra_in_hand_m[k])])
        centre = (home.max(axis=0) + home.min(axis=0)) / 2
        widths.append(float(home[:, 0].max() - home[:, 0].min()) + 2 * fig.radius_m)
        figures.append((rot, -centre))
    gap = GAP_OF_WIDTH * float(np.mean(widths))
    shift = (widths[0] + widths[1]) / 4 + gap / 2
    out = []
    for (rot, centre), sign, hand in zip(figures, (-1.0, 1.0), (master, slave)):
        out.append(HandFigure(hand, rot, centre + np.array([sign * shift, 0.0, 0.0])))
    return out[0], out[1]


def hand_home(hand: HandKinematics) -> np.ndarray:
    """The hand's q = 0, clamped into its limits (independent joints)."""
    return np.clip(np.zeros(len(hand.lower_rad)), hand.lower_rad, hand.upper_rad)


def pair_sides(artifact: Artifact) -> list[tuple[str, str, SideHull]]:
    """(pair finger, 'master' | 'slave', side) for every pair of the artifact."""
    out = []
    for p in artifact.pairs:
        out.append((p.finger, "master", p.master))
        out.append((p.finger, "slave", p.slave))
    return out

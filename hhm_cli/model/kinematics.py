"""Finger chains: Pinocchio models per finger, plus vectorised numpy FK for many configurations.

Each finger of a hand becomes a serial chain of revolute joints from the finger base to the
fingertip frame. There is one source of truth per finger, a Pinocchio model (built
programmatically from a DH table, or cut out of a URDF/MJCF by locking every joint outside the
chain); the numpy batch kinematics below is derived from that model's joint placements and
axes, so the two cannot disagree except by round-off (tested to 1e-9 m).

Why two implementations of the same FK: Pinocchio is the fast, trusted path for *one*
configuration (the online mapper's IK, one frame at a time), but a Python call per
configuration is far too slow for the offline workspace sampling, which evaluates tens of
millions of configurations; there the numpy recursion over arrays of N configurations wins.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from hhm_cli.errors import HandFileError, KinematicsError
from hhm_cli.model.coupling import Coupling, Mimic, identity, model_mimics, resolve
from hhm_cli.model.hand_file import (
    MAX_LENGTH_M,
    MODEL_SUFFIXES,
    DhChain,
    Finger,
    Hand,
    Joint,
    ModelChain,
)
from hhm_cli.native import native_stderr

_AXIS_OF_TYPE = {
    "JointModelRX": (1.0, 0.0, 0.0),
    "JointModelRY": (0.0, 1.0, 0.0),
    "JointModelRZ": (0.0, 0.0, 1.0),
}
REVOLUTE_TYPES = (*_AXIS_OF_TYPE, "JointModelRevoluteUnaligned")


@dataclass(frozen=True)
class PoseBatch:
    """Fingertip poses of N configurations, in the hand frame."""

    rotation: np.ndarray
    """(N, 3, 3) tip orientation."""
    position_m: np.ndarray
    """(N, 3) tip position."""


@dataclass(frozen=True)
class JacobianBatch:
    """Tip pose and its geometric Jacobian (hand frame) for N configurations."""

    rotation: np.ndarray
    """(N, 3, 3)."""
    position_m: np.ndarray
    """(N, 3)."""
    linear: np.ndarray
    """(N, 3, n): d(tip position)/dq."""
    angular: np.ndarray
    """(N, 3, n): tip angular velocity per unit joint velocity."""


@dataclass(frozen=True, eq=False)
class FingerChain:
    """A finger as a kinematic chain: Pinocchio model and the arrays for batch FK.

    Every pose is expressed in the hand frame: ``transform_model_in_hand`` maps the Pinocchio
    model's world frame to it.

    ``joints``, ``n_joints`` and every ``q`` argument are the chain's *independent* joints (its
    drivers, :mod:`hhm_cli.model.coupling`); the model, the placements and the axes have all
    of its joints, and ``coupling`` maps one to the other before any forward kinematics.
    Uncoupled chains have the identity coupling, and then the two are the same.
    """

    role: str
    joints: tuple[Joint, ...]
    model: pin.Model
    tip_frame_id: int
    transform_model_in_hand: np.ndarray
    """(4, 4) hand <- model world."""
    joint_placements: np.ndarray
    """(n, 4, 4) placement of joint i in its parent joint frame (first: in model world)."""
    joint_axes: np.ndarray
    """(n, 3) unit rotation axis of joint i in its own frame."""
    tip_placement: np.ndarray
    """(4, 4) tip frame in the last joint's frame."""
    coupling: Coupling | None = None
    """Drivers -> all joints; None: every joint independent."""

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def n_model_joints(self) -> int:
        """Every joint of the chain, followers included."""
        return len(self.joint_axes)

    @functools.cached_property
    def couple(self) -> Coupling:
        """The coupling (identity when the chain has none)."""
        return self.coupling if self.coupling is not None else identity(self.joints)

    def expand(self, q: np.ndarray) -> np.ndarray:
        """Driver angles (..., n_joints) -> every joint's angle (..., n_model_joints)."""
        return self.couple.expand(q)

    @functools.cached_property
    def coupling_matrix(self) -> np.ndarray:
        """(n_model_joints, n_joints) ``d q_model / d q``."""
        return self.couple.matrix()

    @functools.cached_property
    def lower_rad(self) -> np.ndarray:
        out = np.array([j.lower_rad for j in self.joints])
        out.flags.writeable = False
        return out

    @functools.cached_property
    def upper_rad(self) -> np.ndarray:
        out = np.array([j.upper_rad for j in self.joints])
        out.flags.writeable = False
        return out

    @functools.cached_property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @functools.cached_property
    def _data(self) -> pin.Data:
        return self.model.createData()

    @functools.cached_property
    def _aligned_steps(self) -> tuple[np.ndarray, np.ndarray]:
        """Affine steps of the position recursion in axis-aligned joint frames.

        With ``Q_i`` a rotation taking joint i's axis to z, ``Rot(a_i, q) = Q_i^T Rz(q) Q_i``,
        so in the coordinates ``p~_i = Q_i p_i`` one joint is ``p~_{i-1} = A_i Rz(q_i) p~_i``
        with the constant affine ``A_i = Q_{i-1} [R_i | t_i] Q_i^T`` (``Q_0`` = the hand
        transform). A step is then 6 flops for Rz plus a sparse 3x4 affine.

        Returns:
            (n, 3, 4) affine steps and the (3,) tip position in joint n's aligned frame.
        """
        n = self.n_model_joints
        q_align = np.array([_align_to_z(a) for a in self.joint_axes])
        steps = np.empty((n, 3, 4))
        for i in range(n):
            left = self.transform_model_in_hand if i == 0 else _homogeneous(q_align[i - 1])
            right = _homogeneous(q_align[i].T)
            steps[i] = (left @ self.joint_placements[i] @ right)[:3]
        tip = q_align[-1] @ self.tip_placement[:3, 3]
        return steps, tip

    # ---------------------------------------------------------------- one configuration

    @functools.cached_property
    def _hand_rt(self) -> tuple[np.ndarray, np.ndarray]:
        hand = self.transform_model_in_hand
        return np.ascontiguousarray(hand[:3, :3]), np.ascontiguousarray(hand[:3, 3])

    def tip_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip (rotation, position) in the hand frame for one configuration (Pinocchio)."""
        data = self._data
        pin.framesForwardKinematics(self.model, data, self.expand(q))
        placement = data.oMf[self.tip_frame_id]
        rot, t = self._hand_rt
        return rot @ placement.rotation, rot @ placement.translation + t

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """(n + 1, 3) joint origins then the tip, hand frame, for one configuration (for
        stick-figure drawings)."""
        data = self._data
        pin.framesForwardKinematics(self.model, data, self.expand(q))
        rot, t = self._hand_rt
        pts = [data.oMi[i].translation for i in range(1, self.model.njoints)]
        pts.append(data.oMf[self.tip_frame_id].translation)
        return np.array(pts) @ rot.T + t

    def tip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, n) tip Jacobian in the hand frame, ``[linear; angular]`` (Pinocchio,
        LOCAL_WORLD_ALIGNED: velocity of the tip point, axes of the hand frame)."""
        return self.tip_pose_jacobian(q)[2]

    def tip_pose_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tip rotation, position and (6, n) Jacobian in the hand frame from one Pinocchio
        call (``computeFrameJacobian`` also places the frame): the IK's inner loop."""
        data = self._data
        jac = pin.computeFrameJacobian(
            self.model,
            data,
            self.expand(q),
            self.tip_frame_id,
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )
        if self.coupling is not None:
            jac = jac @ self.coupling_matrix  # chain rule: columns of the drivers
        placement = data.oMf[self.tip_frame_id]
        rot, t = self._hand_rt
        n = jac.shape[1]
        return (
            rot @ placement.rotation,
            rot @ placement.translation + t,
            (rot @ jac.reshape(2, 3, n)).reshape(6, n),
        )

    # ---------------------------------------------------------------- N configurations

    def tip_positions(self, q: np.ndarray, chunk: int = 32_768) -> np.ndarray:
        """(N, 3) tip positions in the hand frame for (N, n) configurations.

        Backward recursion on positions only, as separate x, y, z arrays, in chunks that stay
        in cache, skipping the structural zeros of the affine steps: this is what makes tens of
        millions of workspace samples affordable (see benchmarks/bench_fk.py).
        """
        if not (isinstance(q, np.ndarray) and q.ndim == 2 and q.dtype == np.float64):
            q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.shape[1] != self.n_joints:
            raise KinematicsError(
                f"finger '{self.role}' has {self.n_joints} joints, got {q.shape[1]} columns"
            )
        if self.coupling is not None:
            q = self.expand(q)
        steps, tip = self._aligned_steps
        if q.shape[0] <= SMALL_BATCH and "numba" in sys.modules:
            # few configurations: a compiled loop, no array set-up; only where numba is
            # loaded anyway, so that commands that do not map (hand show) never load it
            from hhm_cli.model.fk_small import tip_positions_small

            out = np.empty((q.shape[0], 3))
            tip_positions_small(steps, tip, np.ascontiguousarray(q), out)
            return out
        out = np.empty((q.shape[0], 3))
        for start in range(0, q.shape[0], chunk):
            qc = q[start : start + chunk]
            x = y = z = None
            for i in range(self.n_model_joints - 1, -1, -1):
                c = np.cos(qc[:, i])
                s = np.sin(qc[:, i])
                if x is None:
                    xr = c * tip[0] - s * tip[1]
                    yr = s * tip[0] + c * tip[1]
                    zr = np.full_like(c, tip[2])
                else:
                    xr = c * x - s * y
                    yr = s * x + c * y
                    zr = z
                x, y, z = (_affine_row(steps[i, r], xr, yr, zr) for r in range(3))
            out[start : start + chunk, 0] = x
            out[start : start + chunk, 1] = y
            out[start : start + chunk, 2] = z
        return out

    def tip_poses(self, q: np.ndarray) -> PoseBatch:
        """Tip poses in the hand frame for (N, n) configurations."""
        jac = self.tip_jacobians(q, with_jacobian=False)
        return PoseBatch(rotation=jac.rotation, position_m=jac.position_m)

    def tip_jacobians(self, q: np.ndarray, with_jacobian: bool = True) -> JacobianBatch:
        """Tip poses and geometric Jacobians (hand frame) for (N, n) configurations.

        Forward recursion ``T = A_1 Rz(q_1) A_2 Rz(q_2) ... A_n Rz(q_n) B`` in the axis-aligned
        joint frames of :attr:`_aligned_steps`, with the rotation kept as three (N, 3) column
        arrays: a joint is then two column combinations, a constant step nine scaled adds, and
        no stacked 3x3 matrix product (slow in numpy) is ever formed.
        """
        q = self.expand(np.atleast_2d(np.asarray(q, dtype=float)))
        n_cfg, n = q.shape[0], self.n_model_joints
        steps, tip_local = self._aligned_steps
        cols = [np.broadcast_to(steps[0, :, j], (n_cfg, 3)) for j in range(3)]
        pos = np.broadcast_to(steps[0, :, 3], (n_cfg, 3))
        axes = np.empty((n_cfg, 3, n))
        origins = np.empty((n_cfg, 3, n))
        for i in range(n):
            if i > 0:
                cols, pos = _compose(cols, pos, steps[i])
            axes[:, :, i] = cols[2]
            origins[:, :, i] = pos
            c = np.cos(q[:, i])[:, None]
            s = np.sin(q[:, i])[:, None]
            cols = [c * cols[0] + s * cols[1], c * cols[1] - s * cols[0], cols[2]]
        tip_pos = pos + _combine(cols, tip_local)
        tip_rot_local = self._tip_rotation_aligned
        tip_rot = np.stack([_combine(cols, tip_rot_local[:, j]) for j in range(3)], axis=2)
        if not with_jacobian:
            return JacobianBatch(tip_rot, tip_pos, np.empty(0), np.empty(0))
        linear = cross(axes, tip_pos[:, :, None] - origins, axis=1)
        if self.coupling is not None:
            linear, axes = linear @ self.coupling_matrix, axes @ self.coupling_matrix
        return JacobianBatch(tip_rot, tip_pos, linear, axes)

    @functools.cached_property
    def kernel_arrays(self) -> tuple[np.ndarray, ...]:
        """Contiguous (steps, tip_local, tip_rot_local, lower, upper) for compiled kernels."""
        steps, tip_local = self._aligned_steps
        return tuple(
            np.ascontiguousarray(a, dtype=float)
            for a in (steps, tip_local, self._tip_rotation_aligned, self.lower_rad, self.upper_rad)
        )

    @functools.cached_property
    def kernel_coupling(self) -> np.ndarray:
        """(n_model_joints, 3) rows (driver index, multiplier, offset) for compiled kernels."""
        c = self.couple
        return np.ascontiguousarray(
            np.column_stack([c.source.astype(float), c.multiplier, c.offset_rad])
        )

    @functools.cached_property
    def _tip_rotation_aligned(self) -> np.ndarray:
        """Rotation part of ``B = Q_n M_tip``."""
        q_last = _align_to_z(self.joint_axes[-1])
        return q_last @ self.tip_placement[:3, :3]

    def reach_m(self) -> float:
        """Upper bound of the distance from the first joint origin to the tip."""
        return self._reach

    @functools.cached_property
    def _reach(self) -> float:
        lengths = [np.linalg.norm(p[:3, 3]) for p in self.joint_placements[1:]]
        return float(sum(lengths) + np.linalg.norm(self.tip_placement[:3, 3]))

    def base_origin_in_hand(self) -> np.ndarray:
        """Origin of the first joint in the hand frame (the finger base)."""
        t = self.transform_model_in_hand @ self.joint_placements[0]
        return t[:3, 3]

    def transform_base_in_hand(self) -> np.ndarray:
        """(4, 4) frame of the first joint at q = 0 in the hand frame (finger base frame)."""
        return self.transform_model_in_hand @ self.joint_placements[0]


SMALL_BATCH = 64
"""Up to this many configurations, tip positions come from a compiled loop when numba is
loaded (the online paths); above it, from the vectorised numpy recursion."""


def _align_to_z(axis: np.ndarray) -> np.ndarray:
    """A rotation Q with ``Q @ axis = e_z`` (identity for z, exact permutations for x, y)."""
    a = axis / np.linalg.norm(axis)
    if np.allclose(a, (0.0, 0.0, 1.0), atol=1e-15):
        return np.eye(3)
    if np.allclose(a, (1.0, 0.0, 0.0), atol=1e-15):
        return np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    if np.allclose(a, (0.0, 1.0, 0.0), atol=1e-15):
        return np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, a)
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    return np.vstack([u, v, a])


def _homogeneous(rotation: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation
    return out


def _affine_row(row: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``row[0] x + row[1] y + row[2] z + row[3]``, skipping exact zeros and ones."""
    acc = None
    for coef, arr in ((row[0], x), (row[1], y), (row[2], z)):
        if coef == 0.0:
            continue
        term = arr if coef == 1.0 else (-arr if coef == -1.0 else coef * arr)
        acc = term if acc is None else acc + term
    if acc is None:
        return np.full_like(x, row[3])
    return acc + row[3] if row[3] != 0.0 else acc


def cross(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """Cross product along ``axis`` (length 3), written out with views: ``np.cross`` spends
    most of its time on axis bookkeeping, which dominates small arrays in the IK loop."""
    ax = axis % a.ndim

    def comp(x: np.ndarray, i: int) -> np.ndarray:
        return x[(slice(None),) * ax + (i,)]

    a0, a1, a2 = (comp(a, i) for i in range(3))
    b0, b1, b2 = (comp(b, i) for i in range(3))
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=ax)


def _combine(cols: list[np.ndarray], weights: np.ndarray) -> np.ndarray:
    """``R @ w`` for R given as three (N, 3) columns and a constant (3,) w (zeros skipped)."""
    acc = None
    for col, w in zip(cols, weights):
        if w == 0.0:
            continue
        term = col if w == 1.0 else w * col
        acc = term if acc is None else acc + term
    return acc if acc is not None else np.zeros_like(cols[0])


def _compose(
    cols: list[np.ndarray], pos: np.ndarray, step: np.ndarray
) -> tuple[list[np.ndarray], np.ndarray]:
    """``(R, t) . (A, a) = (R A, t + R a)`` with R as columns and a constant 3x4 step."""
    new_cols = [_combine(cols, step[:, j]) for j in range(3)]
    return new_cols, pos + _combine(cols, step[:, 3])


# --------------------------------------------------------------------------------------------
# Building chains
# --------------------------------------------------------------------------------------------


def _dh_constant(alpha: float, a: float, d: float) -> np.ndarray:
    """``Tz(d) Tx(a) Rx(alpha)``: the constant part of a standard DH transform."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [[1.0, 0.0, 0.0, a], [0.0, ca, -sa, 0.0], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]]
    )


def _se3(matrix: np.ndarray) -> pin.SE3:
    return pin.SE3(np.array(matrix[:3, :3]), np.array(matrix[:3, 3]))


def _build_dh(finger: Finger, chain: DhChain) -> FingerChain:
    model = pin.Model()
    model.name = finger.role
    parent = 0
    placement = np.eye(4)
    for joint, row in zip(finger.joints, chain.rows):
        parent = model.addJoint(
            parent,
            pin.JointModelRZ(),
            _se3(placement),
            joint.name,
            np.array([1e3]),
            np.array([1e3]),
            np.array([joint.lower_rad]),
            np.array([joint.upper_rad]),
        )
        placement = _dh_constant(row.alpha_rad, row.a_m, row.d_m)
    tip_id = model.addFrame(pin.Frame("tip", parent, _se3(placement), pin.FrameType.OP_FRAME))
    return _chain_from_model(
        finger.role, finger.joints, model, tip_id, chain.transform_finger_base_in_hand
    )


def _parser_reason(lines: list[str]) -> str:
    """The parser's first error message, without its source-file location lines."""
    for line in lines:
        text = line.strip()
        if text.startswith("Error:"):
            return text[len("Error:") :].strip()
    return next((x.strip() for x in lines if x.strip() and not x.strip().startswith("at ")), "")


def load_model_file(path: Path) -> pin.Model:
    """The whole Pinocchio model of a URDF or MJCF file (cached; one line for a bad file)."""
    fmt = MODEL_SUFFIXES.get(path.suffix.lower())
    if fmt is None:
        raise KinematicsError(
            f"{path}: model file suffix '{path.suffix}' unknown ({', '.join(MODEL_SUFFIXES)})"
        )
    return _load_full_model(path.resolve(), fmt)


@functools.lru_cache(maxsize=16)
def _load_full_model(path: Path, fmt: str) -> pin.Model:
    lines: list[str] = []
    try:
        with native_stderr(lines):
            if fmt == "urdf":
                model = pin.buildModelFromUrdf(str(path))
            else:
                model = pin.buildModelFromMJCF(str(path))
    except (RuntimeError, ValueError) as exc:
        reason = _parser_reason(lines) or str(exc)
        raise KinematicsError(f"{path}: not a valid {fmt.upper()} model: {reason}") from None
    for line in lines:  # warnings of a model that did load: shown, not swallowed
        if line.strip():
            print(f"hhm: {path.name}: {line.strip()}", file=sys.stderr)
    return model


def _build_model_chain(hand_path: Path, index: int, finger: Finger, chain: ModelChain):
    key = f"fingers[{index}].model"
    full = _load_full_model(chain.model_path, chain.model_format)

    def frame_id(name: str, field: str) -> int:
        if not full.existFrame(name):
            names = ", ".join(f.name for f in full.frames if f.name != "universe")
            raise HandFileError(
                hand_path,
                f"{key}.{field}",
                f"frame '{name}' not in {chain.model_path.name} (frames: {names})",
            )
        return full.getFrameId(name)

    tip_fid = frame_id(chain.tip_frame, "tip_frame")
    tip_joint = full.frames[tip_fid].parentJoint
    base_joint = 0
    if chain.base_frame is not None:
        base_joint = full.frames[frame_id(chain.base_frame, "base_frame")].parentJoint
    path: list[int] = []
    j = tip_joint
    while j != base_joint:
        if j == 0:
            raise HandFileError(
                hand_path,
                f"{key}.base_frame",
                f"'{chain.base_frame}' is not between the model root and '{chain.tip_frame}'",
            )
        path.append(j)
        j = full.parents[j]
    path.reverse()
    if not path:
        raise HandFileError(hand_path, key, f"no joint between the base and '{chain.tip_frame}'")
    joints: list[Joint] = []
    for jid in path:
        jm = full.joints[jid]
        if jm.shortname() not in REVOLUTE_TYPES:
            raise KinematicsError(
                f"{chain.model_path.name}: joint '{full.names[jid]}' is {jm.shortname()}; "
                f"finger chains support revolute joints ({', '.join(REVOLUTE_TYPES)})"
            )
        lo = float(full.lowerPositionLimit[jm.idx_q])
        hi = float(full.upperPositionLimit[jm.idx_q])
        name = full.names[jid]
        if name in chain.limit_overrides_rad:
            o_lo, o_hi = chain.limit_overrides_rad[name]
            if o_lo < lo - 1e-12 or o_hi > hi + 1e-12:
                raise HandFileError(
                    hand_path,
                    f"{key}.limits.{name}",
                    f"may only narrow the model limits [{lo:.4f}, {hi:.4f}] rad",
                )
            lo, hi = o_lo, o_hi
        joints.append(Joint(name=name, lower_rad=lo, upper_rad=hi))
    unknown = set(chain.limit_overrides_rad) - {j.name for j in joints}
    if unknown:
        raise HandFileError(
            hand_path,
            f"{key}.limits.{sorted(unknown)[0]}",
            f"not a joint of this finger (joints: {', '.join(j.name for j in joints)})",
        )

    coupling = _chain_coupling(hand_path, key, chain, joints, full)
    lock = [jid for jid in range(1, full.njoints) if jid not in path]
    q0 = pin.neutral(full)
    reduced = pin.buildReducedModel(full, lock, q0) if lock else full.copy()
    data_full = full.createData()
    pin.framesForwardKinematics(full, data_full, q0)
    model_in_hand = chain.transform_root_in_hand.copy()
    if chain.base_frame is not None:
        base_in_world = data_full.oMf[full.getFrameId(chain.base_frame)].homogeneous
        model_in_hand = model_in_hand @ np.linalg.inv(base_in_world)
    for i, joint in enumerate(joints, start=1):
        jm = reduced.joints[i]
        reduced.lowerPositionLimit[jm.idx_q] = joint.lower_rad
        reduced.upperPositionLimit[jm.idx_q] = joint.upper_rad
    tip_id = reduced.getFrameId(chain.tip_frame)
    if any(chain.tip_offset_m):
        frame = reduced.frames[tip_id]
        frame.placement = frame.placement * pin.SE3(np.eye(3), np.array(chain.tip_offset_m))
        reduced.frames[tip_id] = frame
    return _chain_from_model(finger.role, tuple(joints), reduced, tip_id, model_in_hand, coupling)


@functools.lru_cache(maxsize=16)
def _model_mimics(path: Path, fmt: str) -> dict[str, Mimic]:
    return model_mimics(path, fmt)


def _chain_coupling(
    hand_path: Path, key: str, chain: ModelChain, joints: list[Joint], full: pin.Model
) -> Coupling | None:
    """The chain's coupling: the model's mimics, replaced or completed by the hand file's
    ``couplings``; None when every joint is independent."""
    declared = dict(_model_mimics(chain.model_path, chain.model_format))
    model_joints = [full.names[i] for i in range(1, full.njoints)]
    for follower, (driver, mult, offset) in chain.coupling_overrides.items():
        where = f"{key}.couplings.{follower}"
        if follower not in model_joints:
            raise HandFileError(
                hand_path,
                where,
                f"not a joint of {chain.model_path.name} (joints: {', '.join(model_joints)})",
            )
        if driver not in model_joints:
            raise HandFileError(
                hand_path,
                f"{where}.joint",
                f"'{driver}' is not a joint of "
                f"{chain.model_path.name} (joints: {', '.join(model_joints)})",
            )
        declared[follower] = Mimic(follower, driver, mult, offset, f"hand file {where}")
    label = f"{hand_path.name}: {key} ({chain.model_path.name})"
    out = resolve(joints, declared, model_joints, label)
    return None if out.is_identity else out


def _chain_from_model(
    role: str,
    joints: tuple[Joint, ...],
    model: pin.Model,
    tip_id: int,
    model_in_hand: np.ndarray,
    coupling: Coupling | None = None,
) -> FingerChain:
    """Derive the numpy batch-FK arrays from a serial Pinocchio model (``joints``: all of its
    joints; with a ``coupling``, the chain's independent joints are its drivers)."""
    n = model.njoints - 1
    if n != len(joints):
        raise KinematicsError(f"finger '{role}': model has {n} joints, expected {len(joints)}")
    placements = np.empty((n, 4, 4))
    axes = np.empty((n, 3))
    for i in range(1, model.njoints):
        if model.parents[i] != i - 1:
            raise KinematicsError(f"finger '{role}' is not a serial chain")
        jm = model.joints[i]
        short = jm.shortname()
        if short in _AXIS_OF_TYPE:
            axes[i - 1] = _AXIS_OF_TYPE[short]
        elif short == "JointModelRevoluteUnaligned":
            axes[i - 1] = np.asarray(jm.extract().axis, dtype=float)
        else:
            raise KinematicsError(
                f"finger '{role}': joint '{model.names[i]}' is {short}; "
                f"supported: {', '.join(REVOLUTE_TYPES)}"
            )
        placements[i - 1] = model.jointPlacements[i].homogeneous
    frame = model.frames[tip_id]
    # The tip frame hangs off the last joint (fixed links were merged into its placement).
    if frame.parentJoint != n:
        raise KinematicsError(f"finger '{role}': tip frame is not attached to the last joint")
    return FingerChain(
        role=role,
        joints=coupling.drivers if coupling is not None else joints,
        model=model,
        tip_frame_id=tip_id,
        transform_model_in_hand=np.asarray(model_in_hand, dtype=float),
        joint_placements=placements,
        joint_axes=axes / np.linalg.norm(axes, axis=1, keepdims=True),
        tip_placement=frame.placement.homogeneous,
        coupling=coupling,
    )


def build_finger(hand: Hand, index: int) -> FingerChain:
    """Build the chain of ``hand.fingers[index]``.

    Raises:
        HandFileError: The chain reaches further than :data:`MAX_LENGTH_M` or its base lies
            further than that from the hand frame: a unit mistake, not a hand.
    """
    finger = hand.fingers[index]
    if isinstance(finger.chain, DhChain):
        chain = _build_dh(finger, finger.chain)
        key = f"fingers[{index}].dh"
    else:
        chain = _build_model_chain(hand.path, index, finger, finger.chain)
        key = f"fingers[{index}].model"
    base_m = float(np.linalg.norm(chain.base_origin_in_hand()))
    for what, value in (("reaches", chain.reach_m()), ("has its base", base_m)):
        if not value <= MAX_LENGTH_M:
            raise HandFileError(
                hand.path,
                key,
                f"finger '{finger.role}' {what} {value:.3g} m from its first joint or the hand "
                f"frame, more than any hand ({MAX_LENGTH_M:g} m); check the model's units",
            )
    return with_consistent_tip_frame(chain, finger.planes)


def consistent_tip_axes(chain: FingerChain, planes=None) -> np.ndarray:
    """(3, 3) columns x, y, z, in the hand frame at home, of the finger's tip frame as hhm
    defines it for every finger of every hand (paper sec. III: tip frames "defined in the same
    way" on master and slave):

    - y along the last joint's axis, signed so that turning about +y closes the finger (moves
      the distal link toward the {G} x axis, the closing direction of :func:`home_frame_axes`);
    - z along the distal link (last joint to tip), made orthogonal to y;
    - x = y × z, hence toward the palm side.

    Why: the orientation mapping of eqs. (18)-(19) compares tip rotations across hands. A DH
    table and a URDF put their tip frames however their authors chose (the paradigmatic tips
    flex about tip -y, the UB Hand's about +z), so the same finger motion gave targets that
    disagreed with the slave's own orientation by a median 155 deg. Defined from the
    kinematics, two fingers of the same shape have the same tip frame, whatever the files say.
    """
    home = np.clip(np.zeros(chain.n_joints), chain.lower_rad, chain.upper_rad)
    data = chain.model.createData()
    pin.framesForwardKinematics(chain.model, data, chain.expand(home))
    hand_rot, hand_t = chain.transform_model_in_hand[:3, :3], chain.transform_model_in_hand[:3, 3]
    last = data.oMi[chain.n_model_joints]
    axis = hand_rot @ (last.rotation @ chain.joint_axes[-1])
    origin = hand_rot @ last.translation + hand_t
    tip = hand_rot @ data.oMf[chain.tip_frame_id].translation + hand_t
    y = axis / np.linalg.norm(axis)
    distal = tip - origin
    closing = home_frame_axes(chain, planes)[:, 0]
    if np.cross(y, distal) @ closing < 0.0:
        y = -y
    z = distal - (distal @ y) * y
    length = np.linalg.norm(z)
    if length < 1e-6:
        raise KinematicsError(
            f"finger '{chain.role}': the tip lies on the last joint's axis "
            f"({length * 1e3:.2g} mm from it), so no tip frame can be defined from the finger"
        )
    z /= length
    return np.column_stack([np.cross(y, z), y, z])


def with_consistent_tip_frame(chain: FingerChain, planes=None) -> FingerChain:
    """``chain`` with its tip frame turned (about its own origin: positions do not change) to
    :func:`consistent_tip_axes` at home; every tip rotation hhm computes is then that frame's."""
    rot_now, _ = chain.tip_pose(np.clip(np.zeros(chain.n_joints), chain.lower_rad, chain.upper_rad))
    align = rot_now.T @ consistent_tip_axes(chain, planes)
    placement = chain.tip_placement.copy()
    placement[:3, :3] = placement[:3, :3] @ align
    model = chain.model.copy()
    frame = model.frames[chain.tip_frame_id]
    frame.placement = _se3(placement)
    model.frames[chain.tip_frame_id] = frame
    return dataclasses.replace(chain, model=model, tip_placement=placement)


@dataclass(frozen=True, eq=False)
class HandKinematics:
    """All finger chains of a hand, in role order, and the hand's joint order."""

    hand: Hand
    fingers: tuple[FingerChain, ...]

    @functools.cached_property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(n for f in self.fingers for n in f.joint_names)

    @functools.cached_property
    def model_joint_names(self) -> tuple[str, ...]:
        """Every joint, followers of couplings included (what a robot's controller takes)."""
        return tuple(j.name for f in self.fingers for j in f.couple.joints)

    @property
    def coupled(self) -> bool:
        return any(f.coupling is not None for f in self.fingers)

    def expand(self, q: np.ndarray) -> np.ndarray:
        """(..., len(joint_names)) independent joints -> (..., len(model_joint_names)): the
        followers computed from their drivers, exactly."""
        q = np.asarray(q, dtype=float)
        if not self.coupled:
            return q
        return np.concatenate([f.expand(q[..., self.slices[f.role]]) for f in self.fingers], -1)

    @functools.cached_property
    def lower_rad(self) -> np.ndarray:
        return np.concatenate([f.lower_rad for f in self.fingers])

    @functools.cached_property
    def upper_rad(self) -> np.ndarray:
        return np.concatenate([f.upper_rad for f in self.fingers])

    def finger(self, role: str) -> FingerChain:
        for f in self.fingers:
            if f.role == role:
                return f
        raise KinematicsError(
            f"hand '{self.hand.name}' has no '{role}' (has: {', '.join(self.hand.roles)})"
        )

    @functools.cached_property
    def slices(self) -> dict[str, slice]:
        """Columns of each finger in the hand's joint vector."""
        out: dict[str, slice] = {}
        start = 0
        for f in self.fingers:
            out[f.role] = slice(start, start + f.n_joints)
            start += f.n_joints
        return out


def build_hand(hand: Hand) -> HandKinematics:
    """Build every finger chain of ``hand``."""
    return HandKinematics(hand, tuple(build_finger(hand, i) for i in range(len(hand.fingers))))


def resolve_hand_joints(hand: Hand) -> Hand:
    """Return ``hand`` with the model fingers' joint lists read from their models."""
    fingers = []
    for i, finger in enumerate(hand.fingers):
        if isinstance(finger.chain, ModelChain):
            finger = dataclasses.replace(finger, joints=build_finger(hand, i).joints)
        fingers.append(finger)
    names = [j.name for f in fingers for j in f.joints]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise HandFileError(hand.path, "fingers", f"joint names repeat: {', '.join(dupes)}")
    return dataclasses.replace(hand, fingers=tuple(fingers))


def home_frame_axes(chain: FingerChain, planes=None) -> np.ndarray:
    """(3, 3) columns x, y, z of the finger's {G}-frame axes, in the hand frame (sec. II-C).

    With explicit plane normals (hand file ``planes``): x = frontal normal, y = sagittal normal,
    z = x × y. Otherwise derived from the kinematics at home (q = 0):

    - z: from the finger base (first joint origin) toward the tip at home;
    - x: the direction, orthogonal to z, in which the tip moves when the finger flexes — the
      move from home to the middle of every joint's range (for the seed hands, Allegro and
      Shadow that is flexion toward the palm with abduction near zero), i.e. the palm normal;
    - y = z × x, hence along the flexion axis, and x = y × z.

    Why from motion rather than from a joint axis: joint axis signs differ between hand models
    (DH vs URDF), while "the direction the fingertip closes toward" does not.
    """
    if planes is not None:
        x = planes.frontal_normal
        y = planes.sagittal_normal
        return np.column_stack([x, y, np.cross(x, y)])
    home = np.clip(np.zeros(chain.n_joints), chain.lower_rad, chain.upper_rad)
    mid = 0.5 * (chain.lower_rad + chain.upper_rad)
    tips = chain.tip_positions(np.vstack([home, mid]))
    z = tips[0] - chain.base_origin_in_hand()
    length = np.linalg.norm(z)
    if length < 1e-6:
        raise KinematicsError(
            f"finger '{chain.role}': the tip at home lies on the finger base "
            f"({length * 1e3:.2g} mm away), so the finger axis is undefined; give 'planes'"
        )
    z /= length
    move = tips[1] - tips[0]
    x = move - (move @ z) * z
    norm = np.linalg.norm(x)
    if norm < 1e-9:
        raise KinematicsError(
            f"finger '{chain.role}': cannot derive the frontal plane (the tip does not move "
            "across the finger axis between home and mid-range); give 'planes' in the hand file"
        )
    x /= norm
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def joint_tip_directions(chain: FingerChain, planes=None, fraction: float = 0.5) -> np.ndarray:
    """(n, 3) unit direction in which each joint moves the tip, at ``fraction`` of every range
    (the middle by default), in the finger's {G} frame (x toward the palm, y along the flexion
    axis, z along the finger): what tells a flexion from an abduction across hands, whatever
    the joint order, names or axis signs. Mid-range rather than home: at home a straight
    finger may hide a joint (Allegro's abduction then turns the finger about its own
    length)."""
    mid = chain.lower_rad + fraction * (chain.upper_rad - chain.lower_rad)
    v = home_frame_axes(chain, planes).T @ chain.tip_jacobian(mid)[:3]
    return (v / np.maximum(np.linalg.norm(v, axis=0), 1e-12)).T

"""The online hybrid joint-Cartesian mapping (paper sec. II-B to II-D, Fig. 3).

Per frame and per thumb-finger pair:

1. master fingertip positions by FK;
2. the transition of each tip, ``f_T`` and ``f_F`` (eq. 10: 1 inside H, 0 outside H_s), and
   ``f_TF = min(f_T, f_F)`` (eq. 11);
3. the sigmoid gain ``k = (1 - cos(pi f_TF)) / 2`` (eq. 17);
4. the joint mapping ``S_q_Q`` (eq. 24), clamped to the slave limits, and its slave FK
   ``S_x_Q`` (eqs. 12, 25);
5. the Cartesian targets ``S_p_C = b (T_SG T_MG^-1 M_p - S_g) + S_g`` (eqs. 22-23);
6. the blend in Cartesian space ``S_p_input = (1 - k) S_p_Q + k S_p_C`` (eq. 16);
7. the orientation input ``SM_o = R_SM M_R_o`` (eqs. 18-19), see below;
8. the slave IK of eq. (14), position first (footnote 2, :mod:`hhm_cli.model.ik`).

Where the paper is silent or where following it literally would break a property it claims,
hhm chooses as follows (``docs/mapping.md``):

- **Orientation blend.** Eqs. (18)-(19) switch the orientation input from ``S_o_Q`` to
  ``SM_o`` as soon as k > 0, a jump that the position-first IK turns into a jump of the
  redundant joints. hhm interpolates the rotation instead (slerp from ``S_R_Q`` to
  ``SM_R`` by k). It equals eqs. (18)-(19) at k = 0 and k = 1 and is continuous in between.
- **k = 0**: the output is the joint-mapped configuration itself (clamped to the slave
  limits); no IK runs, so the shape error is exactly zero.
- **The shared thumb**: the thumb follows the pair with the largest k (ties: the lower
  finger, index before middle...), each finger its own pair.
- **Master input outside its limits** is mapped as it is (the FK and the joint map are
  defined everywhere), counted and reported; it is never clamped on the master side.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from hhm_cli.build.artifact import Artifact, read_artifact
from hhm_cli.build.frames import CartesianMap, orientation_map
from hhm_cli.build.hull import RadialTransition, sigmoid_gain
from hhm_cli.errors import ArtifactError, InputDataError
from hhm_cli.mapping.blend import finger_blend, orientation_targets, select_start
from hhm_cli.model.ik import IkWeights, pick_rows, solve
from hhm_cli.model.jointmap import JointMap
from hhm_cli.model.kinematics import FingerChain, HandKinematics, build_hand
from hhm_cli.model.pair_file import PairSpec, load_pair

CODEBOOK = 1 << 14
"""Random in-limit configurations per slave finger whose tips seed the Cartesian IK."""
CODEBOOK_STARTS = 2
"""Codebook starts per Cartesian IK, besides the joint-mapped configuration."""
LIMIT_TOL_RAD = 1e-6
"""Master values within this of a limit are not reported as outside it."""
SELECT_ITERATIONS = 12
"""Iterations of the multi-start phase, which only chooses the basin; the winner is then
solved to the full tolerance."""


@dataclass(frozen=True)
class FrameResult:
    """One mapped frame."""

    q_slave: np.ndarray
    """(m,) slave joints, within the slave limits, in the slave joint order."""
    k: dict[str, float]
    """Gain of eq. (17) per pair (slave finger role)."""
    f: dict[str, float]
    """``f_TF`` of eq. (11) per pair."""
    thumb_pair: str | None
    """The pair the thumb follows (None when every k is 0)."""
    ik_residual_m: dict[str, float]
    """Per slave finger, |tip - target| after IK (0 where k = 0: no IK)."""
    master_out_of_limits: tuple[str, ...]
    """Master joints outside their model limits in this frame (mapped anyway)."""


@dataclass(frozen=True)
class BatchResult:
    """N mapped frames."""

    q_slave: np.ndarray
    """(N, m)."""
    k: np.ndarray
    """(N, P) gains, columns in ``pairs`` order."""
    f: np.ndarray
    """(N, P) ``f_TF``."""
    thumb_pair: np.ndarray
    """(N,) index into ``pairs`` of the pair the thumb follows, -1 for none."""
    ik_residual_m: np.ndarray
    """(N, F) per slave finger (columns in ``fingers`` order)."""
    master_out_of_limits: np.ndarray
    """(N, n) bool."""
    pairs: tuple[str, ...]
    fingers: tuple[str, ...]

    def frame(self, i: int, master_joint_names: tuple[str, ...]) -> FrameResult:
        """Frame i as a :class:`FrameResult`."""
        tp = int(self.thumb_pair[i])
        bad = self.master_out_of_limits[i]
        return FrameResult(
            q_slave=self.q_slave[i].copy(),
            k=dict(zip(self.pairs, self.k[i].tolist())),
            f=dict(zip(self.pairs, self.f[i].tolist())),
            thumb_pair=self.pairs[tp] if tp >= 0 else None,
            ik_residual_m=dict(zip(self.fingers, self.ik_residual_m[i].tolist())),
            master_out_of_limits=(
                tuple(n for n, b in zip(master_joint_names, bad) if b) if bad.any() else ()
            ),
        )


@dataclass(frozen=True, eq=False)
class _PairRuntime:
    finger: str
    master_finger: str
    transition: object
    cartesian: CartesianMap


@dataclass(frozen=True, eq=False)
class _FingerRuntime:
    role: str
    master_role: str
    slave: FingerChain
    master: FingerChain
    slave_cols: slice
    master_cols: slice
    orientation: np.ndarray
    """C of :func:`hhm_cli.build.frames.orientation_map`."""
    pair_index: int
    """Column of the finger's pair in the pair list (-1: no pair); -2 for the thumb."""
    codebook_q: np.ndarray
    """(C, n) in-limit configurations whose tips index the IK starts of the Cartesian solve."""
    codebook_tree: cKDTree


@dataclass
class MappingCounters:
    """What a mapper has seen since it was made: the one count of master frames outside the
    model limits (per joint) and of IK solves that stopped before converging."""

    frames: int = 0
    frames_out_of_limits: int = 0
    ik_not_converged: int = 0
    """Cartesian solves that hit the iteration limit (their result is still within limits)."""
    by_joint: dict[str, int] = field(default_factory=dict)

    def since(self, earlier: MappingCounters) -> MappingCounters:
        """The counts added after ``earlier`` (a copy taken with :func:`copy.deepcopy`)."""
        return MappingCounters(
            frames=self.frames - earlier.frames,
            frames_out_of_limits=self.frames_out_of_limits - earlier.frames_out_of_limits,
            ik_not_converged=self.ik_not_converged - earlier.ik_not_converged,
            by_joint={
                k: v - earlier.by_joint.get(k, 0)
                for k, v in self.by_joint.items()
                if v != earlier.by_joint.get(k, 0)
            },
        )


class HybridMapper:
    """Maps master joint vectors to slave joint vectors with the hybrid mapping.

    Create it with :meth:`from_files` (artifact + pair file) or from loaded objects. ``map``
    handles one frame and warm-starts its IK from the previous frame (a stream); ``map_batch``
    handles N frames at once, vectorised, each warm-started from its joint-mapped
    configuration.
    """

    def __init__(self, artifact: Artifact, pair: PairSpec) -> None:
        self.artifact = artifact
        self.pair = pair
        self.master: HandKinematics = build_hand(pair.master)
        self.slave: HandKinematics = build_hand(pair.slave)
        self.joint_map = JointMap.from_pair(pair, self.master, self.slave)
        params = pair.mapping
        self._weights = IkWeights(
            params.orientation_weight, params.posture_weight, params.priority == "strict"
        )
        self._max_iter = params.max_iterations
        self._tol = params.tolerance_rad
        self._switch = params.orientation == "switch"
        scale = artifact.params.scale
        self._pairs: list[_PairRuntime] = []
        for p in artifact.pairs:
            if params.transition == "rbf":
                transition = p.rbf
            else:
                transition = RadialTransition.fit(p.master.hull, p.master.centroid_m, scale)
            cart = CartesianMap.from_frames(
                p.master.transform_g_in_hand,
                p.slave.transform_g_in_hand,
                p.b,
                p.slave.hull.equations if params.pull_into_slave_hull else None,
            )
            self._pairs.append(_PairRuntime(p.finger, p.master_finger, transition, cart))
        pair_index = {p.finger: j for j, p in enumerate(self._pairs)}
        self._fingers: list[_FingerRuntime] = []
        for role in pair.slave.roles:
            m_role = pair.finger_map[role]
            if role not in artifact.orientation_compensation:
                raise ArtifactError(f"artifact has no R_SM for slave finger '{role}'; rebuild")
            s_chain, m_chain = self.slave.finger(role), self.master.finger(m_role)
            rng = np.random.default_rng(0)
            book = rng.uniform(s_chain.lower_rad, s_chain.upper_rad, (CODEBOOK, s_chain.n_joints))
            self._fingers.append(
                _FingerRuntime(
                    role=role,
                    master_role=m_role,
                    slave=s_chain,
                    master=m_chain,
                    slave_cols=self.slave.slices[role],
                    master_cols=self.master.slices[m_role],
                    orientation=orientation_map(
                        m_chain, s_chain, artifact.orientation_compensation[role]
                    ),
                    pair_index=-2 if role == "thumb" else pair_index.get(role, -1),
                    codebook_q=book,
                    codebook_tree=cKDTree(s_chain.tip_positions(book)),
                )
            )
        self._previous_cartesian: dict[str, np.ndarray] = {}
        self.counters = MappingCounters()
        self._warm_up()

    def _warm_up(self) -> None:
        """Load (or compile) every kernel once now, not in the first frames of a stream."""
        home = np.clip(
            np.zeros(len(self.master_joint_names)), self.master.lower_rad, self.master.upper_rad
        )
        self._map(home[None])
        for fr in self._fingers:
            q = fr.slave.lower_rad[None]
            rot, pos = fr.slave.tip_pose(q[0])
            # a stream frame's kernels: R_map, the blend of one row, the multi-start
            rot_map = orientation_targets(fr.master, fr.orientation, fr.master.lower_rad[None])
            finger_blend(
                fr.slave,
                q,
                rot_map,
                pos[None],
                np.array([0.5]),
                q,
                self._weights,
                2,
                self._tol,
                self._switch,
            )
            select_start(
                fr.slave, fr.codebook_tree.data, fr.codebook_q, pos, rot, q, self._weights, 2
            )

    @classmethod
    def from_files(
        cls, artifact_path: str | Path, pair_file: str | Path | None = None
    ) -> HybridMapper:
        """Load an artifact and its pair file (default: the pair file it was built from),
        refusing a stale artifact."""
        artifact = read_artifact(artifact_path)
        if pair_file is None:
            recorded = [i.path for i in artifact.inputs if i.role == "pair"]
            if not recorded:
                raise ArtifactError(f"{artifact_path}: records no pair file; pass --pair")
            pair_file = recorded[0]
        pair = load_pair(pair_file)
        from hhm_cli.build.artifact import check_fresh

        check_fresh(artifact, pair, str(artifact_path))
        return cls(artifact, pair)

    # ------------------------------------------------------------------ properties

    @property
    def master_joint_names(self) -> tuple[str, ...]:
        return self.master.joint_names

    @property
    def slave_joint_names(self) -> tuple[str, ...]:
        """The slave's independent joints: what the mapping computes (eq. 24's targets)."""
        return self.slave.joint_names

    def output_joint_names(self, actuated_only: bool = False) -> tuple[str, ...]:
        """The joints an output carries: every slave joint, followers of couplings included
        (what the robot's model has), or with ``actuated_only`` the drivers alone."""
        return self.slave.joint_names if actuated_only else self.slave.model_joint_names

    def output_joints(self, q_slave: np.ndarray, actuated_only: bool = False) -> np.ndarray:
        """``q_slave`` rows in :meth:`output_joint_names` order (followers from their drivers,
        exactly: :mod:`hhm_cli.model.coupling`)."""
        return q_slave if actuated_only else self.slave.expand(q_slave)

    @property
    def pair_runtimes(self) -> tuple[_PairRuntime, ...]:
        """Per pair: its transition (eq. 10) and Cartesian map (eqs. 20-23)."""
        return tuple(self._pairs)

    @functools.cached_property
    def pair_fingers(self) -> tuple[str, ...]:
        return tuple(p.finger for p in self._pairs)

    @functools.cached_property
    def _finger_roles(self) -> tuple[str, ...]:
        return tuple(f.role for f in self._fingers)

    def reset(self) -> None:
        """Forget the previous frame (the next ``map`` starts from the joint map)."""
        self._previous_cartesian = {}

    # ------------------------------------------------------------------ mapping

    def map(self, q_master: np.ndarray) -> FrameResult:
        """Map one frame; the Cartesian IK also warm-starts from the previous frame's.

        The same steps as :meth:`map_batch` on one row, written for one row: a frame of a
        1 kHz stream has no time for the batch path's array bookkeeping (the stream/batch
        agreement test holds the two together).
        """
        q = self._check(np.asarray(q_master, dtype=float).reshape(1, -1))
        tips = self._master_tips(q)
        f_pair = np.array([self._pair_f(p, tips)[0] for p in self._pairs])
        out_of_limits = self._count_frame(q[0])
        if not (f_pair > 0.0).any():  # outside every H_s: the joint map itself
            self._previous_cartesian.clear()
            zeros = dict.fromkeys(self.pair_fingers, 0.0)
            return FrameResult(
                q_slave=self.joint_map.apply_clamped(q)[0],
                k=zeros,
                f=dict(zeros),
                thumb_pair=None,
                ik_residual_m=dict.fromkeys(self._finger_roles, 0.0),
                master_out_of_limits=out_of_limits,
            )
        k = sigmoid_gain(f_pair)
        thumb_pair = int(np.argmax(k))  # ties: the lower finger
        q_joint = self.joint_map.apply_clamped(q)
        q_out = q_joint[0].copy()
        residual = dict.fromkeys(self._finger_roles, 0.0)
        thumb_miss = np.zeros((1, 3))
        for fr in self._fingers:
            pair = thumb_pair if fr.pair_index == -2 else fr.pair_index
            gain = k[pair] if pair >= 0 else 0.0
            if gain <= 0.0:
                self._previous_cartesian.pop(fr.role, None)
                continue
            pos_c = self._pairs[pair].cartesian.apply(tips[fr.master_role])
            if fr.pair_index >= 0 and thumb_pair == fr.pair_index:
                pos_c = pos_c + thumb_miss  # the thumb's miss moves the finger it pinches with
            solved = self._solve_finger(
                fr, q_joint[:, fr.slave_cols], q[:, fr.master_cols], pos_c, k[pair : pair + 1], True
            )
            miss = solved.reached_m - solved.target_m
            if fr.pair_index == -2:
                thumb_miss = miss
            q_out[fr.slave_cols] = solved.q[0]
            residual[fr.role] = float(np.sqrt(miss[0] @ miss[0]))
        if not np.isfinite(q_out).all():  # a bug, never a user error: fail loudly
            raise FloatingPointError("the mapping produced a non-finite slave joint")
        return FrameResult(
            q_slave=q_out,
            k=dict(zip(self.pair_fingers, k.tolist())),
            f=dict(zip(self.pair_fingers, f_pair.tolist())),
            thumb_pair=self.pair_fingers[thumb_pair],
            ik_residual_m=residual,
            master_out_of_limits=out_of_limits,
        )

    def _master_tips(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """(N, 3) master fingertip positions per role (FK, the first step of every frame)."""
        return {
            f.role: f.tip_positions(q[:, self.master.slices[f.role]]) for f in self.master.fingers
        }

    @staticmethod
    def _pair_f(pair: _PairRuntime, tips: dict[str, np.ndarray]) -> np.ndarray:
        """(N,) ``f_TF = min(f_T, f_F)`` of eqs. (10)-(11), both tips in one evaluation."""
        n = len(tips["thumb"])
        both = pair.transition.value(np.concatenate((tips["thumb"], tips[pair.master_finger])))
        return np.minimum(both[:n], both[n:])

    def _outside_limits(self, q: np.ndarray) -> np.ndarray:
        """Master joints outside their model limits (bool, q's shape). 1e-6 rad: far below
        any sensor, above the rounding noise in recorded files (the reference key poses
        carry -1e-8 rad on thumb_4)."""
        return (q < self.master.lower_rad - LIMIT_TOL_RAD) | (
            q > self.master.upper_rad + LIMIT_TOL_RAD
        )

    def _count_frame(self, row: np.ndarray) -> tuple[str, ...]:
        """Count one frame and return the master joints outside their model limits."""
        bad = self._outside_limits(row)
        c = self.counters
        c.frames += 1
        if not bad.any():
            return ()
        out_of_limits = tuple(n for n, b in zip(self.master_joint_names, bad) if b)
        c.frames_out_of_limits += 1
        for n in out_of_limits:
            c.by_joint[n] = c.by_joint.get(n, 0) + 1
        return out_of_limits

    def _solve_finger(self, fr, qs_joint, qm, pos_c, gain, stream: bool):
        """R_map (eqs. 18-19), q_C's start, then q_C and the blend of eq. (16), compiled
        (:mod:`hhm_cli.mapping.blend`); counts the solves that did not converge."""
        rot_map = orientation_targets(fr.master, fr.orientation, qm)
        start = self._cartesian_start(fr, pos_c, rot_map, qs_joint, stream)
        solved = finger_blend(
            fr.slave,
            qs_joint,
            rot_map,
            pos_c,
            gain,
            start,
            self._weights,
            self._max_iter,
            self._tol,
            self._switch,
        )
        self.counters.ik_not_converged += solved.not_converged
        if stream:
            self._previous_cartesian[fr.role] = solved.q_cartesian[-1]
        return solved

    def map_batch(self, q_master: np.ndarray) -> BatchResult:
        """Map N frames at once; each frame's IK starts from its joint-mapped configuration."""
        q = self._check(np.atleast_2d(np.asarray(q_master, dtype=float)))
        result = self._map(q)
        self._count(result)
        return result

    def _check(self, q: np.ndarray) -> np.ndarray:
        n = len(self.master_joint_names)
        if q.shape[1] != n:
            raise InputDataError(f"expected {n} master joints, got {q.shape[1]}")
        if not np.isfinite(q).all():
            row, col = np.argwhere(~np.isfinite(q))[0]
            raise InputDataError(
                f"frame {row}: master joint '{self.master_joint_names[col]}' is {q[row, col]}"
            )
        return q

    def _count(self, result: BatchResult) -> None:
        c = self.counters
        c.frames += len(result.q_slave)
        bad = result.master_out_of_limits
        if not bad.any():
            return
        c.frames_out_of_limits += int(bad.any(axis=1).sum())
        for j in np.flatnonzero(bad.any(axis=0)):
            name = self.master_joint_names[j]
            c.by_joint[name] = c.by_joint.get(name, 0) + int(
                result.master_out_of_limits[:, j].sum()
            )

    def _cartesian_start(
        self,
        fr: _FingerRuntime,
        target_p: np.ndarray,
        target_r: np.ndarray,
        q_joint: np.ndarray,
        stream: bool,
    ) -> np.ndarray:
        """Where q_C's solve starts: a function of the frame (batch) or the track (stream).

        Multi-start: from the joint-mapped configuration and from the codebook configurations
        whose tips are nearest to the target; the start whose cost is lowest after a short
        solve wins (ties: the first). The posture term toward the joint-mapped configuration
        resolves the finger's redundancy, so the minima are distinct and the choice does not
        flip from frame to frame.

        Why multi-start: the joint map may leave the slave in a basin from which the target
        cannot be reached (the seed pair's thumb map drives thumb_2 to the far limit), so a
        local IK from it alone would not close the pinch. In a stream the previous frame's
        q_C, when there is one, is the only start: the solution is tracked.
        """
        previous = self._previous_cartesian.get(fr.role) if stream else None
        if previous is not None:
            return previous[None]
        n_rows = len(target_p)
        if n_rows == 1:  # a stream entering a hull: the same rule, compiled
            return select_start(
                fr.slave,
                fr.codebook_tree.data,
                fr.codebook_q,
                target_p,
                target_r,
                q_joint,
                self._weights,
                SELECT_ITERATIONS,
            )[None]
        _, near = fr.codebook_tree.query(target_p, k=CODEBOOK_STARTS)
        starts = [q_joint] + [fr.codebook_q[near[:, j]] for j in range(CODEBOOK_STARTS)]
        n_starts = len(starts)
        coarse = solve(
            fr.slave,
            np.tile(target_p, (n_starts, 1)),
            np.concatenate(starts),
            target_rotation=np.tile(target_r, (n_starts, 1, 1)),
            q_reference=np.tile(q_joint, (n_starts, 1)),
            weights=self._weights,
            max_iterations=SELECT_ITERATIONS,
            tolerance_rad=1e-7,
        )
        err = coarse.position_error_m.reshape(n_starts, n_rows)
        cost = coarse.cost.reshape(n_starts, n_rows)
        best = pick_rows(err, cost, self._weights.strict)
        return coarse.q.reshape(n_starts, n_rows, -1)[best, np.arange(n_rows)]

    def _map(self, q_m: np.ndarray) -> BatchResult:
        """The batch path: every step on all N rows at once."""
        n_frames = q_m.shape[0]
        out_of_limits = self._outside_limits(q_m)

        # Master fingertip positions (FK) and the gains of eqs. (10), (11), (17).
        master_tips = self._master_tips(q_m)
        n_pairs = len(self._pairs)
        f_pair = np.zeros((n_frames, n_pairs))
        for j, p in enumerate(self._pairs):
            f_pair[:, j] = self._pair_f(p, master_tips)
        k = sigmoid_gain(f_pair)
        if n_pairs:
            thumb_pair = np.argmax(k, axis=1)
            k_thumb = k[np.arange(n_frames), thumb_pair]
            thumb_pair = np.where(k_thumb > 0.0, thumb_pair, -1)
        else:
            thumb_pair = np.full(n_frames, -1)
            k_thumb = np.zeros(n_frames)

        # Joint mapping (eq. 24), clamped into the slave limits: the output where k = 0.
        q_joint = self.joint_map.apply_clamped(q_m)
        q_out = q_joint.copy()
        residual = np.zeros((n_frames, len(self._fingers)))
        thumb_miss = np.zeros((n_frames, 3))  # slave thumb tip minus its target
        any_gain = bool(n_pairs) and bool((k > 0.0).any())
        for col, fr in enumerate(self._fingers if any_gain else ()):
            if fr.pair_index == -2:
                gain = k_thumb
            elif fr.pair_index >= 0:
                gain = k[:, fr.pair_index]
            else:
                continue
            rows = np.flatnonzero(gain > 0.0)
            if rows.size == 0:
                continue
            g = gain[rows]
            qs_joint = q_joint[rows, fr.slave_cols]
            # Cartesian targets (eqs. 22-23) through the pair the finger (thumb) follows.
            master_tip = master_tips[fr.master_role][rows]
            if fr.pair_index == -2:
                pos_c = np.empty((rows.size, 3))
                for j in np.unique(thumb_pair[rows]):
                    sel = thumb_pair[rows] == j
                    pos_c[sel] = self._pairs[j].cartesian.apply(master_tip[sel])
            else:
                pos_c = self._pairs[fr.pair_index].cartesian.apply(master_tip)
            if fr.pair_index >= 0:
                # The thumb's miss moves the finger it pinches with, so tips still meet.
                follows = thumb_pair[rows] == fr.pair_index
                if follows.any():
                    pos_c = pos_c + follows[:, None] * thumb_miss[rows]
            solved = self._solve_finger(fr, qs_joint, q_m[rows, fr.master_cols], pos_c, g, False)
            q_fin, target_p, reached = solved.q, solved.target_m, solved.reached_m
            if fr.pair_index == -2:
                thumb_miss[rows] = reached - target_p
            q_out[rows, fr.slave_cols] = q_fin
            residual[rows, col] = np.linalg.norm(reached - target_p, axis=1)
        if not np.isfinite(q_out).all():  # a bug, never a user error: fail loudly
            raise FloatingPointError("the mapping produced a non-finite slave joint")
        return BatchResult(
            q_slave=q_out,
            k=k,
            f=f_pair,
            thumb_pair=thumb_pair,
            ik_residual_m=residual,
            master_out_of_limits=out_of_limits,
            pairs=self.pair_fingers,
            fingers=self._finger_roles,
        )


@dataclass(frozen=True)
class OrientationMismatch:
    """How far the orientation input of eqs. (18)-(19) is from what the joint map itself
    gives, per slave finger, over random master configurations (rad): zero for a finger the
    joint map copies exactly (same shape, whatever its files' frame conventions)."""

    median_rad: dict[str, float]
    max_rad: dict[str, float]
    samples: int


def orientation_mismatch(
    mapper: HybridMapper, samples: int = 1000, seed: int = 0
) -> OrientationMismatch:
    """For master configurations drawn uniformly within the limits (seeded): the angle
    between ``R_map`` (the mapped master tip rotation) and the slave's own tip rotation at the
    joint-mapped configuration, per slave finger."""
    rng = np.random.default_rng(seed)
    q_m = rng.uniform(
        mapper.master.lower_rad, mapper.master.upper_rad, (samples, len(mapper.master.lower_rad))
    )
    q_s = mapper.joint_map.apply_clamped(q_m)
    median, worst = {}, {}
    for fr in mapper._fingers:
        target = orientation_targets(fr.master, fr.orientation, q_m[:, fr.master_cols])
        own = fr.slave.tip_poses(q_s[:, fr.slave_cols]).rotation
        rel = np.einsum("nji,njk->nik", target, own)
        cos = np.clip(0.5 * (np.trace(rel, axis1=1, axis2=2) - 1.0), -1.0, 1.0)
        angle = np.arccos(cos)
        median[fr.role] = float(np.median(angle))
        worst[fr.role] = float(angle.max())
    return OrientationMismatch(median, worst, samples)


def inspect_orientation(
    artifact_path: str | Path, samples: int = 1000
) -> tuple[OrientationMismatch | None, str]:
    """:func:`orientation_mismatch` of an artifact with the pair file it was built from, or
    None and why not (the recorded pair file is gone or has changed since the build)."""
    from hhm_cli.errors import StaleArtifactError

    artifact = read_artifact(artifact_path)
    recorded = [i.path for i in artifact.inputs if i.role == "pair"]
    if not recorded or not Path(recorded[0]).is_file():
        return None, f"the pair file it was built from ({', '.join(recorded) or 'none'}) is gone"
    try:
        mapper = HybridMapper.from_files(artifact_path)
    except StaleArtifactError as exc:
        return None, str(exc)
    return orientation_mismatch(mapper, samples), ""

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

from hhm_cli.build.artifact import Artifact, read_artifact
from hhm_cli.build.frames import CartesianMap, orientation_map
from hhm_cli.build.hull import RadialTransition
from hhm_cli.errors import ArtifactError, InputDataError
from hhm_cli.fitting.contact import ContactRegion
from hhm_cli.mapping import pipeline
from hhm_cli.mapping.blend import orientation_targets
from hhm_cli.mapping.pipeline import FingerRuntime, PairRuntime
from hhm_cli.model.ik import IkWeights
from hhm_cli.model.jointmap import JointMap
from hhm_cli.model.kinematics import HandKinematics, build_hand
from hhm_cli.model.pair_file import PairSpec, load_pair

CODEBOOK = 1 << 14
"""Random in-limit configurations per slave finger whose tips seed the Cartesian IK."""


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


@dataclass
class MappingCounters:
    """What a mapper has seen since it was made: the one count of master frames outside the
    model limits (per joint) and of IK solves that stopped before converging."""

    frames: int = 0
    frames_out_of_limits: int = 0
    ik_not_converged: int = 0
    """Cartesian solves that hit the iteration limit (their result is still within limits)."""
    by_joint: dict[str, int] = field(default_factory=dict)

    def record(self, out_of_limits: tuple[str, ...]) -> None:
        """Count one frame whose master joints ``out_of_limits`` were outside the limits
        (given so, or, for keypoint input, asked for by the keypoints and fitted at them)."""
        if out_of_limits:
            self.frames_out_of_limits += 1
            for n in out_of_limits:
                self.by_joint[n] = self.by_joint.get(n, 0) + 1

    def record_fitted(self, excursions: tuple[str, ...], counted: tuple[str, ...]) -> None:
        """For keypoint input: a frame's fit ``excursions`` (joints held at a limit the
        keypoints push past, or fitted past a model limit within a person's range), of which
        mapping the frame ``counted`` some already (its joints beyond the limits): each frame
        and joint is counted once."""
        extra = tuple(n for n in excursions if n not in counted)
        if not extra:
            return
        if not counted:
            self.frames_out_of_limits += 1
        for n in extra:
            self.by_joint[n] = self.by_joint.get(n, 0) + 1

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
    handles N frames of a motion the same way, in chunks on all cores. Both are one compiled
    call per frame (:mod:`hhm_cli.mapping.pipeline`).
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
        self._pairs: list[PairRuntime] = []
        for p in artifact.pairs:
            if params.transition == "rbf":
                transition = p.rbf
            else:
                transition = RadialTransition.fit(
                    p.master.hull, p.master.centroid_m, artifact.params.scale_of(p.finger)
                )
            cart = CartesianMap.from_frames(
                p.master.transform_g_in_hand,
                p.slave.transform_g_in_hand,
                p.b,
                p.slave.hull if params.pull_into_slave_hull else None,
                keep_separation=params.separation == "kept",
            )
            self._pairs.append(PairRuntime(p.finger, p.master_finger, transition, cart))
        pair_index = {p.finger: j for j, p in enumerate(self._pairs)}
        self._fingers: list[FingerRuntime] = []
        for role in pair.slave.roles:
            m_role = pair.finger_map[role]
            if role not in artifact.orientation_compensation:
                raise ArtifactError(f"artifact has no R_SM for slave finger '{role}'; rebuild")
            s_chain, m_chain = self.slave.finger(role), self.master.finger(m_role)
            rng = np.random.default_rng(0)
            book = rng.uniform(s_chain.lower_rad, s_chain.upper_rad, (CODEBOOK, s_chain.n_joints))
            self._fingers.append(
                FingerRuntime(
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
                    codebook_tips_m=s_chain.tip_positions(book),
                )
            )
        self.counters = MappingCounters()
        self._pack()
        settings = (self._weights, self._max_iter, self._tol, self._switch)
        rounds = params.pinch_rounds
        thumb_w = params.thumb_orientation_weight
        joint = params.pinch_closure == "joint"
        self._params_track = pipeline.kernel_params(*settings, True, rounds, thumb_w, joint)
        self._params_independent = pipeline.kernel_params(*settings, False, rounds, thumb_w, joint)
        self._state = pipeline.new_state(self._packed)
        self._row_out = pipeline.new_outputs(self._packed, 1)
        self._warm_up()

    def _pack(self) -> None:
        """(Re)flatten the pair and finger runtimes into the compiled pipeline's arrays."""
        self._packed = pipeline.pack(
            self.master, self.slave, self.joint_map, self._pairs, self._fingers
        )

    def _warm_up(self) -> None:
        """Load (or compile) every kernel once now, not in the first frames of a stream."""
        home = np.clip(
            np.zeros(len(self.master_joint_names)), self.master.lower_rad, self.master.upper_rad
        )
        for params in (self._params_track, self._params_independent):
            out = pipeline.new_outputs(self._packed, 1)
            pipeline.map_range(
                0, 1, *self._kernel_data(params), home[None], pipeline.new_state(self._packed), out
            )

    def _kernel_data(self, params: tuple) -> tuple:
        return self._packed.ints, self._packed.floats, params

    @classmethod
    def from_files(
        cls,
        artifact_path: str | Path,
        pair_file: str | Path | None = None,
        master_file: str | Path | None = None,
    ) -> HybridMapper:
        """Load an artifact and its pair file (default: the pair file it was built from) with
        its master (default: the master hand file it was built from, which is the pair's own
        unless the build was given another), refusing a stale artifact."""
        artifact = read_artifact(artifact_path)
        if pair_file is None:
            pair_file = _recorded_file(artifact, "pair")
            if pair_file is None:
                raise ArtifactError(
                    f"{artifact_path}: the pair file it was built from is not where it was, nor "
                    "shipped in hands/; pass --pair"
                )
        if master_file is None:
            master_file = _recorded_file(artifact, "master")
        pair = load_pair(pair_file, master=master_file)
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

    def master_contact_regions(self) -> dict[str, ContactRegion]:
        """Per master finger, where its tip and the master thumb's can touch: its pair's
        master hull H and centroid (eqs. 7-8), for the keypoint fit to keep a person's
        contact inside (:class:`hhm_cli.fitting.contact.ContactRegion`)."""
        scale = self.artifact.params.scale_of
        return {
            p.master_finger: ContactRegion(
                RadialTransition.fit(p.master.hull, p.master.centroid_m, scale(p.finger))
            )
            for p in self.artifact.pairs
        }

    @property
    def pair_runtimes(self) -> tuple[PairRuntime, ...]:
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
        self._state[1][:] = 0

    # ------------------------------------------------------------------ mapping

    def map(self, q_master: np.ndarray) -> FrameResult:
        """Map one frame; the Cartesian IK also warm-starts from the previous frame's.

        One compiled call (:mod:`hhm_cli.mapping.pipeline`) with this mapper's preallocated
        one-row outputs: a frame of a 1 kHz stream touches Python once.
        """
        q = np.asarray(q_master, dtype=float)
        if q.shape != (len(self.master_joint_names),):
            q = q.reshape(-1)
            self._check_width(q.shape[0])
        out = self._row_out
        pipeline.map_range(0, 1, *self._kernel_data(self._params_track), q[None], self._state, out)
        q_out, k, f, thumb, residual, bad, failures, bad_input = out
        if bad_input[0] >= 0:
            j = int(bad_input[0])
            raise InputDataError(f"frame 0: master joint '{self.master_joint_names[j]}' is {q[j]}")
        self._check_finite(q_out)
        c = self.counters
        c.frames += 1
        c.ik_not_converged += int(failures[0])
        out_of_limits: tuple[str, ...] = ()
        if bad[0].any():
            out_of_limits = tuple(n for n, b in zip(self.master_joint_names, bad[0]) if b)
            c.record(out_of_limits)
        tp = int(thumb[0])
        return FrameResult(
            q_slave=q_out[0].copy(),
            k=dict(zip(self.pair_fingers, k[0].tolist())),
            f=dict(zip(self.pair_fingers, f[0].tolist())),
            thumb_pair=self.pair_fingers[tp] if tp >= 0 else None,
            ik_residual_m=dict(zip(self._finger_roles, residual[0].tolist())),
            master_out_of_limits=out_of_limits,
        )

    def map_batch(self, q_master: np.ndarray, independent: bool = False) -> BatchResult:
        """Map N frames at once, on all cores.

        The rows are a motion: each finger's Cartesian IK starts from its q_C of the previous
        row while it stays in a band, as :meth:`map` does, inside chunks of
        :data:`hhm_cli.mapping.pipeline.TRACK_CHUNK` rows that each start afresh (so the answer
        does not depend on the number of cores). ``independent=True`` starts every row afresh
        (the multi-start of :mod:`hhm_cli.mapping.pipeline`), for rows that are not a motion.
        """
        q = np.ascontiguousarray(np.atleast_2d(np.asarray(q_master, dtype=float)))
        self._check_width(q.shape[1])
        out = pipeline.new_outputs(self._packed, len(q))
        params = self._params_independent if independent else self._params_track
        pipeline.map_batch(self._packed, params, q, out)
        q_out, k, f, thumb, residual, bad, failures, bad_input = out
        if (bad_input >= 0).any():
            row = int(np.flatnonzero(bad_input >= 0)[0])
            j = int(bad_input[row])
            raise InputDataError(
                f"frame {row}: master joint '{self.master_joint_names[j]}' is {q[row, j]}"
            )
        self._check_finite(q_out)
        result = BatchResult(
            q_slave=q_out,
            k=k,
            f=f,
            thumb_pair=thumb,
            ik_residual_m=residual,
            master_out_of_limits=bad,
            pairs=self.pair_fingers,
            fingers=self._finger_roles,
        )
        self._count(result)
        self.counters.ik_not_converged += int(failures.sum())
        return result

    def _check_width(self, width: int) -> None:
        n = len(self.master_joint_names)
        if width != n:
            raise InputDataError(f"expected {n} master joints, got {width}")

    @staticmethod
    def _check_finite(q_out: np.ndarray) -> None:
        if not np.isfinite(q_out).all():  # a bug, never a user error: fail loudly
            raise FloatingPointError("the mapping produced a non-finite slave joint")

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


def _recorded_file(artifact: Artifact, role: str) -> Path | None:
    """The input file of ``role`` an artifact was built from: where it was, or, where that
    checkout has moved or gone, the shipped file of that name with the same content (an
    artifact is keyed on its inputs' content, not their paths, so a copied checkout, or a
    cache shared between clones, keeps its artifacts). None where neither is there."""
    from hhm_cli.model.hand_file import HANDS_DIR, file_sha256

    for item in artifact.inputs:
        if item.role != role:
            continue
        path = Path(item.path)
        if path.is_file():
            return path
        shipped = HANDS_DIR / path.name
        if shipped.is_file() and file_sha256(shipped) == item.sha256:
            return shipped
        return None
    return None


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

"""How the mapping does on generated pinch motions: the bounds of docs/mapping.md measured.

For each motion (rest -> a random reachable master pinch -> rest, :func:`pinch_motion`):

- the slave thumb-finger tip distance at the contact row (Pinocchio FK of the output, not the
  mapper's own kinematics path);
- the largest slave joint step of any frame over the largest master joint step of that frame,
  per slave finger (thumb included): the smoothness bound;
- the largest change of any gain k between frames;
- optionally (``floor=True``, single pinches), the least step ratio any mapping, and the
  paper's hybrid, could have on the motion given its band (:mod:`hhm_cli.evaluation.step_floor`).

The seeds say which motions were measured; docs/mapping.md says which seeds (if any) chose a
parameter, so that a bound is judged on motions it was not tuned on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hhm_cli.errors import HhmError
from hhm_cli.evaluation.motion import Motion, pinch_motion
from hhm_cli.evaluation.step_floor import REACH_SLACK_M, STEP_FLOOR_RAD, MotionFloor, motion_floor
from hhm_cli.mapping.mapper import HybridMapper


@dataclass(frozen=True)
class PinchOutcome:
    """One generated pinch motion, mapped."""

    seed: int
    finger: str
    """The master finger the thumb pinches (the slave pair follows the finger map); a tripod
    or two pinches name both, ``index+middle``."""
    gap_mm: float
    """Slave thumb-finger tip distance at the contact row; with two fingers (a tripod), the
    one that differs more from the master's."""
    master_gap_mm: float
    """The master's at the same row and finger (0.01 mm at most for a pinch; half the two
    finger tips' distance for a tripod)."""
    step_ratio: dict[str, float]
    """Per slave finger: largest (slave step / master step) over the frames."""
    max_gain_step: float
    """Largest |k(t+1) - k(t)| over frames and pairs."""
    floor: MotionFloor | None = None
    """The step floors of the motion, when asked for."""

    @property
    def worst_step_ratio(self) -> float:
        return max(self.step_ratio.values())


def slave_finger_of(mapper: HybridMapper, master_finger: str) -> str | None:
    """The slave finger that follows ``master_finger`` (None if no slave finger does)."""
    for s_role, m_role in mapper.pair.finger_map.items():
        if m_role == master_finger and s_role != "thumb":
            return s_role
    return None


def evaluate_motion(
    mapper: HybridMapper,
    motion: Motion,
    seed: int,
    floor: bool = False,
    reach_slack_m: float = REACH_SLACK_M,
) -> PinchOutcome:
    """Map ``motion`` in one batch and measure it (see the module docstring)."""
    result = mapper.map_batch(motion.q)
    row = motion.contact_rows[0]
    touching = motion.fingers_at(0)

    def gap_mm(kin, q: np.ndarray, finger: str) -> float:
        def tip(role: str) -> np.ndarray:
            return kin.finger(role).tip_pose(q[kin.slices[role]])[1]

        return float(np.linalg.norm(tip("thumb") - tip(finger)) * 1e3)

    gaps = []
    for finger in touching:
        slave_finger = slave_finger_of(mapper, finger)
        if slave_finger is None:
            raise HhmError(f"no slave finger follows master '{finger}': no pinch gap to measure")
        slave = gap_mm(mapper.slave, result.q_slave[row], slave_finger)
        gaps.append((slave, gap_mm(mapper.master, motion.q[row], finger)))
    gap, master_gap = max(gaps, key=lambda g: abs(g[0] - g[1]))
    master_step = np.abs(np.diff(motion.q, axis=0)).max(axis=1)
    moving = master_step > STEP_FLOOR_RAD
    slave_step = np.abs(np.diff(result.q_slave, axis=0))
    ratio = {
        role: float((slave_step[moving][:, cols].max(axis=1) / master_step[moving]).max())
        for role, cols in mapper.slave.slices.items()
    }
    gain_step = float(np.abs(np.diff(result.k, axis=0)).max()) if result.k.size else 0.0
    floors = None
    if floor:
        finger = slave_finger_of(mapper, touching[0])
        floors = motion_floor(mapper, motion, finger, result, reach_slack_m=reach_slack_m)
    return PinchOutcome(seed, "+".join(touching), gap, master_gap, ratio, gain_step, floors)


def draw_pinches(
    mapper: HybridMapper,
    seeds: list[int],
    finger: str | None = None,
    frames: int = 401,
    kind: str = "pinch",
) -> list[Motion]:
    """One generated pinch motion per seed (``numpy.random.default_rng(seed)``); ``kind`` as
    :data:`hhm_cli.evaluation.motion.PINCH_KINDS`. Pinches are drawn only with the master
    fingers of the artifact's pairs: a finger the slave lacks, or whose pair was left out (its
    tips cannot meet), has no pinch to close. Why apart from :func:`evaluate_pinches`: the
    drawing (bounded least squares from random starts, about a second a motion) costs far more
    than the mapping, so comparing mappings of one pair on the same motions draws them once."""
    paired = tuple(p.master_finger for p in mapper.pair_runtimes)
    return [
        pinch_motion(
            mapper.master, np.random.default_rng(seed), finger, frames, fingers=paired, kind=kind
        )
        for seed in seeds
    ]


def evaluate_pinches(
    mapper: HybridMapper,
    seeds: list[int],
    finger: str | None = None,
    frames: int = 401,
    kind: str = "pinch",
    floor: bool = False,
    reach_slack_m: float = REACH_SLACK_M,
    motions: list[Motion] | None = None,
) -> list[PinchOutcome]:
    """The motions of :func:`draw_pinches` (or ``motions``, drawn by it for these seeds and
    a pair with the same master and pairs), mapped and measured. ``floor`` adds each motion's
    step floors (a few seconds a motion)."""
    if motions is None:
        motions = draw_pinches(mapper, seeds, finger, frames, kind)
    elif len(motions) != len(seeds):
        raise HhmError(
            f"{len(motions)} motions for {len(seeds)} seeds "
            "(one motion per seed, as draw_pinches gives)"
        )
    return [
        evaluate_motion(mapper, motion, seed, floor, reach_slack_m)
        for seed, motion in zip(seeds, motions)
    ]

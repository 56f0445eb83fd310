"""The least step ratio a mapping *could* have on a pinch motion, given the band.

The smoothness bound (docs/mapping.md) asks that no slave joint move more than R times the
largest master joint step of its frame. Two facts pin the slave down at two rows of a
generated pinch (:func:`hhm_cli.evaluation.motion.pinch_motion`):

- at the last row before the contact where every gain k is 0 (the band's edge, row ``a``),
  the output is the joint map, eq. (16) with k = 0;
- **any mapping** that closes the pinch has the slave thumb and finger tips within a gap at
  the contact row ``c``; **the paper's hybrid** has, at the first row ``e`` where the pair's
  k is 1 (the master tips inside H), each tip at its Cartesian target of eqs. (22)-(23), or at
  the nearest point it can reach.

Between two such rows a mapping that obeys R moves each joint by at most R times the master's
travel ``sum_t max_j |dq_master|``. So ``R >= d / travel``, where ``d`` is the smallest
largest-joint distance from the joint map at ``a`` to a configuration that satisfies the
second fact: a floor that no IK, blend or rule can go under, only the band (s, the margin)
and the joint map can move it. The same holds on the way out (the first row after the
contact with every k = 0). The thumb's and the finger's floors are reported apart: the
finger's does not depend on the thumb map at all.

``d`` is found by bisection on the half-width of a box about the joint map (within the slave
limits); each box is searched by bounded least squares from :data:`STARTS` starts. A search
that missed a feasible point would overstate the floor; ``tests/test_step_floor.py`` checks
the boxes just inside ``d`` with a global optimiser (differential evolution) as well.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hhm_cli.errors import HhmError
from hhm_cli.evaluation.motion import Motion
from hhm_cli.mapping.mapper import BatchResult, HybridMapper

GAP_M = 0.5e-3
"""The contact gap of the generated-pinch bound (issue 12: at most 0.5 mm)."""
STEP_FLOOR_RAD = 1e-9
"""Frames whose master moves less than this are not counted in the step ratio
(:mod:`hhm_cli.evaluation.pinches`), so no floor holds across one."""
REACH_SLACK_M = 0.1e-3
"""How far past the nearest reachable point of an unreachable target a tip may be and still
count as "at its target" for the paper's floor."""
BISECTIONS = 12
"""Halvings of the box half-width: about 1e-3 rad of resolution on the slave's ranges."""
STARTS = 12
"""Starts of the bounded least squares in each box: the clamped joint map, the box's centre,
and random points in the box."""

Residual = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class SideFloor:
    """One side of the contact (the approach or the departure) for one kind of floor."""

    edge_row: int
    """The row of the band's edge with every k = 0 (-1: the motion has none on this side)."""
    target_row: int
    """The row the slave is pinned at: the contact (any mapping) or the first row with k = 1
    (the paper's)."""
    distance_rad: dict[str, float]
    """Per slave finger (the thumb and the pinching finger): the smallest largest-joint
    distance from the joint map at ``edge_row`` to where that finger has to be at
    ``target_row``; for ``any mapping`` one entry, ``pair``, of both together; inf: nowhere
    within the slave limits."""
    master_travel_rad: float
    """``sum_t max_j |q_master[t+1] - q_master[t]|`` between the two rows."""

    @property
    def ratios(self) -> dict[str, float]:
        """Per entry of ``distance_rad``: the least largest step ratio any mapping of this
        kind can have on this side."""
        if self.edge_row < 0:
            return {role: 0.0 for role in self.distance_rad}
        return {role: d / self.master_travel_rad for role, d in self.distance_rad.items()}

    @property
    def ratio(self) -> float:
        return max(self.ratios.values(), default=0.0)


@dataclass(frozen=True)
class MotionFloor:
    """The floors of one pinch motion (module docstring)."""

    finger: str
    """The slave finger that pinches the thumb."""
    any_mapping: tuple[SideFloor, SideFloor]
    """Approach and departure: the slave tips within :data:`GAP_M` at the contact."""
    paper: tuple[SideFloor, SideFloor]
    """Approach and departure: each tip at its eq. (22)-(23) target where k first (last)
    reaches 1; per finger."""

    @property
    def any_ratio(self) -> float:
        return max(s.ratio for s in self.any_mapping)

    @property
    def paper_ratios(self) -> dict[str, float]:
        roles = self.paper[0].distance_rad.keys() | self.paper[1].distance_rad.keys()
        return {r: max(s.ratios.get(r, 0.0) for s in self.paper) for r in sorted(roles)}


def nearest_within_rad(
    residual: Residual,
    q_from: np.ndarray,
    lower_rad: np.ndarray,
    upper_rad: np.ndarray,
    tolerance: float,
    rng: np.random.Generator,
    starts: int = STARTS,
) -> float:
    """Smallest ``t`` such that the box ``|q - q_from|_inf <= t`` (within the limits) holds a
    ``q`` with ``|residual(q)| <= tolerance``: bisection on ``t``, each box searched by
    bounded least squares from ``starts`` starts. inf if the whole range holds none."""
    from scipy.optimize import least_squares

    q0 = np.clip(np.asarray(q_from, dtype=float), lower_rad, upper_rad)
    if np.linalg.norm(residual(q0)) <= tolerance:
        return 0.0

    def holds(half_width: float) -> bool:
        lo = np.maximum(lower_rad, q0 - half_width)
        hi = np.minimum(upper_rad, q0 + half_width)
        free = hi > lo
        for i in range(starts):
            x0 = q0 if i == 0 else 0.5 * (lo + hi) if i == 1 else rng.uniform(lo, hi)
            x = x0.copy()

            def sub(z: np.ndarray, x: np.ndarray = x) -> np.ndarray:
                x[free] = z
                return residual(x)

            sol = least_squares(sub, x0[free], bounds=(lo[free], hi[free]), xtol=1e-12)
            if np.linalg.norm(sol.fun) <= tolerance:
                return True
        return False

    widest = float(np.max(upper_rad - lower_rad))
    if not holds(widest):
        return float("inf")
    below, above = 0.0, widest
    for _ in range(BISECTIONS):
        mid = 0.5 * (below + above)
        if holds(mid):
            above = mid
        else:
            below = mid
    return above


def _columns(mapper: HybridMapper, role: str) -> slice:
    return mapper.slave.slices[role]


def pinch_distance_rad(
    mapper: HybridMapper,
    finger: str,
    q_from: np.ndarray,
    rng: np.random.Generator,
    gap_m: float = GAP_M,
) -> float:
    """Smallest ``max_j |q_j - q_from_j|`` over the slave thumb's and ``finger``'s joints
    (within the slave limits) for which the two tips are within ``gap_m``; the other fingers
    do not matter. inf if no such configuration is found within the limits at all."""
    thumb, other = mapper.slave.finger("thumb"), mapper.slave.finger(finger)
    every = np.arange(len(mapper.slave.joint_names))
    cols = np.r_[every[_columns(mapper, "thumb")], every[_columns(mapper, finger)]]
    n_t = thumb.n_joints

    def gap(x: np.ndarray) -> np.ndarray:
        return thumb.tip_positions(x[None, :n_t])[0] - other.tip_positions(x[None, n_t:])[0]

    lower, upper = mapper.slave.lower_rad[cols], mapper.slave.upper_rad[cols]
    return nearest_within_rad(gap, np.asarray(q_from)[cols], lower, upper, gap_m, rng)


def target_distance_rad(
    mapper: HybridMapper,
    role: str,
    q_from: np.ndarray,
    target_m: np.ndarray,
    rng: np.random.Generator,
    slack_m: float = REACH_SLACK_M,
) -> float:
    """Smallest ``max_j |q_j - q_from_j|`` over slave finger ``role``'s joints for which its
    tip is within ``slack_m`` of ``target_m``, or, if no configuration within the limits
    reaches it, within ``slack_m`` of the nearest distance any does (found by multi-start)."""
    from scipy.optimize import least_squares

    chain = mapper.slave.finger(role)
    lo, hi = chain.lower_rad, chain.upper_rad

    def miss(x: np.ndarray) -> np.ndarray:
        return chain.tip_positions(x[None])[0] - target_m

    nearest = min(
        float(np.linalg.norm(least_squares(miss, rng.uniform(lo, hi), bounds=(lo, hi)).fun))
        for _ in range(STARTS)
    )
    q0 = np.asarray(q_from)[_columns(mapper, role)]
    return nearest_within_rad(miss, q0, lo, hi, nearest + slack_m, rng)


def motion_floor(
    mapper: HybridMapper,
    motion: Motion,
    finger: str,
    result: BatchResult | None = None,
    rng: np.random.Generator | None = None,
    reach_slack_m: float = REACH_SLACK_M,
) -> MotionFloor:
    """The floors of a single pinch (module docstring) of the master's finger with the
    thumb, ``finger`` being the slave finger that follows it; ``result`` is the mapper's
    output for ``motion`` (mapped here if not given: only its k and thumb pair are used);
    ``reach_slack_m`` is how far from its eq. (23) target a tip may be for the paper's floor."""
    if len(motion.contact_rows) != 1 or len(motion.fingers_at(0)) != 1:
        raise HhmError("the step floor is for a single pinch (--kind pinch)")
    rng = rng if rng is not None else np.random.default_rng(0)
    result = result if result is not None else mapper.map_batch(motion.q)
    contact = motion.contact_rows[0]
    master_finger = motion.fingers_at(0)[0]
    pair = list(mapper.pair_fingers).index(finger)
    runtime = mapper.pair_runtimes[pair]
    q_joint = mapper.joint_map.apply_clamped(motion.q)
    step = np.abs(np.diff(motion.q, axis=0)).max(axis=1)
    travelled = np.concatenate([[0.0], np.cumsum(step)])  # master travel up to each row
    still = step <= STEP_FLOOR_RAD  # frames the step ratio skips: a mapping moves freely there
    free = np.flatnonzero(result.k.max(axis=1) == 0.0)
    full = np.flatnonzero(result.k[:, pair] >= 1.0)

    def travel(a: int, b: int) -> float:
        return float(abs(travelled[b] - travelled[a]))

    def sides(before: bool) -> tuple[SideFloor, SideFloor]:
        edges = free[free < contact] if before else free[free > contact]
        if edges.size == 0:
            none = SideFloor(-1, contact, {}, 0.0)
            return none, none
        edge = int(edges.max() if before else edges.min())
        if still[min(edge, contact) : max(edge, contact)].any():  # no floor holds across one
            none = SideFloor(-1, contact, {}, 0.0)
            return none, none
        any_side = SideFloor(
            edge,
            contact,
            {"pair": pinch_distance_rad(mapper, finger, q_joint[edge], rng)},
            travel(edge, contact),
        )
        lo, hi = (edge, contact + 1) if before else (contact, edge)
        inside = full[(full >= lo) & (full < hi)]
        if inside.size == 0:  # k never reaches 1: the paper's floor does not apply
            return any_side, SideFloor(-1, contact, {}, 0.0)
        row = int(inside.min() if before else inside.max())
        distances = {}
        chains = [(finger, master_finger)]
        if result.thumb_pair[row] == pair:  # else the thumb follows another pair's targets
            chains.insert(0, ("thumb", "thumb"))
        for role, m_role in chains:
            m_chain = mapper.master.finger(m_role)
            tip = m_chain.tip_positions(motion.q[row : row + 1, mapper.master.slices[m_role]])
            target = runtime.cartesian.apply(tip)[0]
            distances[role] = target_distance_rad(
                mapper, role, q_joint[edge], target, rng, reach_slack_m
            )
        return any_side, SideFloor(edge, row, distances, travel(edge, row))

    (any_in, paper_in), (any_out, paper_out) = sides(True), sides(False)
    return MotionFloor(finger, (any_in, any_out), (paper_in, paper_out))

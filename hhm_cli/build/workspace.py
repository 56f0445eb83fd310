"""Workspace discretisation (paper eqs. 1-6): voxel sets of fingertips and their intersection.

The paper defines the discretised workspace of a finger as the grid points ``D`` (eq. 4) that
the finger's inverse kinematics reaches within limits (eq. 5). hhm computes the same set by
*forward* sampling, as the authors' code does: the joint box ``Q`` (eq. 1) is sampled on a
regular grid that includes every limit (spaced so that no joint step moves the tip by more
than a set distance), every sampled tip is rounded onto the grid ``D`` of
granularity d, and the voxels hit form ``D_T`` / ``D_I``. Why forward sampling: one
vectorised FK per sample (8 M/s, see docs/benchmarks.md) beats an iterative IK per voxel by
orders of magnitude, and its only error (a voxel missed between samples) vanishes as the
joint step shrinks; ``docs/build.md`` shows the hulls have converged (volume change under 1 %
when the per-joint sampling density doubles).

Forward sampling leaves the *boundary* of the sets slightly eroded (voxels between samples),
which shrinks the hulls. :func:`refine_contact_voxels` therefore applies eq. (5) itself where
it matters: every grid point next to the current contact set P is tested by IK (is it reached
exactly, within limits, by both tips?), accepted ones join P, and their neighbours are tested
in turn until none is added. P then no longer depends on the sampling density.

All voxel sets of one hand live on one grid (a dense boolean array), so the intersection of
eq. (6) is an element-wise AND.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from hhm_cli.errors import BuildError
from hhm_cli.model.ik import solve
from hhm_cli.model.kinematics import FingerChain
from hhm_cli.model.threads import run_chunks, workers

ProgressFn = Callable[[float], None]

MAX_VOXELS = 150_000_000
"""Largest voxel grid a build allocates (a boolean grid per finger and per test: about 1.5 GB
in all at this size); past it the build stops before it starts and names a coarser d."""
SAMPLING_STEP = 2
"""Values of a finger's first joint one thread samples between progress reports."""


@dataclass(frozen=True)
class VoxelGrid:
    """The grid ``D`` of eq. (4): points ``origin + d * (i, j, k)``, aligned to multiples of d."""

    origin_m: np.ndarray
    """(3,) the grid point with index (0, 0, 0)."""
    granularity_m: float
    shape: tuple[int, int, int]

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    @classmethod
    def around(cls, chains: tuple[FingerChain, ...], granularity_m: float) -> VoxelGrid:
        """A grid covering every point the chains can reach (base ± reach, one voxel margin)."""
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        for chain in chains:
            base = chain.base_origin_in_hand()
            reach = chain.reach_m()
            lo = np.minimum(lo, base - reach)
            hi = np.maximum(hi, base + reach)
        start = np.floor(lo / granularity_m) - 1
        stop = np.ceil(hi / granularity_m) + 1
        shape = tuple(int(v) for v in (stop - start + 1))
        voxels = math.prod(shape)
        if voxels > MAX_VOXELS:
            coarser = granularity_m * (voxels / MAX_VOXELS) ** (1 / 3)
            raise BuildError(
                f"the voxel grid around the hand would have {voxels:.3g} voxels at "
                f"d = {granularity_m * 1e3:g} mm (at most {MAX_VOXELS:.3g}): choose "
                f"--granularity-mm {math.ceil(coarser * 1e4) / 10:g} or more"
            )
        return cls(origin_m=start * granularity_m, granularity_m=granularity_m, shape=shape)

    def indices(self, points_m: np.ndarray) -> np.ndarray:
        """(N, 3) integer grid indices of the voxels containing the points (nearest point)."""
        return np.rint((points_m - self.origin_m) / self.granularity_m).astype(np.int64)

    def flat(self, idx: np.ndarray) -> np.ndarray:
        """Flat indices of (N, 3) grid indices."""
        return np.ravel_multi_index(idx.T, self.shape)

    def centers(self, idx: np.ndarray) -> np.ndarray:
        """(N, 3) grid points of (N, 3) grid indices, metres."""
        return self.origin_m + idx * self.granularity_m

    def unflat(self, flat_idx: np.ndarray) -> np.ndarray:
        return np.column_stack(np.unravel_index(flat_idx, self.shape))


def lever_arms_m(chain: FingerChain) -> np.ndarray:
    """(n,) upper bound of how far the tip moves per radian of independent joint i: the sum
    of the link translations after each model joint it drives, times that joint's coupling
    multiplier (for an uncoupled chain: the distance bound from joint i's axis to the tip)."""
    lengths = [float(np.linalg.norm(p[:3, 3])) for p in chain.joint_placements[1:]]
    lengths.append(float(np.linalg.norm(chain.tip_placement[:3, 3])))
    model_arms = np.array([sum(lengths[i:]) for i in range(chain.n_model_joints)])
    c = chain.couple
    arms = np.zeros(chain.n_joints)
    np.add.at(arms, c.source, np.abs(c.multiplier) * model_arms)
    return arms


def joint_grid_axes(chain: FingerChain, tip_step_m: float) -> list[np.ndarray]:
    """Per joint, evenly spaced samples from lower to upper limit (both included).

    Joint i gets spacing ``tip_step_m / r_i`` (``r_i`` its lever arm), so that one step of any
    joint moves the tip by at most ``tip_step_m``: proximal joints, which sweep the tip
    furthest, get the most samples. For the same sample budget this converges much faster
    than one joint step for all (docs/build.md).
    """
    axes = []
    for lo, hi, arm in zip(chain.lower_rad, chain.upper_rad, lever_arms_m(chain)):
        step = tip_step_m / max(arm, 1e-9)
        n = max(2, math.ceil((hi - lo) / step) + 1) if hi > lo else 1
        axes.append(np.linspace(lo, hi, n))
    return axes


def finger_voxels(
    chain: FingerChain,
    grid: VoxelGrid,
    tip_step_m: float,
    progress: ProgressFn | None = None,
) -> np.ndarray:
    """The discretised workspace ``D_F`` (eqs. 2, 5) of one finger as a boolean grid.

    Args:
        chain: The finger.
        grid: The hand's voxel grid; must contain the finger's reach.
        tip_step_m: Largest tip displacement of one joint step (see :func:`joint_grid_axes`).
        progress: Called with the done fraction in [0, 1].

    Returns:
        (grid.size,) boolean, True where a sampled tip falls into the voxel.
    """
    axes = joint_grid_axes(chain, tip_step_m)
    occupied = np.zeros(grid.size, dtype=bool)
    # One chunk per value of the first joint: the product of the others (~1e5 samples).
    if len(axes) > 1:
        rest = np.stack(np.meshgrid(*axes[1:], indexing="ij"), axis=-1).reshape(-1, len(axes) - 1)
    else:  # a one-joint (or one-driver) finger: its workspace is a curve
        rest = np.empty((1, 0))

    def sample(k0: int, k1: int) -> None:
        q = np.empty((rest.shape[0], len(axes)))
        q[:, 1:] = rest
        for q0 in axes[0][k0:k1]:
            q[:, 0] = q0
            occupied[grid.flat(grid.indices(chain.tip_positions(q)))] = True

    # on every core (the FK's array operations release the GIL; a voxel set does not depend
    # on the order its samples are written in), a few values of the first joint per step
    per_step = SAMPLING_STEP * workers()
    for k0 in range(0, len(axes[0]), per_step):
        k1 = min(k0 + per_step, len(axes[0]))
        run_chunks(lambda a, b, k0=k0: sample(k0 + a, k0 + b), k1 - k0, SAMPLING_STEP)
        if progress is not None:
            progress(k1 / len(axes[0]))
    return occupied


@dataclass(frozen=True)
class HandVoxels:
    """The voxel sets of every finger of one hand on a common grid."""

    grid: VoxelGrid
    by_role: dict[str, np.ndarray]
    """role -> (grid.size,) boolean ``D_F``."""

    def pair_points(self, finger_role: str, thumb_role: str = "thumb") -> np.ndarray:
        """Grid indices (N, 3) of ``P = D_T ∩ D_F`` (eq. 6)."""
        both = self.by_role[thumb_role] & self.by_role[finger_role]
        return self.grid.unflat(np.flatnonzero(both))


def hand_voxels(
    chains: tuple[FingerChain, ...],
    granularity_m: float,
    tip_step_m: float,
    progress: Callable[[str, float], None] | None = None,
) -> HandVoxels:
    """Discretise every finger's workspace of one hand (eqs. 4-5) on one grid."""
    grid = VoxelGrid.around(chains, granularity_m)
    by_role: dict[str, np.ndarray] = {}
    for chain in chains:

        def report(frac: float, role: str = chain.role) -> None:
            if progress is not None:
                progress(role, frac)

        by_role[chain.role] = finger_voxels(chain, grid, tip_step_m, report)
    return HandVoxels(grid=grid, by_role=by_role)


_NEIGHBOURS = np.array(
    [
        (i, j, k)
        for i in (-1, 0, 1)
        for j in (-1, 0, 1)
        for k in (-1, 0, 1)
        if (i, j, k) != (0, 0, 0)
    ]
)


class ReachabilityOracle:
    """Eq. (5) for one finger, with the semantics of the forward sampling: is the voxel of a
    grid point (the cube of side d around it) reached within the joint limits?

    That is the set that sampling with rounding onto the grid converges to, so the two
    methods agree and the result does not depend on the sampling density. The test solves a
    position IK whose target is the cube itself (the residual is the tip's offset from the
    cube, zero anywhere inside) and accepts the voxel if the offset vanishes. Starts come
    from a codebook of random in-limit configurations: each query is solved from the
    configurations whose tips lie nearest to it. Results are cached per voxel.
    """

    def __init__(
        self,
        chain: FingerChain,
        grid: VoxelGrid,
        known: np.ndarray,
        starts: int = 3,
        codebook: int = 1 << 17,
    ):
        self.chain = chain
        self.grid = grid
        self.known = known
        """(grid.size,) the voxel set, grown in place as voxels are proven reachable."""
        self.rejected = np.zeros(grid.size, dtype=bool)
        rng = np.random.default_rng(0)
        self._codebook_q = rng.uniform(chain.lower_rad, chain.upper_rad, (codebook, chain.n_joints))
        self._tree = cKDTree(chain.tip_positions(self._codebook_q))
        self._starts = starts
        self._half = 0.5 * grid.granularity_m

    def reached(self, flat_idx: np.ndarray) -> np.ndarray:
        """(N,) bool for voxel flat indices; tests by IK only what is not known yet."""
        out = self.known[flat_idx].copy()
        todo = ~out & ~self.rejected[flat_idx]
        if todo.any():
            idx = flat_idx[todo]
            pts = self.grid.centers(self.grid.unflat(idx))
            _, near = self._tree.query(pts, k=self._starts)
            q0 = self._codebook_q[near.reshape(-1)]
            targets = np.repeat(pts, self._starts, axis=0)
            res = solve(
                self.chain,
                targets,
                q0,
                max_iterations=30,
                tolerance_rad=1e-8,
                box_half_m=self._half,
            )
            ok = (res.position_error_m <= 1e-9 * self._half).reshape(-1, self._starts).any(axis=1)
            self.known[idx[ok]] = True
            self.rejected[idx[~ok]] = True
            out[np.flatnonzero(todo)[ok]] = True
        return out


@dataclass(frozen=True)
class RefinedContact:
    """The contact set P after :func:`refine_contact_voxels`."""

    flat: np.ndarray
    """Flat grid indices of P."""
    added: int
    """Voxels the refinement added to the sampled P."""
    rounds: int
    complete: bool
    """False when the round limit stopped the growth with a frontier still open: P may miss
    some contact voxels (the build says so)."""


NEIGHBOUR_CHUNK = 100_000
"""Frontier voxels whose 26 neighbours are listed at once: the first round's frontier is the
whole sampled contact set (a million voxels on a LEAP-sized hand), whose neighbour indices
took gigabytes in one array."""


def _untested_neighbours(
    grid: VoxelGrid,
    frontier: np.ndarray,
    shape: np.ndarray,
    contact: np.ndarray,
    tested: np.ndarray,
) -> np.ndarray:
    """Sorted flat indices of the grid neighbours of ``frontier`` neither in ``contact`` nor
    ``tested``, listed a chunk of the frontier at a time (the same set as all at once)."""
    parts = []
    for start in range(0, frontier.size, NEIGHBOUR_CHUNK):
        idx = grid.unflat(frontier[start : start + NEIGHBOUR_CHUNK])
        cand = (idx[:, None, :] + _NEIGHBOURS[None, :, :]).reshape(-1, 3)
        cand = cand[((cand >= 0) & (cand < shape)).all(axis=1)]
        flat = np.unique(grid.flat(cand))
        parts.append(flat[~contact[flat] & ~tested[flat]])
    if len(parts) == 1:  # most rounds: one chunk, already sorted and unique
        return parts[0]
    return np.unique(np.concatenate(parts)) if parts else np.empty(0, dtype=np.int64)


def refine_contact_voxels(
    thumb: ReachabilityOracle, finger: ReachabilityOracle, max_rounds: int = 200
) -> RefinedContact:
    """Grow ``P = D_T ∩ D_F`` (eq. 6) over its boundary by exact reachability (eq. 5),
    one ring of neighbours a round, until no neighbour is reachable by both fingers."""
    grid = thumb.grid
    contact = thumb.known & finger.known
    frontier = np.flatnonzero(contact)
    tested = np.zeros(grid.size, dtype=bool)
    added = 0
    shape = np.array(grid.shape)
    rounds = 0
    while frontier.size and rounds < max_rounds:
        rounds += 1
        flat = _untested_neighbours(grid, frontier, shape, contact, tested)
        tested[flat] = True
        keep = flat[thumb.reached(flat)]
        accepted = keep[finger.reached(keep)]
        contact[accepted] = True
        added += accepted.size
        frontier = accepted
    return RefinedContact(np.flatnonzero(contact), added, rounds, frontier.size == 0)

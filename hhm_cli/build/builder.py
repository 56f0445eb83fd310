"""The offline build (paper eqs. 1-10, 18-21): hand files in, an artifact out.

For each hand: the voxel sets of every finger (eqs. 1-5, :mod:`hhm_cli.build.workspace`); for each
thumb-finger pair: the contact set P (eq. 6) refined over its boundary by exact reachability,
its hull H (eq. 7), centroid g (eq. 8), scaled hull H_s (eq. 9), the transition's RBF (eq. 10);
then per pair the frames {G} and the scale b (eqs. 20-21) and per finger the orientation
compensation R_SM (eqs. 18-19). A pair whose tips cannot meet on either hand is reported and
left out, not a crash.
"""

from __future__ import annotations

import datetime as dt
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from hhm_cli.atomic import check_writable
from hhm_cli.build.artifact import (
    Artifact,
    PairArtifact,
    SideHull,
    collect_inputs,
    input_hash,
    read_artifact,
    write_artifact,
)
from hhm_cli.build.closest_approach import closest_approach
from hhm_cli.build.frames import g_frame, orientation_compensation, scale_b
from hhm_cli.build.hull import RbfTransition, convex_hull, grid_interior, scaled_hull
from hhm_cli.build.workspace import (
    HandVoxels,
    ReachabilityOracle,
    VoxelGrid,
    hand_voxels,
    refine_contact_voxels,
)
from hhm_cli.errors import BuildError
from hhm_cli.model.hand_file import HANDS_DIR, Hand, Joint
from hhm_cli.model.jointmap import JointMap
from hhm_cli.model.kinematics import HandKinematics, build_hand, home_frame_axes
from hhm_cli.model.pair_file import BuildParams, PairSpec, load_pair

ProgressFn = Callable[[str, float], None]
"""Called with (stage description, done fraction in [0, 1])."""

CACHE_DIR = Path(os.environ.get("HHM_CACHE_DIR", HANDS_DIR.parent / "cache"))


@dataclass(frozen=True)
class PairSummary:
    """One row of the build summary table."""

    finger: str
    side: str
    voxels: int
    hull_vertices: int
    volume_mm3: float
    centroid_mm: tuple[float, float, float]
    b: float
    s: float
    """s of eq. (9) of this pair."""


@dataclass(frozen=True)
class BuildResult:
    """What ``hhm build`` did."""

    artifact: Artifact
    path: Path
    reused: bool
    seconds: float

    def summary(self) -> list[PairSummary]:
        return summarise(self.artifact)


def summarise(artifact: Artifact) -> list[PairSummary]:
    """Rows (pair, side): voxel count, hull vertices, volume, centroid, b, s."""
    rows = []
    for p in artifact.pairs:
        for side_name, side in (("master", p.master), ("slave", p.slave)):
            rows.append(
                PairSummary(
                    finger=p.finger,
                    side=side_name,
                    voxels=side.point_count,
                    hull_vertices=len(side.hull.vertices_m),
                    volume_mm3=side.hull.volume_m3 * 1e9,
                    centroid_mm=tuple(float(v) * 1e3 for v in side.centroid_m),
                    b=p.b,
                    s=artifact.params.scale_of(p.finger),
                )
            )
    return rows


@dataclass(frozen=True)
class _Contact:
    """One hand's contact hull of one pair, or why there is none."""

    side: SideHull | None
    reason: str
    note: str = ""
    """Something the user should know about a hull that was built."""


def _contact_hull(
    voxels: HandVoxels,
    thumb: ReachabilityOracle,
    finger: ReachabilityOracle,
    params: BuildParams,
    g_axes: np.ndarray,
    label: str,
) -> _Contact:
    refined = refine_contact_voxels(thumb, finger)
    flat = refined.flat
    grid = voxels.grid
    note = ""
    if not refined.complete:
        note = (
            f"{label} thumb-{finger.chain.role}: the contact refinement stopped after "
            f"{refined.rounds} rounds with voxels still to test; the hull may be too small "
            f"(a coarser --granularity-mm needs fewer rounds)"
        )
    idx = grid.unflat(flat)
    points = grid.centers(idx)
    try:
        hull = convex_hull(points)
    except BuildError:
        hull = None
    if hull is None:
        # The voxels missed (surfaces or curves crossing) or span no volume: ask the exact
        # question, and build from the contact configurations it finds.
        found = closest_approach(thumb.chain, finger.chain, grid.granularity_m)
        pair = f"thumb-{finger.chain.role}"
        if found.distance_m > grid.granularity_m:
            return _Contact(
                None,
                f"the tips come no closer than {found.distance_m * 1e3:.3f} mm (> d = "
                f"{grid.granularity_m * 1e3:g} mm; bounded least squares from "
                f"{found.starts} starts; {flat.size} shared voxels)",
                note,
            )
        # Seed eq. (5)'s refinement with the contact voxels the exact test found (each
        # checked by the same box IK), so it grows P along the crossing as it does elsewhere.
        shared = flat.size
        found_voxels = np.unique(grid.flat(grid.indices(found.contact_points_m)))
        seeds = found_voxels[thumb.reached(found_voxels)]
        seeds = seeds[finger.reached(seeds)]
        grown = refine_contact_voxels(thumb, finger)
        flat = grown.flat if grown.flat.size else found_voxels
        idx = grid.unflat(flat)
        points = grid.centers(idx)
        try:
            hull = convex_hull(points)
            how = "voxel centres"
        except BuildError:  # a curve or a point: the hull of the voxels themselves
            corners = np.array([(i, j, k) for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
            cubes = (points[:, None, :] + 0.5 * grid.granularity_m * corners).reshape(-1, 3)
            hull = convex_hull(cubes)
            how = "voxel cubes"
        note = "; ".join(
            n
            for n in (
                note,
                f"{label} {pair}: the workspaces share {shared} voxels; the contact set is "
                f"grown from {seeds.size} voxels of {len(found.contact_points_m)} contact "
                f"configurations of the exact test (closest {found.distance_m * 1e3:.3g} mm) "
                f"to {flat.size} voxels, hull of the {how}",
            )
            if n
        )
    interior = grid_interior(hull, grid.origin_m, grid.granularity_m)
    centroid = interior.centroid_m
    side = SideHull(
        hull=hull,
        scaled=scaled_hull(hull, centroid, params.scale),
        centroid_m=centroid,
        transform_g_in_hand=g_frame(g_axes, centroid),
        point_count=int(flat.size),
        interior_count=interior.count,
        points_index=idx.astype(np.int32),
        grid_origin_m=grid.origin_m,
        granularity_m=grid.granularity_m,
    )
    return _Contact(side, "", note)


def _scaled_by(side: SideHull, scale: float, params: BuildParams) -> SideHull:
    """``side`` with H_s (eq. 9) of this pair's own s, where it has one."""
    if scale == params.scale:
        return side
    return replace(side, scaled=scaled_hull(side.hull, side.centroid_m, scale))


def _hand_contacts(
    kin: HandKinematics,
    fingers: list[str],
    params: BuildParams,
    label: str,
    progress: ProgressFn | None,
) -> dict[str, _Contact]:
    def sampling(role: str, frac: float) -> None:
        if progress is not None:
            progress(f"{label} workspace: {role}", frac)

    voxels = hand_voxels(kin.fingers, params.granularity_m, params.tip_step_m, sampling)
    thumb = ReachabilityOracle(kin.finger("thumb"), voxels.grid, voxels.by_role["thumb"])
    out: dict[str, _Contact] = {}
    for n, role in enumerate(fingers):
        spec = kin.hand.finger(role)
        axes = home_frame_axes(kin.finger(role), spec.planes)
        finger = ReachabilityOracle(kin.finger(role), voxels.grid, voxels.by_role[role])
        out[role] = _contact_hull(voxels, thumb, finger, params, axes, label)
        if progress is not None:
            progress(f"{label} hulls", (n + 1) / len(fingers))
    return out


def build_artifact(
    pair: PairSpec, params: BuildParams | None = None, progress: ProgressFn | None = None
) -> Artifact:
    """Run the whole offline build for ``pair`` (eqs. 1-10, 18-21).

    Raises:
        BuildError: If no thumb-finger pair can touch on both hands.
    """
    params = params or pair.build
    t0 = time.perf_counter()
    master = build_hand(pair.master)
    slave = build_hand(pair.slave)
    sampled_master = build_hand(widened(pair.master, params.master_limit_margin_rad))
    for kin in (sampled_master, slave):  # both grids fit, before either is sampled
        VoxelGrid.around(kin.fingers, params.granularity_m)
    slave_fingers = [r for r in pair.slave.roles if r != "thumb"]
    master_fingers = [pair.finger_map[r] for r in slave_fingers]
    m_contacts = _hand_contacts(
        sampled_master, sorted(set(master_fingers)), params, "master", progress
    )
    s_contacts = _hand_contacts(slave, slave_fingers, params, "slave", progress)

    notes = tuple(c.note for c in (*m_contacts.values(), *s_contacts.values()) if c.note)
    pairs: list[PairArtifact] = []
    excluded: dict[str, str] = {}
    for s_role, m_role in zip(slave_fingers, master_fingers):
        mc, sc = m_contacts[m_role], s_contacts[s_role]
        if mc.side is None or sc.side is None:
            why = [f"master: {mc.reason}"] if mc.side is None else []
            why += [f"slave: {sc.reason}"] if sc.side is None else []
            excluded[s_role] = "; ".join(why)
            continue
        b = scale_b(
            mc.side.hull.vertices_m,
            mc.side.transform_g_in_hand,
            sc.side.hull.vertices_m,
            sc.side.transform_g_in_hand,
        )
        m_side, s_side = (_scaled_by(c.side, params.scale_of(s_role), params) for c in (mc, sc))
        rbf = RbfTransition.fit(m_side.hull, m_side.scaled)
        pairs.append(PairArtifact(s_role, m_role, m_side, s_side, b, rbf))
    if not pairs:
        raise BuildError(
            f"{pair.path}: no thumb-finger pair can touch: "
            + "; ".join(f"{k}: {v}" for k, v in excluded.items())
        )

    joint_map = JointMap.from_pair(pair, master, slave)
    q_master_home = np.clip(np.zeros(len(master.joint_names)), master.lower_rad, master.upper_rad)
    q_slave_home = joint_map.apply_clamped(q_master_home[None])[0]
    compensation = {}
    for s_role in pair.slave.roles:
        m_role = pair.finger_map[s_role]
        compensation[s_role] = orientation_compensation(
            master.finger(m_role),
            slave.finger(s_role),
            q_master_home[master.slices[m_role]],
            q_slave_home[slave.slices[s_role]],
        )
    inputs = collect_inputs(pair)
    return Artifact(
        pair_name=pair.name,
        params=params,
        inputs=inputs,
        input_sha256=input_hash(inputs, params),
        pairs=tuple(pairs),
        orientation_compensation=compensation,
        excluded=excluded,
        notes=notes,
        created_utc=dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        build_seconds=time.perf_counter() - t0,
    )


def widened(hand: Hand, margin_rad: float) -> Hand:
    """``hand`` with every joint range widened by ``margin_rad`` on both sides and, where the
    hand file gives a finger ``person_limits``, to at least those: the master workspaces
    cover every configuration a tracked person's fit may produce (``hhm_cli.fitting``), so
    that a person's contact lies inside the hulls (k > 0) rather than beyond them, where the
    slave would follow the joint map however close the tips are (docs/keypoints.md)."""
    fingers = []
    for f in hand.fingers:
        person = f.person_limits_rad or tuple((j.lower_rad, j.upper_rad) for j in f.joints)
        joints = tuple(
            Joint(j.name, min(j.lower_rad - margin_rad, lo), max(j.upper_rad + margin_rad, hi))
            for j, (lo, hi) in zip(f.joints, person)
        )
        fingers.append(replace(f, joints=joints))
    return replace(hand, fingers=tuple(fingers))


def default_artifact_path(pair: PairSpec, params: BuildParams | None = None) -> Path:
    """``cache/<pair name>-<first 12 hex of the input hash>.h5``."""
    params = params or pair.build
    digest = input_hash(collect_inputs(pair), params)
    return CACHE_DIR / f"{pair.name}-{digest[:12]}.h5"


def ensure_artifact(
    pair_file: str | Path | None = None,
    output: str | Path | None = None,
    granularity_m: float | None = None,
    scale: float | None = None,
    force: bool = False,
    progress: ProgressFn | None = None,
    master: str | Path | None = None,
) -> BuildResult:
    """Build the artifact of a pair, or reuse an up-to-date one.

    Args:
        pair_file: The pair file (default: the seed pair).
        output: Where to write (default: :func:`default_artifact_path`).
        granularity_m: Override of the pair file's d.
        scale: Override of the pair file's s, for every pair (``scale_by_finger`` too).
        force: Rebuild even if an up-to-date artifact exists.
        progress: Stage progress callback.
        master: A master hand file in place of the pair's (an operator's): its own artifact.
    """
    from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, overridden_build_params

    pair = load_pair(pair_file or DEFAULT_PAIR_FILE, master=master)
    params = pair.build
    if granularity_m is not None or scale is not None:
        params = overridden_build_params(params, granularity_m, scale)
        pair = replace(pair, build=params)
    path = Path(output) if output is not None else default_artifact_path(pair, params)
    t0 = time.perf_counter()
    if path.is_file() and not force:
        existing = read_artifact(path)
        if existing.input_sha256 == input_hash(collect_inputs(pair), params):
            return BuildResult(existing, path, True, time.perf_counter() - t0)
    check_writable(path)  # a read-only cache fails now, not after the build
    artifact = build_artifact(pair, params, progress)
    write_artifact(artifact, path)
    return BuildResult(artifact, path, False, time.perf_counter() - t0)

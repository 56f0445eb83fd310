"""A model hand's own visual meshes (URDF ``<visual>``, MJCF ``<geom>``), placed for a
configuration of the hand, for the viewer.

Pinocchio reads the visual geometry of each model file the hand's chains use (mesh files,
boxes, cylinders, spheres, capsules). A geometry hangs off a joint of the full model: if that
joint belongs to a finger chain, the geometry moves with it; if it is the joint the chains'
base hangs from (the palm), it stays where it is at the model's neutral configuration; any
other (the rest of a whole-robot model, such as the G1's torso or the other hand) is not the
hand's and is not drawn. Poses are in
the hand frame, through each chain's ``transform_model_in_hand``.

Meshes are optional decoration: a model whose mesh files are not there (the Shadow URDF
shipped here comes without them) is drawn with capsules only, and :func:`hand_meshes` says
why in its note rather than failing the viewer.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hhm_cli.model.hand_file import ModelChain
from hhm_cli.model.kinematics import HandKinematics, load_model_file


@dataclass(frozen=True)
class LinkMesh:
    """One visual geometry: its triangles in its own frame, and what moves it."""

    name: str
    vertices_m: np.ndarray
    faces: np.ndarray
    role: str | None
    """The finger chain it moves with; None: fixed in the hand frame."""
    joint: int
    """1-based joint of that chain's model it hangs off (0 with role None)."""
    placement: np.ndarray
    """(4, 4) the geometry in its joint's frame, or (role None) in the hand frame."""


@dataclass(frozen=True)
class HandMeshes:
    meshes: tuple[LinkMesh, ...]
    note: str | None
    """Why some or all meshes are not drawn (None: all of them are)."""


def _geometry_mesh(obj) -> tuple[np.ndarray, np.ndarray] | None:
    """The triangles of one Pinocchio geometry object (m), or None for a kind not drawn."""
    import trimesh

    path = str(obj.meshPath or "")
    geom = obj.geometry
    kind = type(geom).__name__
    if path and Path(path).is_file():
        mesh = trimesh.load(path, force="mesh")
        return np.asarray(mesh.vertices) * np.asarray(obj.meshScale), np.asarray(mesh.faces)
    if kind == "Box":
        mesh = trimesh.creation.box(extents=2.0 * np.asarray(geom.halfSide))
    elif kind == "Sphere":
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=geom.radius)
    elif kind == "Cylinder":
        mesh = trimesh.creation.cylinder(radius=geom.radius, height=2.0 * geom.halfLength)
    elif kind == "Capsule":
        mesh = trimesh.creation.capsule(radius=geom.radius, height=2.0 * geom.halfLength)
    else:
        return None
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def _geometry_model(model, path: Path):
    import pinocchio as pin

    dirs = [str(p) for p in path.parents]  # package://<name>/... resolves under an ancestor
    if path.suffix.lower() == ".urdf":
        return pin.buildGeomFromUrdf(model, str(path), pin.VISUAL, package_dirs=dirs)
    return pin.buildGeomFromMJCF(model, str(path), pin.VISUAL)


def hand_meshes(hand: HandKinematics) -> HandMeshes:
    """Every visual geometry of the model files the hand's chains come from (none for a DH
    hand)."""
    import pinocchio as pin

    chains = {}
    bases: dict[Path, set[str | None]] = {}
    for finger, chain in zip(hand.hand.fingers, hand.fingers):
        if isinstance(finger.chain, ModelChain):
            chains.setdefault(finger.chain.model_path, []).append(chain)
            bases.setdefault(finger.chain.model_path, set()).add(finger.chain.base_frame)
    out: list[LinkMesh] = []
    problems: list[str] = []
    for path, members in chains.items():
        full = load_model_file(path)
        try:
            geoms = _geometry_model(full, path)
        except (RuntimeError, ValueError, OSError) as exc:
            problems.append(f"{path.name}: {str(exc).splitlines()[0] if str(exc) else exc}")
            continue
        owner: dict[str, tuple[object, int]] = {}
        for chain in members:
            for i in range(1, chain.model.njoints):
                owner[chain.model.names[i]] = (chain, i)
        # The hand's own fixed parts hang off the joint its fingers' base hangs from (the
        # palm); the rest of a whole-robot model (a torso, the other hand) is not drawn.
        base_joints = {
            0 if b is None else full.frames[full.getFrameId(b)].parentJoint for b in bases[path]
        }
        data = full.createData()
        pin.forwardKinematics(full, data, pin.neutral(full))
        world_in_hand = members[0].transform_model_in_hand
        skipped = 0
        for obj in geoms.geometryObjects:
            tri = _geometry_mesh(obj)
            if tri is None:
                skipped += 1
                continue
            name = full.names[obj.parentJoint]
            if name not in owner and obj.parentJoint not in base_joints:
                continue
            if name in owner:
                chain, joint = owner[name]
                out.append(LinkMesh(obj.name, *tri, chain.role, joint, obj.placement.homogeneous))
            else:
                fixed = world_in_hand @ (data.oMi[obj.parentJoint] * obj.placement).homogeneous
                out.append(LinkMesh(obj.name, *tri, None, 0, fixed))
        if skipped:
            problems.append(f"{path.name}: {skipped} geometries of a kind not drawn")
    return HandMeshes(tuple(out), "; ".join(problems) or None)


def mesh_points_at_home(hand: HandKinematics, meshes: tuple[LinkMesh, ...]) -> np.ndarray:
    """(K, 3) every mesh vertex with the hand at home, hand frame (for the hand's extent)."""
    if not meshes:
        return np.empty((0, 3))
    home = np.clip(np.zeros(len(hand.lower_rad)), hand.lower_rad, hand.upper_rad)
    poses = mesh_poses(hand, meshes, home)
    return np.vstack([m.vertices_m @ p[:3, :3].T + p[:3, 3] for m, p in zip(meshes, poses)])


def mesh_poses(hand: HandKinematics, meshes: tuple[LinkMesh, ...], q: np.ndarray) -> np.ndarray:
    """(M, 4, 4) each mesh's pose in the hand frame at the hand's independent joints ``q``."""
    import pinocchio as pin

    joint_poses: dict[str, list[np.ndarray]] = {}
    for chain in hand.fingers:
        if not any(m.role == chain.role for m in meshes):
            continue
        data = chain.model.createData()
        pin.forwardKinematics(chain.model, data, chain.expand(q[hand.slices[chain.role]]))
        joint_poses[chain.role] = [chain.transform_model_in_hand @ d.homogeneous for d in data.oMi]
    out = np.empty((len(meshes), 4, 4))
    for i, m in enumerate(meshes):
        out[i] = m.placement if m.role is None else joint_poses[m.role][m.joint] @ m.placement
    return out

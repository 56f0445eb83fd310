"""``hhm hand init``: a hand file written from a URDF or MJCF, so nobody writes chains by hand.

Given the model and one tip link per finger role, the chains are found from the kinematic
tree: the base is the deepest link above every tip (below it, the arm's joints are not the
fingers'), each finger is the path from the base to its tip. Couplings are detected from the
model (:mod:`hhm_cli.model.coupling`); a mimic naming a joint the model does not have is an
error unless ``drivers`` names the right one (the PSYONIC URDF of example-robot-data needs
that). The file is then loaded back through the ordinary loader and kinematics, and what
they derive is written beside each finger as comments: joints and ranges, couplings, the
{G} axes, and how each joint moves the tip in {G} (x toward the palm, y along the flexion
axis, z along the finger), which is what a joint map is chosen from.
"""

from __future__ import annotations

import difflib
import importlib.metadata
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from hhm_cli.atomic import atomic_text
from hhm_cli.errors import HandFileError, KinematicsError
from hhm_cli.model.coupling import model_mimics
from hhm_cli.model.hand_file import MODEL_SUFFIXES, ROLES, load_hand
from hhm_cli.model.kinematics import (
    FingerChain,
    build_hand,
    home_frame_axes,
    load_model_file,
)


@dataclass(frozen=True)
class InitResult:
    """What ``hand init`` wrote."""

    path: Path
    base_frame: str
    fingers: dict[str, str]
    """role -> tip frame."""
    couplings: int


def _frame(model, name: str, what: str, path: Path) -> int:
    if model.existFrame(name):
        return model.getFrameId(name)
    names = [f.name for f in model.frames if f.name != "universe"]
    close = difflib.get_close_matches(name, names, n=5, cutoff=0.5)
    hint = f"close: {', '.join(close)}" if close else f"{len(names)} frames, e.g. {names[-1]}"
    raise KinematicsError(f"{path.name}: {what} '{name}' is not a frame of the model ({hint})")


def _joint_path(model, joint: int) -> list[int]:
    path = []
    while joint != 0:
        path.append(joint)
        joint = model.parents[joint]
    return path[::-1]


def _base_frame(model, tip_ids: Mapping[str, int]) -> str:
    """The link the fingers' first joints hang from (the palm), on the deepest joint above
    every tip; with fixed joints several links share that joint (G1: the wrist and the palm),
    so the link is read from the first joints' own frames."""
    paths = [_joint_path(model, model.frames[f].parentJoint) for f in tip_ids.values()]
    common, depth = 0, 0
    for level in zip(*paths):
        if len(set(level)) != 1:
            break
        common, depth = level[0], depth + 1
    parents = set()
    for path in paths:
        if len(path) > depth:
            name = model.names[path[depth]]
            joint_frames = [
                f for f in model.frames if f.name == name and f.type == pin.FrameType.JOINT
            ]
            if joint_frames:
                parents.add(model.frames[joint_frames[0].parentFrame].name)
    if len(parents) == 1:
        return parents.pop()
    for frame in model.frames:
        if frame.parentJoint == common and frame.type == pin.FrameType.BODY:
            return frame.name
    raise KinematicsError("no link above every tip")  # every model has a root body


def _model_reference(model_path: Path, out_dir: Path) -> dict[str, str]:
    """``{package, path}`` when an installed distribution ships the model (the file then works
    in any environment), else ``{file}`` relative to the hand file's folder."""
    model_path = model_path.resolve()
    for dist in importlib.metadata.distributions():
        for f in dist.files or ():
            name = str(f).replace("\\", "/")
            if not name.endswith(model_path.name):
                continue
            if Path(str(dist.locate_file(f))).resolve() == model_path:
                marker = f"share/{dist.metadata['Name']}/"
                inner = name.split(marker, 1)[1] if marker in name else name
                return {"package": dist.metadata["Name"], "path": inner}
    return {"file": os.path.relpath(model_path, out_dir.resolve())}


TIP_ON_JOINT_M = 1e-3
"""A tip frame this close to its joint's origin is no fingertip (the model has no frame at
the tip): the tip is then taken from the link's visual mesh."""


def _tip_offset_from_mesh(model, model_path: Path, fmt: str, frame_id: int):
    """The fingertip, in the tip frame, as the vertex of the frame's link mesh farthest from
    the link's joint; None when the tip frame is not on its joint (it is the tip then).

    Raises:
        KinematicsError: The frame is on its joint and the link has no mesh that loads.
    """
    frame = model.frames[frame_id]
    if np.linalg.norm(frame.placement.translation) >= TIP_ON_JOINT_M:
        return None
    import trimesh

    dirs = [str(p) for p in model_path.resolve().parents]
    try:
        build = pin.buildGeomFromUrdf if fmt == "urdf" else pin.buildGeomFromMJCF
        geometry = build(model, str(model_path), pin.GeometryType.VISUAL, package_dirs=dirs)
    except (RuntimeError, ValueError) as exc:
        geometry, reason = None, str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    points = []
    for obj in geometry.geometryObjects if geometry is not None else ():
        if obj.parentFrame != frame_id or not obj.meshPath or not Path(obj.meshPath).is_file():
            continue
        mesh = trimesh.load(obj.meshPath, force="mesh")
        vertices = np.asarray(mesh.vertices) * np.asarray(obj.meshScale)
        points.append(vertices @ obj.placement.rotation.T + obj.placement.translation)
    if not points:
        why = f" ({reason})" if geometry is None else ""
        raise KinematicsError(
            f"{model_path.name}: tip '{frame.name}' sits on its joint and its link has no visual "
            f"mesh to take the fingertip from{why}; name a frame at the fingertip"
        )
    in_joint = np.vstack(points)  # the geometry placements are in the joint's frame
    far = in_joint[np.argmax(np.linalg.norm(in_joint, axis=1))]
    return frame.placement.inverse().act(far)


def _tip_effects(chain: FingerChain, g_axes: np.ndarray) -> list[str]:
    """Per driver: the tip's velocity in {G} per radian at the middle of every range (not at
    home: a finger straight at home may hide a joint, Allegro's abduction turns a straight
    finger about its own length)."""
    home = 0.5 * (chain.lower_rad + chain.upper_rad)
    p0 = chain.tip_positions(home[None])[0]
    out = []
    for j, joint in enumerate(chain.joints):
        span = joint.upper_rad - joint.lower_rad
        if span <= 0.0:
            out.append(f"{joint.name}: fixed range")
            continue
        step = 0.01 * span
        q = home.copy()
        q[j] += step
        move = g_axes.T @ (chain.tip_positions(q[None])[0] - p0) / step * 1e3
        out.append(
            f"{joint.name}: +1 rad at mid-range moves the tip ({move[0]:+.1f}, "
            f"{move[1]:+.1f}, {move[2]:+.1f}) mm along {{G}} (x, y, z)"
        )
    return out


def init_hand(
    model_path: str | Path,
    tips: Mapping[str, str],
    output: str | Path,
    base_frame: str | None = None,
    drivers: Mapping[str, str] | None = None,
    name: str | None = None,
) -> InitResult:
    """Write a hand file for ``model_path`` (see the module docstring).

    Args:
        model_path: A URDF or MJCF file.
        tips: role -> tip frame (link, body or site name); ``thumb`` is required.
        output: The hand file to write (atomically).
        base_frame: The frame the chains start from (default: the deepest link above every
            tip).
        drivers: follower -> driver, for mimics whose driver the model names wrongly.
        name: The hand's name (default: the output file's stem).
    """
    model_path = Path(model_path)
    output = Path(output)
    if not model_path.is_file():
        raise KinematicsError(f"{model_path}: model file not found")
    if model_path.suffix.lower() not in MODEL_SUFFIXES:
        raise KinematicsError(
            f"{model_path}: suffix '{model_path.suffix}' unknown ({', '.join(MODEL_SUFFIXES)})"
        )
    for role in tips:
        if role not in ROLES:
            raise KinematicsError(f"--tip {role}=...: unknown role (roles: {', '.join(ROLES)})")
    if "thumb" not in tips:
        raise KinematicsError("a hand needs --tip thumb=LINK")
    model = load_model_file(model_path)
    tip_ids = {r: _frame(model, f, f"tip of {r}", model_path) for r, f in tips.items()}
    if base_frame is None:
        base_frame = _base_frame(model, tip_ids)
    else:
        _frame(model, base_frame, "base", model_path)
    fmt = MODEL_SUFFIXES[model_path.suffix.lower()]
    mimics = model_mimics(model_path.resolve(), fmt)
    joint_names = {model.names[i] for i in range(1, model.njoints)}
    couplings: dict[str, dict] = {}
    for follower, driver in (drivers or {}).items():
        if follower not in mimics:
            raise KinematicsError(
                f"--driver {follower}={driver}: '{follower}' declares no mimic in {model_path.name}"
            )
        if driver not in joint_names:
            raise KinematicsError(
                f"--driver {follower}={driver}: '{driver}' is not a joint of {model_path.name}"
            )
        m = mimics[follower]
        couplings[follower] = {
            "joint": driver,
            "multiplier": m.multiplier,
            "offset": m.offset_rad,
        }
    ordered = [r for r in ROLES if r in tips]
    mesh_tips: dict[str, str] = {}
    reference = _model_reference(model_path, output.parent)
    fingers = []
    for role in ordered:
        spec = {**reference, "base_frame": base_frame, "tip_frame": tips[role]}
        offset = _tip_offset_from_mesh(model, model_path, fmt, tip_ids[role])
        if offset is not None:
            spec["tip_offset"] = [round(float(v), 6) for v in offset]
            mesh_tips[role] = tips[role]
        chain_joints = {
            model.names[j] for j in _joint_path(model, model.frames[tip_ids[role]].parentJoint)
        }
        mine = {k: v for k, v in couplings.items() if k in chain_joints}
        if mine:
            spec["couplings"] = mine
        fingers.append({"role": role, "model": spec})
    doc = {"name": name or output.stem, "length_unit": "m", "angle_unit": "rad", "fingers": fingers}
    body = yaml.safe_dump(doc, sort_keys=False, default_flow_style=False, allow_unicode=True)
    with atomic_text(output) as fh:  # loaded back from where it will live (relative paths)
        fh.write(body)
    try:
        kin = build_hand(load_hand(output))
    except (HandFileError, KinematicsError) as exc:
        output.unlink(missing_ok=True)
        raise KinematicsError(f"{model_path.name}: {exc}") from None
    text = _annotated(model_path, base_frame, kin, body, mesh_tips)
    with atomic_text(output) as fh:
        fh.write(text)
    n_couplings = sum(len(f.couple.followers()) for f in kin.fingers)
    return InitResult(output, base_frame, dict(tips), n_couplings)


def _annotated(
    model_path: Path, base_frame: str, kin, body: str, mesh_tips: Mapping[str, str]
) -> str:
    """The YAML body with the derived facts as comments: a header, then per finger."""
    head = [
        f"# Written by `hhm hand init` from {model_path.name}; lengths m, angles rad.",
        f"# Chains run from '{base_frame}' to each tip; the hand frame is that frame (root:",
        "# identity). The comments below are derived, not read: edit the keys, not them.",
    ]
    lines = body.splitlines()
    out = head[:]
    finger_iter = iter(kin.fingers)
    for line in lines:
        if line.startswith("- role:"):
            chain = next(finger_iter)
            spec = kin.hand.finger(chain.role)
            g_axes = home_frame_axes(chain, spec.planes)
            out.append(f"# {chain.role}: {chain.n_joints} independent joints")
            if chain.role in mesh_tips:
                out.append(
                    f"#   tip_offset: '{mesh_tips[chain.role]}' sits on its joint, so the tip "
                    f"is the point of its visual mesh farthest from the joint"
                )
            for j in chain.joints:
                out.append(
                    f"#   {j.name} [{math.degrees(j.lower_rad):.2f}, "
                    f"{math.degrees(j.upper_rad):.2f}] deg"
                )
            for f, d, m, o in chain.couple.followers():
                out.append(f"#   {f} = {m:+.6g} * {d} {math.degrees(o):+.4f} deg (coupled)")
            for label, axis in zip("xyz", g_axes.T):
                out.append(
                    f"#   {{G}} {label} in the hand frame: ({', '.join(f'{v:+.4f}' for v in axis)})"
                )
            out += [f"#   {e}" for e in _tip_effects(chain, g_axes)]
        out.append(line)
    return "\n".join(out) + "\n"

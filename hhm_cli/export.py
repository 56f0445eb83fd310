"""Hull meshes out of an artifact (trimesh): GLB scenes, or one STL/PLY per hull."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from hhm_cli.artifact import Artifact
from hhm_cli.errors import HhmError

FORMATS: tuple[str, ...] = ("glb", "stl", "ply")

_COLOURS = {
    "index": (31, 119, 180),
    "middle": (44, 160, 44),
    "ring": (214, 39, 40),
    "little": (148, 103, 189),
}


@dataclass(frozen=True)
class ExportResult:
    files: tuple[Path, ...]


def hull_meshes(artifact: Artifact, scaled: bool = True) -> dict[str, trimesh.Trimesh]:
    """Named meshes, metres: ``<side>_<finger>`` hulls and ``<side>_<finger>_scaled`` H_s."""
    meshes: dict[str, trimesh.Trimesh] = {}
    for pair in artifact.pairs:
        rgb = _COLOURS.get(pair.finger, (127, 127, 127))
        for side_name, side in (("master", pair.master), ("slave", pair.slave)):
            hulls = [("", side.hull)] + ([("_scaled", side.scaled)] if scaled else [])
            for suffix, hull in hulls:
                mesh = trimesh.Trimesh(hull.vertices_m, hull.faces, process=False)
                alpha = 90 if suffix else 200
                mesh.visual.face_colors = np.tile([*rgb, alpha], (len(hull.faces), 1))
                meshes[f"{side_name}_{pair.finger}{suffix}"] = mesh
    return meshes


def export_hulls(artifact: Artifact, fmt: str, output: Path) -> ExportResult:
    """Write the hulls: GLB as one scene file; STL and PLY as one file per hull in a folder.

    Raises:
        HhmError: For an unknown format (lists the valid ones).
    """
    if fmt not in FORMATS:
        raise HhmError(f"unknown export format '{fmt}' (valid: {', '.join(FORMATS)})")
    meshes = hull_meshes(artifact)
    if fmt == "glb":
        scene = trimesh.Scene()
        for name, mesh in meshes.items():
            scene.add_geometry(mesh, node_name=name, geom_name=name)
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_bytes(scene.export(file_type="glb"))
        return ExportResult((output,))
    output.mkdir(parents=True, exist_ok=True)
    files = []
    for name, mesh in meshes.items():
        path = output / f"{name}.{fmt}"
        mesh.export(path, file_type=fmt)
        files.append(path)
    return ExportResult(tuple(files))

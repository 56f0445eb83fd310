"""Hull meshes out of an artifact (trimesh): one GLB scene, STL or PLY file, or one per hull."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from hhm_cli.atomic import atomic_path
from hhm_cli.build.artifact import Artifact
from hhm_cli.errors import HhmError
from hhm_cli.view.colours import pair_colour, rgb

FORMATS: tuple[str, ...] = ("glb", "stl", "ply")


@dataclass(frozen=True)
class ExportResult:
    files: tuple[Path, ...]


def hull_meshes(artifact: Artifact, scaled: bool = True) -> dict[str, trimesh.Trimesh]:
    """Named meshes, metres: ``<side>_<finger>`` hulls and ``<side>_<finger>_scaled`` H_s."""
    meshes: dict[str, trimesh.Trimesh] = {}
    for pair in artifact.pairs:
        colour = rgb(pair_colour(pair.finger))
        for side_name, side in (("master", pair.master), ("slave", pair.slave)):
            hulls = [("", side.hull)] + ([("_scaled", side.scaled)] if scaled else [])
            for suffix, hull in hulls:
                mesh = trimesh.Trimesh(hull.vertices_m, hull.faces, process=False)
                alpha = 90 if suffix else 200
                mesh.visual.face_colors = np.tile([*colour, alpha], (len(hull.faces), 1))
                meshes[f"{side_name}_{pair.finger}{suffix}"] = mesh
    return meshes


def export_hulls(artifact: Artifact, fmt: str, output: Path) -> ExportResult:
    """Write the hulls. A path ending in ``.<fmt>`` gets every hull in one file (GLB as a
    scene of named nodes, STL and PLY as one mesh); for STL and PLY any other path is a folder
    with one file per hull. Files are written atomically.

    Raises:
        HhmError: An unknown format (lists the valid ones), or GLB to a path not ending .glb.
    """
    if fmt not in FORMATS:
        raise HhmError(f"unknown export format '{fmt}' (valid: {', '.join(FORMATS)})")
    meshes = hull_meshes(artifact)
    output = Path(output)
    if output.suffix.lower() == f".{fmt}":
        if fmt == "glb":
            scene = trimesh.Scene()
            for name, mesh in meshes.items():
                scene.add_geometry(mesh, node_name=name, geom_name=name)
            data = scene.export(file_type="glb")
        else:
            data = trimesh.util.concatenate(list(meshes.values())).export(file_type=fmt)
        _write(output, data)
        return ExportResult((output,))
    if fmt == "glb" or output.suffix.lower() in {f".{f}" for f in FORMATS}:
        raise HhmError(
            f"{output}: a {fmt} export goes to a file named *.{fmt}"
            + ("" if fmt == "glb" else " or to a folder")
        )
    files = []
    for name, mesh in meshes.items():
        path = output / f"{name}.{fmt}"
        _write(path, mesh.export(file_type=fmt))
        files.append(path)
    return ExportResult(tuple(files))


def _write(path: Path, data: bytes | str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data if isinstance(data, bytes) else data.encode())

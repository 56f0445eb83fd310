"""The offline build and its artifact: ``hhm build``, ``inspect``, ``export``, ``plot``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from hhm_cli.cli.common import (
    PairMasterOption,
    app,
    or_exit,
    stage_progress,
    summary_table,
)


@app.command("build")
def build_cmd(
    pair_file: Annotated[
        Path | None, typer.Argument(help="Pair file (default: hands/paradigmatic_ubhand.yaml).")
    ] = None,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Artifact path (default: cache/).")
    ] = None,
    granularity_mm: Annotated[
        float | None, typer.Option("--granularity-mm", help="Voxel size d (eq. 4).")
    ] = None,
    scale: Annotated[
        float | None,
        typer.Option(
            "--scale", help="Hull scale s (eq. 9) of every pair (the file's scale_by_finger too)."
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Rebuild even if up to date.")] = False,
    master: PairMasterOption = None,
) -> None:
    """Precompute the thumb-finger workspaces, hulls and frames into one HDF5 artifact."""
    from hhm_cli.build.builder import ensure_artifact

    progress, update = stage_progress()
    with progress:
        result = or_exit(
            lambda: ensure_artifact(
                pair_file,
                output,
                None if granularity_mm is None else granularity_mm / 1000.0,
                scale,
                force,
                update,
                master,
            )
        )
    state = "up to date, reused" if result.reused else f"built in {result.seconds:.1f} s"
    typer.echo(f"artifact {result.path} ({state})")
    typer.echo(summary_table(result.summary()))
    for finger, why in result.artifact.excluded.items():
        typer.echo(f"left out: thumb-{finger}: {why}")
    for note in result.artifact.notes:
        typer.echo(f"note: {note}")


@app.command("inspect")
def inspect_cmd(
    artifact_path: Annotated[Path, typer.Argument(help="An artifact (.h5).")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Summarise an artifact: parameters, inputs, and per pair voxels, hulls, centroids, b."""
    from dataclasses import asdict

    from hhm_cli.build.artifact import read_artifact
    from hhm_cli.build.builder import summarise
    from hhm_cli.mapping.mapper import inspect_orientation

    artifact = or_exit(lambda: read_artifact(artifact_path))
    rows = summarise(artifact)
    if as_json:
        doc = {
            "path": str(artifact_path),
            "pair_name": artifact.pair_name,
            "format_version": artifact.format_version,
            "hhm_version": artifact.hhm_version,
            "created_utc": artifact.created_utc,
            "input_sha256": artifact.input_sha256,
            "build_seconds": artifact.build_seconds,
            "params": artifact.params.as_dict(),
            "inputs": [
                {"role": i.role, "path": i.path, "sha256": i.sha256} for i in artifact.inputs
            ],
            "pairs": [asdict(r) for r in rows],
            "excluded": dict(artifact.excluded),
            "notes": list(artifact.notes),
        }
        typer.echo(json.dumps(doc, indent=2))
        return
    p = artifact.params
    typer.echo(
        f"artifact {artifact_path}: pair {artifact.pair_name}, format {artifact.format_version}, "
        f"hhm {artifact.hhm_version}, built {artifact.created_utc} "
        f"in {artifact.build_seconds:.1f} s"
    )
    typer.echo(
        f"d = {p.granularity_m * 1e3:g} mm, s = {p.scale:g}"
        + "".join(f" ({f}: {v:g})" for f, v in p.finger_scales)
        + f", tip step {p.tip_step_m * 1e3:g} mm, "
        f"master sampled within its limits ± {math.degrees(p.master_limit_margin_rad):g} deg "
        f"and its person_limits, inputs sha256 {artifact.input_sha256[:12]}"
    )
    for item in artifact.inputs:
        typer.echo(f"  {item.role:12s} {item.sha256[:12]}  {item.path}")
    typer.echo(summary_table(rows))
    for finger, why in artifact.excluded.items():
        typer.echo(f"left out: thumb-{finger}: {why}")
    for note in artifact.notes:
        typer.echo(f"note: {note}")
    mismatch, why = or_exit(lambda: inspect_orientation(artifact_path))
    if mismatch is None:
        typer.echo(f"orientation mismatch not computed: {why}")
        return
    typer.echo(
        f"orientation input vs the joint map's own tip orientation (eqs. 18-19), over "
        f"{mismatch.samples} random master poses, median / max deg:"
    )
    for role, med in mismatch.median_rad.items():
        typer.echo(
            f"  {role:8s} {math.degrees(med):7.2f} / {math.degrees(mismatch.max_rad[role]):7.2f}"
        )


@app.command("export")
def export_cmd(
    artifact_path: Annotated[Path, typer.Argument(help="An artifact (.h5).")],
    fmt: Annotated[str, typer.Option("--format", help="glb, stl or ply.")] = "glb",
    output: Annotated[
        Path | None,
        typer.Option(
            "-o",
            "--output",
            help="A file named .<format> (all hulls in one), or for stl and ply a folder "
            "(one file per hull).",
        ),
    ] = None,
) -> None:
    """Write the hulls H and H_s of every pair as meshes (trimesh)."""
    from hhm_cli.build.artifact import read_artifact
    from hhm_cli.view.export import export_hulls

    artifact = or_exit(lambda: read_artifact(artifact_path))
    default = artifact_path.with_suffix(".glb") if fmt == "glb" else artifact_path.with_suffix("")
    result = or_exit(lambda: export_hulls(artifact, fmt, output or default))
    for f in result.files:
        typer.echo(str(f))


@app.command("plot")
def plot_cmd(
    artifact_path: Annotated[Path, typer.Argument(help="An artifact (.h5).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG file.")] = Path("hulls.png"),
    pair: Annotated[
        Path | None, typer.Option("--pair", help="Pair file for the hands (default: recorded).")
    ] = None,
) -> None:
    """Draw master and slave hulls per pair with centroids, {G} axes and the hands (Fig. 5)."""
    from hhm_cli.build.artifact import read_artifact
    from hhm_cli.view.plot import plot_artifact

    artifact = or_exit(lambda: read_artifact(artifact_path))
    path, note = or_exit(lambda: plot_artifact(artifact, output, pair))
    if note:
        typer.echo(f"hhm: {note}", err=True)
    typer.echo(str(path))

"""Generated motions and their measurement: ``hhm motion``, ``evaluate``, ``compare``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from hhm_cli.cli.common import (
    CsvOutputOption,
    MasterHandOption,
    PinchKindOption,
    app,
    evaluate_app,
    exit_with,
    motion_app,
    or_exit,
    stage_progress,
)
from hhm_cli.errors import HhmError


@motion_app.command("tips-to-tips")
def motion_tips(
    samples: Annotated[int, typer.Option("--samples", help="Frames (801: the reference).")] = 801,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="CSV file (default: stdout).")
    ] = None,
) -> None:
    """The paper's Fig. 6 motion: rest, thumb to each fingertip and back (801 or 8000 frames)."""
    from hhm_cli.evaluation.motion import tips_to_tips
    from hhm_cli.io.csvio import write_joint_csv, write_rows

    motion = or_exit(lambda: tips_to_tips(samples))
    if output is None:
        write_rows(sys.stdout, motion.joint_names, motion.q)
    else:
        write_joint_csv(output, motion.joint_names, motion.q)


def _write_motion(motion, output: Path | None) -> None:
    from hhm_cli.io.csvio import write_joint_csv, write_rows

    if output is None:
        write_rows(sys.stdout, motion.joint_names, motion.q)
    else:
        write_joint_csv(output, motion.joint_names, motion.q)


@motion_app.command("pinches")
def motion_pinches(
    count: Annotated[int, typer.Option("--count", help="Pinch motions, one after another.")] = 1,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the first motion (then +1).")] = 0,
    finger: Annotated[
        str | None, typer.Option("--finger", help="Pinch this finger (default: drawn).")
    ] = None,
    frames: Annotated[int, typer.Option("--frames", help="Rows per motion (odd).")] = 401,
    kind: PinchKindOption = "pinch",
    master: MasterHandOption = None,
    output: CsvOutputOption = None,
) -> None:
    """Rest -> a random reachable pinch (or tripod, or two at once) -> rest, per seed; contact
    rows on stderr."""
    import numpy as np

    from hhm_cli.evaluation.motion import concatenate, master_kinematics, pinch_motion

    if count < 1:
        exit_with(HhmError(f"--count must be at least 1, got {count}"))
    hand = or_exit(lambda: master_kinematics(master))
    motions = [
        or_exit(lambda s=s: pinch_motion(hand, np.random.default_rng(s), finger, frames, kind=kind))
        for s in range(seed, seed + count)
    ]
    motion = concatenate(motions)
    or_exit(lambda: _write_motion(motion, output))
    for n, row in enumerate(motion.contact_rows):
        touching = "+".join(motion.fingers_at(n))
        typer.echo(f"hhm: seed {seed + n}: thumb-{touching} contact at row {row}", err=True)


@motion_app.command("random")
def motion_random(
    seed: Annotated[int, typer.Option("--seed", help="Seed of the path.")] = 0,
    keys: Annotated[int, typer.Option("--keys", help="Random key configurations.")] = 8,
    frames_per_key: Annotated[
        int, typer.Option("--frames-per-key", help="Rows between keys.")
    ] = 100,
    master: MasterHandOption = None,
    output: CsvOutputOption = None,
) -> None:
    """A smooth random path through the master workspace, within the limits."""
    import numpy as np

    from hhm_cli.evaluation.motion import master_kinematics, random_motion

    if keys < 1 or frames_per_key < 1:
        exit_with(
            HhmError(
                f"--keys and --frames-per-key must be at least 1, got {keys}, {frames_per_key}"
            )
        )
    hand = or_exit(lambda: master_kinematics(master))
    motion = random_motion(hand, np.random.default_rng(seed), keys, frames_per_key)
    or_exit(lambda: _write_motion(motion, output))


@evaluate_app.command("pinches")
def evaluate_pinches_cmd(
    count: Annotated[int, typer.Option("--count", help="Generated pinch motions.")] = 20,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the first (then +1).")] = 0,
    finger: Annotated[str | None, typer.Option("--finger", help="Only this finger.")] = None,
    kind: PinchKindOption = "pinch",
    pair: Annotated[Path | None, typer.Option("--pair", help="Pair file.")] = None,
    artifact: Annotated[Path | None, typer.Option("--artifact", help="Artifact.")] = None,
    floor: Annotated[
        bool,
        typer.Option(
            "--floor",
            help="Also the least step ratio any mapping, and the paper's hybrid, could have "
            "given the band (single pinches; a few seconds a motion).",
        ),
    ] = False,
) -> None:
    """Per generated pinch: slave gap at contact, step ratios, largest k step; then the worst."""
    if floor and kind != "pinch":
        exit_with(HhmError(f"--floor needs --kind pinch (a single pinch), got '{kind}'"))
    from hhm_cli.evaluation.pinches import evaluate_pinches
    from hhm_cli.io.batch import load_mapper

    progress, update = stage_progress()
    with progress:
        mapper = or_exit(lambda: load_mapper(artifact, pair, update))
    seeds = list(range(seed, seed + count))
    outcomes = or_exit(lambda: evaluate_pinches(mapper, seeds, finger, kind=kind, floor=floor))
    roles = list(mapper.slave.slices)
    typer.echo(
        f"{'seed':>6s} {'finger':13s} {'gap mm':>8s} {'master':>8s} "
        + " ".join(f"{r:>7s}" for r in roles)
        + f" {'max dk':>7s}"
        + (f" {'floor':>7s} {'paper T':>7s} {'paper F':>7s}" if floor else "")
    )
    for o in outcomes:
        ratios = " ".join(f"{o.step_ratio[r]:7.2f}" for r in roles)
        floors = ""
        if o.floor is not None:
            paper = o.floor.paper_ratios
            floors = (
                f" {o.floor.any_ratio:7.2f} {paper.get('thumb', 0.0):7.2f}"
                f" {paper.get(o.floor.finger, 0.0):7.2f}"
            )
        typer.echo(
            f"{o.seed:6d} {o.finger:13s} {o.gap_mm:8.3f} {o.master_gap_mm:8.3f} {ratios} "
            f"{o.max_gain_step:7.3f}{floors}"
        )
    gaps = [o.gap_mm for o in outcomes]
    what = "gap"
    if kind != "pinch":  # the thumb between two tips: as far from each as the master's
        gaps, what = [abs(o.gap_mm - o.master_gap_mm) for o in outcomes], "gap off the master's"
    typer.echo(
        f"worst: {what} {max(gaps):.3f} mm (median {sorted(gaps)[len(gaps) // 2]:.3f}), "
        f"step ratio {max(o.worst_step_ratio for o in outcomes):.2f}x, "
        f"k step {max(o.max_gain_step for o in outcomes):.3f}"
    )
    if floor:
        any_floor = [o.floor.any_ratio for o in outcomes]
        paper = [max(o.floor.paper_ratios.values(), default=0.0) for o in outcomes]
        finger_only = [o.floor.paper_ratios.get(o.floor.finger, 0.0) for o in outcomes]
        typer.echo(
            f"step floor: any mapping {max(any_floor):.2f}x ({sum(r > 5 for r in any_floor)} "
            f"above 5x), the paper's hybrid {max(paper):.2f}x ({sum(r > 5 for r in paper)} above "
            f"5x; the finger alone, whatever the thumb map: {sum(r > 5 for r in finger_only)})"
        )


@app.command("compare")
def compare_cmd(
    output: Annotated[Path, typer.Option("-o", "--output", help="Output folder.")],
    motion: Annotated[
        Path | None, typer.Option("--motion", help="Master CSV (default: 8000-frame tips-to-tips).")
    ] = None,
    pair: Annotated[Path | None, typer.Option("--pair", help="Pair file.")] = None,
    artifact: Annotated[Path | None, typer.Option("--artifact", help="Artifact.")] = None,
    poses: Annotated[
        bool, typer.Option("--poses", help="Also the gestures and grasps (Figs. 8-9).")
    ] = False,
) -> None:
    """Hybrid vs direct joint, direct Cartesian and virtual-object mappings (Figs. 6-7)."""
    from hhm_cli.evaluation.compare import run_comparison, run_poses, write_report
    from hhm_cli.evaluation.motion import tips_to_tips
    from hhm_cli.io.batch import load_mapper
    from hhm_cli.io.csvio import read_joint_csv

    progress, update = stage_progress()
    with progress:
        mapper = or_exit(lambda: load_mapper(artifact, pair, update))
        if motion is None:
            m = tips_to_tips(8000)
            q, labels, name = m.q, m.pair, "tips-to-tips, 8000 frames"
        else:
            q = or_exit(lambda: read_joint_csv(motion, mapper.master_joint_names))
            labels, name = None, motion.name
        title = f"{mapper.pair.name}: {name}"
        result = or_exit(lambda: run_comparison(mapper, q, labels, update))
        report = write_report(result, output, title)
        files = list(report.files)
        if poses:
            files += run_poses(mapper, output / "poses")[1]
    for f in files:
        typer.echo(str(f))

"""Mapping recordings and the inputs around it: ``hhm map``, ``fit``, ``glove``, ``track``,
``calibrate``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from hhm_cli.cli.common import (
    CsvOutputOption,
    FitOption,
    HandOption,
    MasterHandOption,
    PairMasterOption,
    RateOption,
    SmoothAccelOption,
    SmoothOption,
    StageProgress,
    TouchOption,
    app,
    exit_with,
    or_exit,
    stage_progress,
)


@app.command("map")
def map_cmd(
    file: Annotated[str, typer.Argument(help="Master joint CSV (radians, header of names), or -.")],
    output: Annotated[
        str | None, typer.Option("-o", "--output", help="Output CSV (default: stdout; - too).")
    ] = None,
    artifact: Annotated[
        Path | None, typer.Option("--artifact", help="Artifact (default: build/reuse the pair's).")
    ] = None,
    pair: Annotated[
        Path | None, typer.Option("--pair", help="Pair file (default: the seed pair).")
    ] = None,
    with_gains: Annotated[
        bool, typer.Option("--with-gains", help="Add k per pair and the thumb's pair.")
    ] = False,
    skip_bad_rows: Annotated[
        bool, typer.Option("--skip-bad-rows", help="Report and skip bad rows instead of stopping.")
    ] = False,
    actuated_only: Annotated[
        bool,
        typer.Option(
            "--actuated-only",
            help="Output the slave's independent joints only (default: every joint, the "
            "followers of coupled joints computed from their drivers).",
        ),
    ] = False,
    input_kind: Annotated[
        str,
        typer.Option(
            "--input", help="joints (radians) or keypoints (MediaPipe/OpenXR, fitted first)."
        ),
    ] = "joints",
    units: Annotated[str, typer.Option("--units", help="Keypoint unit: m or mm.")] = "m",
    smooth: SmoothOption = 0.0,
    smooth_accel: SmoothAccelOption = None,
    rate: RateOption = None,
    touch: TouchOption = True,
    fit: FitOption = "person",
    hand: HandOption = "right",
    master: PairMasterOption = None,
) -> None:
    """Map master joint trajectories to slave joints (stdin/stdout with -)."""
    from hhm_cli.atomic import check_writable
    from hhm_cli.errors import InputDataError
    from hhm_cli.io.batch import load_mapper, map_file, map_stream, map_stream_to_file
    from hhm_cli.io.csvio import open_stdin

    if input_kind not in ("joints", "keypoints"):
        exit_with(InputDataError(f"--input {input_kind}: unknown (valid: joints, keypoints)"))
    to_file = output not in (None, "-")
    if to_file:  # before a build or a long batch, not after
        or_exit(lambda: check_writable(output))
    source = or_exit(open_stdin) if file == "-" and input_kind == "joints" else None
    from hhm_cli.fitting.fit import fit_options_from

    fit_options = or_exit(lambda: fit_options_from(fit, hand))  # before any build
    progress, update = stage_progress()
    with progress:
        mapper = or_exit(lambda: load_mapper(artifact, pair, update, master))

    def on_bad(row) -> None:
        typer.echo(f"hhm: skipped {row.problem}", err=True)

    if input_kind == "keypoints":
        from hhm_cli.io.batch import KeypointMapOptions, map_keypoint_file

        target = output if to_file else sys.stdout
        from hhm_cli.fitting.tracking import smoothing_from

        smoothing = or_exit(lambda: smoothing_from(smooth, smooth_accel, rate, touch))
        options = KeypointMapOptions(
            units, with_gains, actuated_only, skip_bad_rows, on_bad, smoothing, fit_options
        )
        report = or_exit(lambda: map_keypoint_file(mapper, file, target, options))
    elif source is not None:
        if to_file:
            report = or_exit(
                lambda: map_stream_to_file(
                    mapper,
                    source,
                    Path(output),
                    with_gains,
                    skip_bad_rows,
                    on_bad_row=on_bad,
                    actuated_only=actuated_only,
                )
            )
        else:
            report = or_exit(
                lambda: map_stream(
                    mapper,
                    source,
                    sys.stdout,
                    with_gains,
                    skip_bad_rows,
                    on_bad_row=on_bad,
                    actuated_only=actuated_only,
                )
            )
    else:
        report = or_exit(
            lambda: map_file(
                mapper,
                file,
                output if to_file else sys.stdout,
                with_gains,
                skip_bad_rows,
                actuated_only,
            )
        )
        for row in report.skipped:
            on_bad(row)
    typer.echo(f"hhm: {report.summary()}", err=True)


@app.command("fit")
def fit_cmd(
    keypoints: Annotated[
        str, typer.Argument(help="Keypoint CSV (MediaPipe or OpenXR), or - for stdin.")
    ],
    output: CsvOutputOption = None,
    master: MasterHandOption = None,
    units: Annotated[str, typer.Option("--units", help="Unit of the keypoints: m or mm.")] = "m",
    with_residuals: Annotated[
        bool, typer.Option("--with-residuals", help="Add each finger's fit residual (m).")
    ] = False,
    smooth: SmoothOption = 0.0,
    smooth_accel: SmoothAccelOption = None,
    rate: RateOption = None,
    touch: TouchOption = True,
    fit: FitOption = "person",
    hand_side: HandOption = "right",
) -> None:
    """Master joints from hand-tracking keypoints (radians, header of names): the palm by a
    rigid fit, then each finger by bounded least squares, frame to frame."""
    import numpy as np

    from hhm_cli.fitting.fit import fit_options_from
    from hhm_cli.fitting.tracking import smoothing_from
    from hhm_cli.io.csvio import write_joint_csv, write_rows
    from hhm_cli.io.keypoint_csv import fit_keypoint_file, master_hand

    smoothing = or_exit(lambda: smoothing_from(smooth, smooth_accel, rate, touch))
    fit_options = or_exit(lambda: fit_options_from(fit, hand_side))
    hand = or_exit(lambda: master_hand(master))
    fitted = or_exit(lambda: fit_keypoint_file(keypoints, hand, units, smoothing, fit_options))
    header, rows = list(hand.joint_names), fitted.q
    if with_residuals:
        header += [f"residual_{r}_m" for r in fitted.roles]
        rows = np.hstack([fitted.q, fitted.residual_m])
    if output is None:
        write_rows(sys.stdout, header, rows)
    else:
        write_joint_csv(output, header, rows)
    text = f"hhm fit: {len(fitted.q)} frames"
    if fitted.frames_out_of_limits:
        joints = ", ".join(f"{k}: {v}" for k, v in sorted(fitted.out_of_limits_by_joint.items()))
        text += (
            f"; {fitted.frames_out_of_limits} frames' keypoints asked for master joints beyond "
            f"the model limits (fitted past them within a person's range, or held at a "
            f"limit; {joints})"
        )
    typer.echo(text, err=True)


@app.command("glove")
def glove_cmd(
    glove_csv: Annotated[
        str, typer.Argument(help="A glove's angle CSV (a header of its channels), or - for stdin.")
    ],
    output: CsvOutputOption = None,
    glove: Annotated[
        str,
        typer.Option(
            "--glove",
            help="Mapping file of channels to master joints: a shipped name or a YAML file.",
        ),
    ] = "manus_ergonomics",
    master: MasterHandOption = None,
) -> None:
    """Master joints (radians) from a data glove's joint angles, through a mapping file; row
    by row, so that `hhm glove - | hhm map -` maps a glove live."""
    from hhm_cli.fitting.glove import load_glove_map
    from hhm_cli.io.glove_csv import convert_glove_file

    if output is not None:
        from hhm_cli.atomic import check_writable

        or_exit(lambda: check_writable(output))
    mapping = or_exit(lambda: load_glove_map(glove, master))
    report = or_exit(lambda: convert_glove_file(glove_csv, mapping, output, sys.stdout))
    typer.echo(f"hhm glove: {report.summary()}", err=True)


@app.command("track")
def track_cmd(
    video: Annotated[
        str | None, typer.Argument(help="Video file (any format OpenCV reads).")
    ] = None,
    camera: Annotated[
        int | None, typer.Option("--camera", help="Camera index instead of a video (0, 1, ...).")
    ] = None,
    output: CsvOutputOption = None,
    hand: HandOption = "right",
    mirrored: Annotated[
        bool,
        typer.Option(
            "--mirrored", help="The frames are a mirrored selfie view (MediaPipe's convention)."
        ),
    ] = False,
    frames: Annotated[
        int | None, typer.Option("--frames", help="Stop after this many frames.")
    ] = None,
) -> None:
    """Hand keypoints from a video or a camera (MediaPipe Hands world landmarks, metres) as a
    keypoint CSV: `hhm track VIDEO | hhm map - --input keypoints`. Needs hhm[track]."""
    from hhm_cli.atomic import atomic_text
    from hhm_cli.errors import InputDataError
    from hhm_cli.io.track import track

    if (video is None) == (camera is None):
        exit_with(InputDataError("give a video file or --camera N (one of them)"))
    source = video if video is not None else camera
    import os

    # the tracker's native runtime has its fd 2 redirected while it runs: the progress
    # writes to the terminal's own copy
    terminal = os.fdopen(os.dup(2), "w")
    progress = StageProgress(terminal)
    update = progress.update

    def run():
        if output is None:
            return track(source, sys.stdout, hand, mirrored, frames, step)
        with atomic_text(output) as sink:
            return track(source, sink, hand, mirrored, frames, step)

    def step(done: int, total: int | None) -> None:
        if total:
            update("tracking frames", min(1.0, done / total))

    with progress:
        report = or_exit(run)
    terminal.close()
    typer.echo(report.summary(), err=True)


@app.command("calibrate")
def calibrate_cmd(
    file: Annotated[Path, typer.Argument(help="Keypoint CSV (MediaPipe or OpenXR columns).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Operator hand file (YAML).")],
    master: Annotated[
        Path | None, typer.Option("--master", help="Master hand file (default: the seed's).")
    ] = None,
    units: Annotated[str, typer.Option("--units", help="Keypoint unit: m or mm.")] = "m",
) -> None:
    """Write a master hand file with the operator's segment lengths and finger bases."""
    from hhm_cli.io.keypoint_csv import calibrate_file

    result, path = or_exit(lambda: calibrate_file(file, output, master, units))
    for role, ratios in result.segment_ratio.items():
        shown = ", ".join(f"{r:.3f}" for r in ratios)
        typer.echo(
            f"hhm calibrate: {role}: segments x {shown}; base moved "
            f"{result.base_shift_m[role] * 1e3:.1f} mm",
            err=True,
        )
    typer.echo(
        f"hhm calibrate: {result.frames_used} frames used, {result.frames_skipped} left out",
        err=True,
    )
    typer.echo(str(path))

"""Joint CSV in, mapped slave CSV out: the library behind ``hhm map``.

From a file the frames are mapped in one ``map_batch``; from a stream (stdin) row by row with
``map`` (IK warm-started frame to frame), each output row flushed, so that
``producer | hhm map - | consumer`` works live.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np

from hhm_cli.atomic import atomic_text
from hhm_cli.errors import InputDataError
from hhm_cli.io.csvio import BadRow, JointCsvReader, format_row, read_joint_csv, write_joint_csv
from hhm_cli.mapping.mapper import BatchResult, HybridMapper, MappingCounters

if TYPE_CHECKING:
    from hhm_cli.fitting.fit import FitOptions
    from hhm_cli.fitting.tracking import Smoothing


@dataclass(frozen=True)
class MapReport:
    """What a mapping run did, for the closing line on stderr."""

    frames: int
    skipped: tuple[BadRow, ...] = ()
    frames_out_of_limits: int = 0
    out_of_limits_by_joint: dict[str, int] = field(default_factory=dict)
    ik_not_converged: int = 0
    input_kind: str = "joints"
    """``keypoints``: the limits were asked past by the keypoints, and fitted at them."""

    def summary(self) -> str:
        text = f"mapped {self.frames} frames"
        if self.skipped:
            text += f", skipped {len(self.skipped)} bad rows"
        if self.frames_out_of_limits:
            joints = ", ".join(f"{k}: {v}" for k, v in sorted(self.out_of_limits_by_joint.items()))
            if self.input_kind == "keypoints":
                text += (
                    f"; {self.frames_out_of_limits} frames' keypoints asked for master joints "
                    f"beyond the model limits (fitted past them within a person's range, or "
                    f"held at a limit; {joints})"
                )
            else:
                text += (
                    f"; {self.frames_out_of_limits} frames had master joints outside the model "
                    f"limits (mapped as given; {joints})"
                )
        if self.ik_not_converged:
            text += (
                f"; {self.ik_not_converged} IK solves stopped at the iteration limit before "
                f"converging (their joints are within limits; mapping.max_iterations sets the "
                f"limit)"
            )
        return text


def load_mapper(
    artifact: str | Path | None = None,
    pair_file: str | Path | None = None,
    progress: Callable[[str, float], None] | None = None,
    master_file: str | Path | None = None,
) -> HybridMapper:
    """A mapper from an artifact, or from the (built or reused) default artifact of a pair.

    On a machine that has not compiled the mapping kernels yet, they compile in a second
    process while the artifact builds (:mod:`hhm_cli.io.warmup`), or here, with a progress
    line, when there is nothing to build. ``master_file``: a master hand file in place of the
    pair's (an operator's, from ``hhm calibrate``)."""
    from hhm_cli.io.warmup import COMPILE_STAGE, with_compile_overlapped
    from hhm_cli.mapping.pipeline import kernels_cached

    if artifact is not None:
        if progress is not None and not kernels_cached():
            progress(COMPILE_STAGE, 0.0)
        return HybridMapper.from_files(artifact, pair_file, master_file)
    from hhm_cli.build.builder import ensure_artifact

    result = with_compile_overlapped(
        lambda: ensure_artifact(pair_file, progress=progress, master=master_file), progress
    )
    if progress is not None and not kernels_cached():
        progress(COMPILE_STAGE, 0.0)
    return HybridMapper(result.artifact, _pair(pair_file, master_file))


def _pair(pair_file, master_file=None):
    from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, load_pair

    return load_pair(pair_file or DEFAULT_PAIR_FILE, master=master_file)


def output_header(mapper: HybridMapper, with_gains: bool, actuated_only: bool = False) -> list[str]:
    header = list(mapper.output_joint_names(actuated_only))
    if with_gains:
        header += [f"k_{p}" for p in mapper.pair_fingers] + ["thumb_pair"]
    return header


def _gain_cells(mapper: HybridMapper, result: BatchResult, i: int) -> str:
    tp = int(result.thumb_pair[i])
    name = mapper.pair_fingers[tp] if tp >= 0 else "none"
    return ",".join(f"{v:.12g}" for v in result.k[i]) + f",{name}"


def _report(
    mapper: HybridMapper, before: MappingCounters, skipped, input_kind: str = "joints"
) -> MapReport:
    """The run's report from the mapper's own counters (the one place frames are counted)."""
    run = mapper.counters.since(before)
    return MapReport(
        frames=run.frames,
        skipped=tuple(skipped),
        frames_out_of_limits=run.frames_out_of_limits,
        out_of_limits_by_joint=dict(run.by_joint),
        ik_not_converged=run.ik_not_converged,
        input_kind=input_kind,
    )


def map_file(
    mapper: HybridMapper,
    input_path: str | Path,
    output: str | Path | TextIO,
    with_gains: bool = False,
    skip_bad_rows: bool = False,
    actuated_only: bool = False,
) -> MapReport:
    """Map a whole CSV file in one batch; write a file atomically, or to a text stream."""
    bad: list[BadRow] | None = [] if skip_bad_rows else None
    q = read_joint_csv(input_path, mapper.master_joint_names, bad)
    return map_joints(mapper, q, output, with_gains, actuated_only, bad or ())


@dataclass(frozen=True)
class KeypointMapOptions:
    """How :func:`map_keypoint_file` and :func:`map_keypoint_stream` fit and write."""

    units: str = "m"
    """The unit the keypoint CSV carries (``m`` or ``mm``)."""
    with_gains: bool = False
    actuated_only: bool = False
    skip_bad_rows: bool = False
    on_bad_row: Callable[[BadRow], None] | None = None
    smoothing: Smoothing | None = None
    """The fit's smoothing of noisy keypoints (None: each frame on its own); rows are
    ``smoothing.rate_hz`` apart in time."""
    fit: FitOptions | None = None
    """How the keypoints become master joints (None: the defaults, for a tracked person)."""


def map_keypoint_file(
    mapper: HybridMapper,
    input_path: str | Path,
    output: str | Path | TextIO,
    options: KeypointMapOptions = KeypointMapOptions(),
) -> MapReport:
    """Fit and map a keypoint CSV (a file, or standard input for ``-``) row by row, as a
    stream: each output row is flushed as soon as its frame is mapped, so the command sits
    in a live pipeline. A file output appears whole or not at all."""
    from hhm_cli.io.keypoint_csv import open_keypoint_source

    stream, source = open_keypoint_source(input_path)
    to_file = isinstance(output, (str, Path))
    try:
        with atomic_text(output) if to_file else contextlib.nullcontext(output) as sink:
            return map_keypoint_stream(mapper, stream, sink, source, options)
    finally:
        if source != "<stdin>":
            stream.close()


def map_keypoint_stream(
    mapper: HybridMapper,
    stream,
    sink: TextIO,
    source: str = "<stdin>",
    options: KeypointMapOptions = KeypointMapOptions(),
) -> MapReport:
    """Keypoint rows in, slave rows out, one at a time: each frame is fitted to the master
    (warm-started from the last good one), then mapped. A frame the fit cannot use (a lost
    keypoint, a flat palm, a hand 1000x off) stops the run naming its line, or with
    ``skip_bad_rows`` is reported, counted and skipped, and the next frame is mapped. With
    ``with_gains`` each row also carries k per pair, the thumb's pair, and each finger's fit
    residual (``fit_residual_<finger>_m``). ``options.smoothing`` filters noisy keypoints
    (:mod:`hhm_cli.fitting.tracking`); a skipped row still takes its time."""
    units, with_gains, actuated_only = options.units, options.with_gains, options.actuated_only
    skip_bad_rows, on_bad_row = options.skip_bad_rows, options.on_bad_row
    smoothing = options.smoothing
    from hhm_cli.fitting.fit import FitOptions, KeypointFitter
    from hhm_cli.fitting.layouts import UNITS
    from hhm_cli.io.keypoint_csv import KeypointCsvReader

    if units not in UNITS:
        raise InputDataError(f"unknown unit '{units}' (valid: {', '.join(UNITS)})")
    reader = KeypointCsvReader(stream, source)
    fit = options.fit if options.fit is not None else FitOptions()
    fitter = KeypointFitter(
        mapper.master, reader.layout, UNITS[units], smoothing, fit, mapper.master_contact_regions()
    )
    period = 1.0 / smoothing.rate_hz if smoothing is not None else 0.0
    header = output_header(mapper, with_gains, actuated_only)
    if with_gains:
        header += [f"fit_residual_{r}_m" for r in fitter.roles]
    sink.write(",".join(header) + "\n")
    sink.flush()
    bad: list[BadRow] = []
    before = copy.deepcopy(mapper.counters)
    mapper.reset()

    def skip(row: BadRow) -> None:
        bad.append(row)
        if on_bad_row is not None:
            on_bad_row(row)

    for row in reader.rows(bad if skip_bad_rows else None, on_bad_row):
        try:
            fitted = fitter.fit(row.points, frame=row.line, time_s=row.line * period)
        except InputDataError as exc:
            problem = f"{source}: line {row.line}: {str(exc).removeprefix(f'frame {row.line}: ')}"
            if not skip_bad_rows:
                raise InputDataError(problem) from None
            skip(BadRow(row.line, problem))
            continue
        frame = mapper.map(fitted.q)  # counts the joints past the model limits
        mapper.counters.record_fitted(fitted.excursions, frame.master_out_of_limits)
        line_out = format_row(mapper.output_joints(frame.q_slave, actuated_only))
        if with_gains:
            k = ",".join(f"{frame.k[p]:.12g}" for p in mapper.pair_fingers)
            res = ",".join(f"{fitted.residual_m[r]:.6g}" for r in fitter.roles)
            line_out += f",{k},{frame.thumb_pair or 'none'},{res}"
        sink.write(line_out + "\n")
        sink.flush()
    return _report(mapper, before, bad, "keypoints")


def map_joints(
    mapper: HybridMapper,
    q: np.ndarray,
    output: str | Path | TextIO,
    with_gains: bool,
    actuated_only: bool,
    skipped,
) -> MapReport:
    """Map (N, n) master joints in one batch and write them (a file atomically)."""
    before = copy.deepcopy(mapper.counters)
    result = mapper.map_batch(q)
    rows = mapper.output_joints(result.q_slave, actuated_only)
    header = output_header(mapper, with_gains, actuated_only)
    if with_gains:
        lines = [
            format_row(rows[i]) + "," + _gain_cells(mapper, result, i) for i in range(len(rows))
        ]
        text = ",".join(header) + "\n" + "\n".join(lines) + "\n"
        if isinstance(output, (str, Path)):
            with atomic_text(output) as fh:
                fh.write(text)
        else:
            output.write(text)
    elif isinstance(output, (str, Path)):
        write_joint_csv(output, header, rows)
    else:
        output.write(",".join(header) + "\n")
        output.write("".join(format_row(r) + "\n" for r in rows))
    return _report(mapper, before, skipped)


def map_stream_to_file(
    mapper: HybridMapper,
    source: TextIO,
    path: Path,
    with_gains: bool = False,
    skip_bad_rows: bool = False,
    source_name: str = "<stdin>",
    on_bad_row: Callable[[BadRow], None] | None = None,
    actuated_only: bool = False,
) -> MapReport:
    """:func:`map_stream` into a file that appears only when the stream has ended well; an
    error or a signal (``SIGTERM``, ``SIGINT``) leaves no partial file."""
    with atomic_text(path) as sink:
        return map_stream(
            mapper, source, sink, with_gains, skip_bad_rows, source_name, on_bad_row, actuated_only
        )


def map_stream(
    mapper: HybridMapper,
    source: TextIO,
    sink: TextIO,
    with_gains: bool = False,
    skip_bad_rows: bool = False,
    source_name: str = "<stdin>",
    on_bad_row: Callable[[BadRow], None] | None = None,
    actuated_only: bool = False,
) -> MapReport:
    """Map a CSV stream row by row, flushing each output row (for live pipelines)."""
    reader = JointCsvReader(source, source_name, mapper.master_joint_names)
    sink.write(",".join(output_header(mapper, with_gains, actuated_only)) + "\n")
    sink.flush()
    bad: list[BadRow] = []
    before = copy.deepcopy(mapper.counters)
    mapper.reset()
    for row in reader.rows(bad if skip_bad_rows else None, on_bad_row):
        frame = mapper.map(row.values)
        line_out = format_row(mapper.output_joints(frame.q_slave, actuated_only))
        if with_gains:
            k = ",".join(f"{frame.k[p]:.12g}" for p in mapper.pair_fingers)
            line_out += f",{k},{frame.thumb_pair or 'none'}"
        sink.write(line_out + "\n")
        sink.flush()
    return _report(mapper, before, bad)

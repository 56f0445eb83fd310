"""A glove's angle CSV in, a master joint CSV out: the library behind ``hhm glove``.

Row by row, each output row flushed, so that ``glove-recorder | hhm glove - | hhm map -``
maps live; a file is written atomically (never half-written). Columns the mapping does not
read (a time stamp, the other hand's channels) are ignored.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from hhm_cli.errors import InputDataError
from hhm_cli.fitting.glove import GloveMap, channel_columns
from hhm_cli.io.csvio import CsvRecords, format_row, numbers_of, open_source


@dataclass(frozen=True)
class GloveReport:
    """What a conversion did, for the closing line on stderr."""

    frames: int
    beyond_limits: dict[str, int]
    """Per master joint, the frames whose glove angle maps past the master's limits (written
    as they are: ``hhm map`` maps them and counts them again)."""

    def summary(self) -> str:
        text = f"converted {self.frames} frames"
        if self.beyond_limits:
            joints = ", ".join(f"{k}: {v}" for k, v in sorted(self.beyond_limits.items()))
            text += f"; master joints beyond the model limits ({joints})"
        return text


def convert_glove_stream(
    glove: GloveMap,
    lines: Iterable[bytes | str],
    source: str,
    out: TextIO,
    lower_rad: np.ndarray,
    upper_rad: np.ndarray,
    flush: bool = False,
) -> GloveReport:
    """Convert every row of ``lines`` (a CSV whose header names the glove's channels) to a
    master joint row on ``out``. A row with a missing or non-numeric cell stops the run,
    naming its line and column."""
    records = CsvRecords(lines, source)
    header = records.next()
    if header is None:
        raise InputDataError(f"{source}: empty file (expected a header of glove channels)")
    header = [h.strip() for h in header]
    columns = channel_columns(glove, header, source)

    def parse(cells: list[str], line: int) -> np.ndarray:
        return numbers_of(cells, columns, header, source, line)

    out.write(",".join(glove.joint_names) + "\n")
    frames = 0
    beyond = np.zeros(len(glove.joint_names), dtype=np.int64)
    for _line, values in records.parsed(parse):
        q = glove.master_joints(values)[0]
        beyond += (q < lower_rad) | (q > upper_rad)
        out.write(format_row(q) + "\n")
        if flush:
            out.flush()
        frames += 1
    if frames == 0:
        raise InputDataError(f"{source}: no data rows (only a header)")
    counts = {n: int(c) for n, c in zip(glove.joint_names, beyond) if c}
    return GloveReport(frames, counts)


def convert_glove_file(
    source: str | Path, glove: GloveMap, output: str | Path | None, stdout: TextIO
) -> GloveReport:
    """``hhm glove``: a glove CSV file (or ``-``, standard input) to master joints, on
    ``stdout`` row by row (flushed: a live pipe) or into ``output``, written atomically."""
    from hhm_cli.atomic import atomic_text
    from hhm_cli.model.hand_file import LIMIT_TOL_RAD, load_hand
    from hhm_cli.model.kinematics import build_hand

    master = build_hand(load_hand(glove.master_path))
    lower, upper = master.lower_rad - LIMIT_TOL_RAD, master.upper_rad + LIMIT_TOL_RAD
    lines, name = open_source(source)
    try:
        if output is None:
            return convert_glove_stream(glove, lines, name, stdout, lower, upper, flush=True)
        with atomic_text(output) as fh:
            return convert_glove_stream(glove, lines, name, fh, lower, upper)
    finally:
        if name != "<stdin>":
            lines.close()

"""Joint CSV files: radians, a header of joint names, one frame per row.

Columns are matched by name (order free). A missing or unknown column, a non-numeric or
non-finite cell, or a row with the wrong number of cells is an :class:`InputDataError` that
names the file, line and column. Output files are written to a temporary name and renamed, so
an error never leaves a partial file behind.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from hhm_cli.errors import InputDataError


@dataclass(frozen=True)
class BadRow:
    """A data row that could not be read (with ``--skip-bad-rows``)."""

    line: int
    problem: str


@dataclass(frozen=True)
class JointRow:
    """One data row: its line number in the file and the joints in the expected order."""

    line: int
    values: np.ndarray


class JointCsvReader:
    """Reads a joint CSV row by row, reordering columns to ``expected`` names."""

    def __init__(self, stream: TextIO, source: str, expected: Sequence[str]) -> None:
        self.source = source
        self.expected = tuple(expected)
        self._reader = csv.reader(stream)
        try:
            header = next(self._reader)
        except StopIteration:
            raise InputDataError(
                f"{source}: empty file (expected a header of joint names)"
            ) from None
        header = [h.strip() for h in header]
        self.header = header
        missing = [n for n in self.expected if n not in header]
        unknown = [h for h in header if h not in self.expected]
        if missing:
            raise InputDataError(
                f"{source}: line 1: missing column '{missing[0]}' "
                f"(expected columns: {', '.join(self.expected)})"
            )
        if unknown:
            raise InputDataError(
                f"{source}: line 1: unknown column '{unknown[0]}' "
                f"(expected columns: {', '.join(self.expected)})"
            )
        dupes = sorted({h for h in header if header.count(h) > 1})
        if dupes:
            raise InputDataError(f"{source}: line 1: column '{dupes[0]}' appears twice")
        self._order = [header.index(n) for n in self.expected]

    def parse(self, cells: list[str], line: int) -> np.ndarray:
        """Values of one row in the expected order; raises naming line and column."""
        if len(cells) != len(self.header):
            raise InputDataError(
                f"{self.source}: line {line}: {len(cells)} cells, the header has {len(self.header)}"
            )
        out = np.empty(len(self._order))
        for k, col in enumerate(self._order):
            text = cells[col].strip()
            try:
                value = float(text)
            except ValueError:
                raise InputDataError(
                    f"{self.source}: line {line}, column '{self.header[col]}': "
                    f"'{text}' is not a number"
                ) from None
            if not math.isfinite(value):
                raise InputDataError(
                    f"{self.source}: line {line}, column '{self.header[col]}': {text} is not finite"
                )
            out[k] = value
        return out

    def rows(
        self,
        bad: list[BadRow] | None = None,
        on_bad: Callable[[BadRow], None] | None = None,
    ) -> Iterator[JointRow]:
        """Yield rows; with ``bad`` given, bad rows are recorded there (and passed to
        ``on_bad`` as they occur) and skipped; without it the first bad row raises."""
        for cells in self._reader:
            line = self._reader.line_num
            if not cells or all(not c.strip() for c in cells):
                continue
            try:
                yield JointRow(line, self.parse(cells, line))
            except InputDataError as exc:
                if bad is None:
                    raise
                row = BadRow(line, str(exc))
                bad.append(row)
                if on_bad is not None:
                    on_bad(row)


def read_joint_csv(
    path: str | Path, expected: Sequence[str], bad: list[BadRow] | None = None
) -> np.ndarray:
    """(N, n) joints of a CSV file in the order of ``expected``."""
    path = Path(path)
    if not path.is_file():
        raise InputDataError(f"{path}: file not found")
    with path.open(newline="", encoding="utf-8") as fh:
        reader = JointCsvReader(fh, str(path), expected)
        rows = [r.values for r in reader.rows(bad)]
    if not rows:
        raise InputDataError(f"{path}: no data rows")
    return np.vstack(rows)


def format_row(values: Iterable[float]) -> str:
    """One CSV line of numbers, with enough digits to round-trip to 1e-12 rad."""
    return ",".join(f"{v:.12g}" for v in values)


def write_joint_csv(path: str | Path, header: Sequence[str], rows: np.ndarray) -> Path:
    """Write a CSV atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("w", encoding="utf-8", newline="") as fh:
            write_rows(fh, header, rows)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_rows(stream: TextIO, header: Sequence[str], rows: np.ndarray) -> None:
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    for row in np.atleast_2d(rows):
        buf.write(format_row(row) + "\n")
    stream.write(buf.getvalue())

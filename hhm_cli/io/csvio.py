"""Joint CSV files: radians, a header of joint names, one frame per row.

Columns are matched by name (order free). A missing or unknown column, a non-numeric or
non-finite cell, or a row with the wrong number of cells is an :class:`InputDataError` that
names the file, line and column; so is a line that is not UTF-8, a NUL byte or a cell longer
than :data:`MAX_CELL_CHARS`. A UTF-8 byte-order mark (spreadsheets write one) is accepted. Output
files are written atomically (:mod:`hhm_cli.atomic`), so an error never leaves a partial file.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, TextIO

import numpy as np

from hhm_cli.atomic import atomic_text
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


MAX_CELL_CHARS = 131_072
"""The csv module's field limit: no number needs more, so a longer cell is bad input."""


def open_stdin() -> BinaryIO:
    """Standard input as bytes, decoded line by line by :class:`JointCsvReader` (strict UTF-8
    whatever the locale, so that a bad byte is named with its line).

    Raises:
        InputDataError: Standard input is closed (``hhm map - <&-``).
    """
    buffer = getattr(sys.stdin, "buffer", None)  # sys.stdin is None when the shell closed it
    if buffer is None or buffer.closed:
        raise InputDataError("<stdin>: standard input is closed (give a file, or pipe rows in)")
    return buffer


def open_source(path: str | Path) -> tuple[BinaryIO, str]:
    """``(lines, source name)`` of a CSV file, or of standard input for ``-``; the caller
    closes a file (never standard input). A missing or unreadable file is one line."""
    source = str(path)
    if source == "-":
        return open_stdin(), "<stdin>"
    try:
        return open(path, "rb"), source
    except FileNotFoundError:
        raise InputDataError(f"{source}: file not found") from None
    except OSError as exc:
        raise InputDataError(f"{source}: cannot read ({exc.strerror})") from None


def _text_lines(stream: Iterable[bytes | str], source: str) -> Iterator[str]:
    """Lines as text: bytes decoded as strict UTF-8 one line at a time (so an error names its
    line), a leading byte-order mark dropped (spreadsheets write one)."""
    for number, raw in enumerate(stream, start=1):
        if isinstance(raw, bytes):
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise InputDataError(
                    f"{source}: line {number}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at "
                    f"column {exc.start + 1}); joint CSVs are UTF-8"
                ) from None
        else:
            line = raw
        yield line.removeprefix("\ufeff") if number == 1 else line


class CsvRecords:
    """CSV records of a line stream, with the csv module's errors as one line naming the
    file and line (shared by the joint and the keypoint readers)."""

    def __init__(self, stream: Iterable[bytes | str], source: str) -> None:
        self.source = source
        self._reader = csv.reader(_text_lines(stream, source))

    @property
    def line_num(self) -> int:
        return self._reader.line_num

    def parsed(
        self,
        parse: Callable[[list[str], int], object],
        bad: list[BadRow] | None = None,
        on_bad: Callable[[BadRow], None] | None = None,
    ) -> Iterator[tuple[int, object]]:
        """``(line, parse(cells, line))`` for every non-blank record. With ``bad`` given, a
        record whose parse raises InputDataError is recorded there (and passed to ``on_bad``
        as it occurs) and skipped; without it the first such record raises."""
        while (cells := self.next()) is not None:
            line = self.line_num
            if not cells or all(not c.strip() for c in cells):
                continue
            try:
                value = parse(cells, line)
            except InputDataError as exc:
                if bad is None:
                    raise
                row = BadRow(line, str(exc))
                bad.append(row)
                if on_bad is not None:
                    on_bad(row)
                continue
            yield line, value

    def next(self) -> list[str] | None:
        """The next record, or None at the end; unreadable text raises naming the line."""
        try:
            return next(self._reader)
        except StopIteration:
            return None
        except csv.Error as exc:
            line = self._reader.line_num
            if "field larger" in str(exc):
                problem = f"a cell longer than {MAX_CELL_CHARS} characters"
            elif "NUL" in str(exc):
                problem = "a NUL byte (binary data, not a CSV)"
            else:
                problem = f"not CSV ({exc})"
            raise InputDataError(f"{self.source}: line {line}: {problem}") from None


def numbers_of(
    cells: list[str], columns: Sequence[int], header: Sequence[str], source: str, line: int
) -> np.ndarray:
    """The finite numbers of one CSV record's ``columns``, in that order; a record of another
    length than the header, or a cell that is not a finite number, raises naming the source,
    the line and the column (the joint and the glove readers share it)."""
    if len(cells) != len(header):
        raise InputDataError(
            f"{source}: line {line}: {len(cells)} cells, the header has {len(header)}"
        )
    out = np.empty(len(columns))
    for k, col in enumerate(columns):
        text = cells[col].strip()
        try:
            value = float(text)
        except ValueError:
            raise InputDataError(
                f"{source}: line {line}, column '{header[col]}': '{text}' is not a number"
            ) from None
        if not math.isfinite(value):
            raise InputDataError(
                f"{source}: line {line}, column '{header[col]}': {text} is not finite"
            )
        out[k] = value
    return out


class JointCsvReader:
    """Reads a joint CSV row by row, reordering columns to ``expected`` names.

    ``stream`` yields lines, as bytes (a file opened ``rb``, standard input: decoded here) or
    as text.
    """

    def __init__(
        self, stream: Iterable[bytes | str], source: str, expected: Sequence[str] | None
    ) -> None:
        """``expected`` None takes the header's names, in its order (a file sent on to a
        ROS 2 topic as it is)."""
        self.source = source
        self._records = CsvRecords(stream, source)
        header = self._records.next()
        if header is None:
            raise InputDataError(f"{source}: empty file (expected a header of joint names)")
        header = [h.strip() for h in header]
        self.header = header
        self.expected = tuple(header if expected is None else expected)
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
        return numbers_of(cells, self._order, self.header, self.source, line)

    def rows(
        self,
        bad: list[BadRow] | None = None,
        on_bad: Callable[[BadRow], None] | None = None,
    ) -> Iterator[JointRow]:
        """Yield rows; with ``bad`` given, bad rows are recorded there (and passed to
        ``on_bad`` as they occur) and skipped; without it the first bad row raises."""
        for line, values in self._records.parsed(self.parse, bad, on_bad):
            yield JointRow(line, values)


def read_joint_csv(
    path: str | Path, expected: Sequence[str] | None, bad: list[BadRow] | None = None
) -> np.ndarray:
    """(N, n) joints of a CSV file in the order of ``expected`` (None: the header's)."""
    return read_named_joint_csv(path, expected, bad)[1]


def read_named_joint_csv(
    path: str | Path, expected: Sequence[str] | None = None, bad: list[BadRow] | None = None
) -> tuple[tuple[str, ...], np.ndarray]:
    """``(names, (N, n) joints)`` of a CSV file, in the order of ``expected`` (None: the
    header's names and order)."""
    path = Path(path)
    if not path.is_file():
        raise InputDataError(f"{path}: file not found")
    try:
        fh = path.open("rb")
    except OSError as exc:
        raise InputDataError(f"{path}: cannot read: {exc.strerror or exc}") from None
    with fh:
        reader = JointCsvReader(fh, str(path), expected)
        rows = [r.values for r in reader.rows(bad)]
    if not rows:
        raise InputDataError(f"{path}: no data rows")
    return reader.expected, np.vstack(rows)


def format_row(values: Iterable[float]) -> str:
    """One CSV line of numbers, with enough digits to round-trip to 1e-12 rad."""
    return ",".join(f"{v:.12g}" for v in values)


def write_joint_csv(path: str | Path, header: Sequence[str], rows: np.ndarray) -> Path:
    """Write a CSV atomically (:func:`hhm_cli.atomic.atomic_text`)."""
    with atomic_text(path) as fh:
        write_rows(fh, header, rows)
    return Path(path)


def write_rows(stream: TextIO, header: Sequence[str], rows: np.ndarray) -> None:
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    for row in np.atleast_2d(rows):
        buf.write(format_row(row) + "\n")
    stream.write(buf.getvalue())

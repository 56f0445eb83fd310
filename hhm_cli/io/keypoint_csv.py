"""Keypoint CSV in, master joint CSV out: the library behind ``hhm fit`` (issue 13).

A keypoint CSV has a header of ``<name>_x,<name>_y,<name>_z`` columns for every keypoint of
one layout (:mod:`hhm_cli.fitting.layouts`: MediaPipe Hands or OpenXR), in metres unless told
(``unit_m``); other columns are ignored. An empty cell is a missing keypoint: the fit of that
frame fails and, for a file, names the frame and the keypoint.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hhm_cli.errors import InputDataError
from hhm_cli.fitting.layouts import UNITS, Layout, detect_layout
from hhm_cli.fitting.tracking import Smoothing


@dataclass(frozen=True)
class KeypointFrames:
    """Frames of one layout."""

    layout: Layout
    points: np.ndarray
    """(N, P, 3) in the file's unit, keypoints in ``layout.names`` order; NaN where empty."""


@dataclass(frozen=True)
class KeypointRow:
    """One data row: its line in the file and its keypoints, (P, 3), NaN where empty."""

    line: int
    points: np.ndarray


class KeypointCsvReader:
    """Reads a keypoint CSV row by row (the layout from its header); lines as bytes (a file
    opened ``rb``, standard input) or text."""

    def __init__(self, stream, source: str) -> None:
        from hhm_cli.io.csvio import CsvRecords

        self.source = source
        self._records = CsvRecords(stream, source)
        header = self._records.next()
        if header is None:
            raise InputDataError(f"{source}: empty (a keypoint CSV starts with a header)")
        self.header = [h.strip() for h in header]
        seen: set[str] = set()
        for name in self.header:
            if name in seen:
                raise InputDataError(f"{source}: column '{name}' appears twice in the header")
            seen.add(name)
        self.layout = detect_layout(self.header, source)
        where = {name: i for i, name in enumerate(self.header)}
        self._cols = [where[c] for c in self.layout.columns()]

    def parse(self, cells: list[str], line: int) -> np.ndarray:
        if len(cells) != len(self.header):
            raise InputDataError(
                f"{self.source}: line {line}: {len(cells)} fields, the header has "
                f"{len(self.header)}"
            )
        out = np.empty((len(self.layout.names), 3))
        for k, c in enumerate(self._cols):
            cell = cells[c].strip()
            if cell == "":
                value = np.nan
            else:
                try:
                    value = float(cell)
                except ValueError:
                    raise InputDataError(
                        f"{self.source}: line {line}: column '{self.header[c]}' is {cell!r}, "
                        "not a number"
                    ) from None
            out[k // 3, k % 3] = value
        return out

    def rows(self, bad=None, on_bad=None):
        """Yield :class:`KeypointRow`; with ``bad`` (a list), unreadable rows are recorded
        there (and passed to ``on_bad``) and skipped; without it the first one raises."""
        for line, points in self._records.parsed(self.parse, bad, on_bad):
            yield KeypointRow(line, points)


NPY_SHAPES = (
    "(N, 25, 4, 4) or (N, 27, 4, 4): Apple Vision Pro joint poses (visionOS order, metres; "
    "the two forearm joints are not read)",
    "(N, P, 3): positions in a layout's order, P = 21 MediaPipe, 25 WebXR/visionOS, 26 OpenXR",
)


class NpyKeypointLines:
    """A ``.npy`` recording read as the lines of the keypoint CSV it holds, so that every
    keypoint path (``fit``, ``map``, ``send``, ``view``, ``calibrate``) takes it as it is.

    Why ``.npy``: Vision Pro streamers (e.g. VisionProTeleop's ``right_fingers``) hand out
    each frame's 25 joints as 4x4 poses in the wrist frame, and numpy is how such a stream
    is saved. The fit reads positions alone: the translation of each pose (its last column,
    or its last row for a transposed, column-major matrix)."""

    def __init__(self, path: Path) -> None:
        from hhm_cli.fitting.layouts import LAYOUT_BY_COUNT, LAYOUTS

        try:
            array = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise InputDataError(f"{path}: not a .npy array ({exc})") from None
        if not np.issubdtype(array.dtype, np.number):
            raise InputDataError(f"{path}: a {array.dtype} array, not numbers")
        array = array.astype(float)
        if array.ndim == 4 and array.shape[1] in (25, 27) and array.shape[2:] == (4, 4):
            points = _translations(array[:, :25], path)
            layout = LAYOUTS["visionos"]
        elif array.ndim == 3 and array.shape[2] == 3:
            by_count = LAYOUT_BY_COUNT
            if array.shape[1] not in by_count:
                raise InputDataError(
                    f"{path}: {array.shape[1]} keypoints a frame, not a layout's "
                    f"(valid shapes: {'; '.join(NPY_SHAPES)})"
                )
            points, layout = array, by_count[array.shape[1]]
        else:
            raise InputDataError(f"{path}: shape {array.shape} (valid: {'; '.join(NPY_SHAPES)})")
        self.layout = layout
        self.points = points

    def __iter__(self):
        yield ",".join(self.layout.columns()) + "\n"
        for frame in self.points:
            yield ",".join("" if not np.isfinite(v) else repr(float(v)) for v in frame.ravel())
            yield "\n"

    def close(self) -> None:
        pass


def _translations(poses: np.ndarray, path) -> np.ndarray:
    """(N, J, 3) positions of (N, J, 4, 4) homogeneous poses, row- or column-major; a frame
    of NaN (a lost hand) stays NaN."""
    rows = poses[..., 3, :]
    cols = poses[..., :, 3]
    ok = np.isfinite(poses).all(axis=(2, 3))
    unit = np.array([0.0, 0.0, 0.0, 1.0])
    if np.allclose(rows[ok], unit, atol=1e-6):
        out = poses[..., :3, 3]
    elif np.allclose(cols[ok], unit, atol=1e-6):
        out = poses[..., 3, :3]  # transposed: column-major matrices saved as rows
    else:
        raise InputDataError(
            f"{path}: 4x4 matrices without a [0, 0, 0, 1] row or column: not homogeneous poses"
        )
    out = out.copy()
    out[~ok] = np.nan
    return out


def open_keypoint_source(path: str | Path):
    """``(line stream, source name)`` of a keypoint CSV file (or ``.npy`` recording:
    :class:`NpyKeypointLines`), or of standard input for ``-``."""
    source = str(path)
    if source.endswith(".npy"):
        if not Path(path).is_file():
            raise InputDataError(f"{source}: file not found")
        return NpyKeypointLines(Path(path)), source
    from hhm_cli.io.csvio import open_source

    return open_source(path)  # the caller closes a file


def read_keypoint_csv(path: str | Path) -> KeypointFrames:
    """Read a whole keypoint CSV, or standard input for ``-`` (one line on any error: file,
    line and column)."""
    stream, source = open_keypoint_source(path)
    try:
        reader = KeypointCsvReader(stream, source)
        points = [row.points for row in reader.rows()]
    finally:
        if source != "<stdin>":
            stream.close()
    shape = (0, len(reader.layout.names), 3)
    return KeypointFrames(reader.layout, np.array(points) if points else np.empty(shape))


def is_keypoint_csv(path: str | Path) -> bool:
    """Whether a CSV's header has the columns of a keypoint layout (any ``<name>_x`` of
    one): such a file is keypoints, and a wrong one is then named against its layout."""
    from hhm_cli.fitting.layouts import LAYOUTS

    if str(path).endswith(".npy"):
        return True  # a numpy recording is keypoints (NpyKeypointLines), or refused as such
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            header = next(csv.reader(fh), [])
    except FileNotFoundError:
        raise InputDataError(f"{path}: file not found") from None
    except OSError as exc:
        raise InputDataError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise InputDataError(f"{path}: not UTF-8 text") from None
    have = {h.strip() for h in header}
    return any(have & set(layout.columns()) for layout in LAYOUTS.values())


def convert_units(points: np.ndarray, from_units: str, to_units: str) -> np.ndarray:
    """Keypoints from one unit to another (:data:`UNITS`), naming a bad unit."""
    for u in (from_units, to_units):
        if u not in UNITS:
            raise InputDataError(f"unknown unit '{u}' (valid: {', '.join(UNITS)})")
    return np.asarray(points) * (UNITS[from_units] / UNITS[to_units])


def master_hand(master_file: str | Path | None = None):
    """The master's kinematics: a hand file's, or the seed pair's master."""
    from hhm_cli.model.hand_file import given_hand_path, load_hand
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, load_pair

    if master_file is not None:
        return build_hand(load_hand(given_hand_path(master_file)))
    return build_hand(load_pair(DEFAULT_PAIR_FILE).master)


def fit_keypoint_file(
    path: str | Path,
    master,
    units: str = "m",
    smoothing: Smoothing | None = None,
    options=None,
) -> FittedFrames:
    """Fit every frame of a keypoint CSV to ``master`` (its kinematics) as a stream, each frame
    warm-started from the last (:class:`FittedFrames`); ``options``: a
    :class:`~hhm_cli.fitting.fit.FitOptions` (None: the defaults, for a tracked person)."""
    frames = read_keypoint_csv(path)
    if len(frames.points) == 0:
        raise InputDataError(f"{path}: no data rows (a header only)")
    return fit_keypoint_frames(frames, master, units, str(path), smoothing, options)


@dataclass(frozen=True)
class FittedFrames:
    """Every frame of a keypoint recording fitted to the master hand."""

    q: np.ndarray
    """(N, n) master joints."""
    residual_m: np.ndarray
    """(N, F) per master finger (``roles``), RMS keypoint distance."""
    transform_hand_in_input: np.ndarray
    """(N, 4, 4) each frame's palm transform: input coordinates (m) = R @ hand + t."""
    roles: tuple[str, ...] = ()
    out_of_limits_by_joint: dict[str, int] | None = None
    """Per master joint, the frames whose keypoints asked for it past a limit."""
    frames_out_of_limits: int = 0


def fit_keypoint_frames(
    frames: KeypointFrames,
    master,
    units: str = "m",
    source: str = "<keypoints>",
    smoothing: Smoothing | None = None,
    options=None,
) -> FittedFrames:
    """Fit frames one after another, each warm-started from the last (``smoothing``: filtered,
    frames ``smoothing.rate_hz`` apart); a bad frame is one line naming ``source``, the frame
    and the keypoint."""
    from hhm_cli.fitting.fit import FitOptions, KeypointFitter

    if units not in UNITS:
        raise InputDataError(f"unknown unit '{units}' (valid: {', '.join(UNITS)})")
    options = FitOptions() if options is None else options
    fitter = KeypointFitter(master, frames.layout, UNITS[units], smoothing, options)
    period = 1.0 / smoothing.rate_hz if smoothing is not None else 0.0
    n = len(frames.points)
    q = np.empty((n, len(master.joint_names)))
    residual = np.empty((n, len(fitter.roles)))
    transforms = np.empty((n, 4, 4))
    by_joint: dict[str, int] = {}
    beyond = 0
    for i, pts in enumerate(frames.points):
        try:
            result = fitter.fit(pts, frame=i, time_s=i * period)
        except InputDataError as exc:
            raise InputDataError(f"{source}: {exc}") from None
        q[i] = result.q
        residual[i] = [result.residual_m[r] for r in fitter.roles]
        transforms[i] = result.transform_hand_in_input
        beyond += bool(result.excursions)
        for name in result.excursions:
            by_joint[name] = by_joint.get(name, 0) + 1
    return FittedFrames(q, residual, transforms, fitter.roles, by_joint, beyond)


def calibrate_file(
    path: str | Path, output: str | Path, master_file: str | Path | None = None, units: str = "m"
):
    """``hhm calibrate``: the operator hand file from a keypoint CSV; returns the
    :class:`~hhm_cli.fitting.calibrate.Calibration` and the written path."""
    from hhm_cli.atomic import check_writable
    from hhm_cli.fitting.calibrate import calibrate, write_calibration
    from hhm_cli.model.hand_file import given_hand_path, load_hand
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, load_pair

    if units not in UNITS:
        raise InputDataError(f"unknown unit '{units}' (valid: {', '.join(UNITS)})")
    check_writable(output)
    hand = (
        load_hand(given_hand_path(master_file))
        if master_file is not None
        else load_pair(DEFAULT_PAIR_FILE).master
    )
    frames = read_keypoint_csv(path)
    try:
        result = calibrate(hand, build_hand(hand), frames.points, frames.layout, UNITS[units])
    except InputDataError as exc:
        raise InputDataError(f"{path}: {exc}") from None
    return result, write_calibration(result, str(path), output)

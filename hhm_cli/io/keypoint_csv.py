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


@dataclass(frozen=True)
class KeypointFrames:
    """Frames of one layout."""

    layout: Layout
    points: np.ndarray
    """(N, P, 3) in the file's unit, keypoints in ``layout.names`` order; NaN where empty."""


def read_keypoint_csv(path: str | Path) -> KeypointFrames:
    """Read a whole keypoint CSV, or standard input for ``-`` (one line on any error: file,
    line and column)."""
    source = str(path)
    try:
        if source == "-":  # standard input, read whole (a stream fit comes with issue 13)
            import io

            from hhm_cli.io.csvio import open_stdin

            text = open_stdin().read().decode("utf-8-sig")
            rows = list(csv.reader(io.StringIO(text)))
            source = "<stdin>"
        else:
            with open(path, newline="", encoding="utf-8-sig") as fh:
                rows = list(csv.reader(fh))
    except OSError as exc:
        raise InputDataError(f"{source}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise InputDataError(f"{source}: not UTF-8 text") from None
    if not rows:
        raise InputDataError(f"{source}: empty (a keypoint CSV starts with a header)")
    header = [h.strip() for h in rows[0]]
    layout = detect_layout(header, source)
    where = {name: i for i, name in enumerate(header)}
    cols = [where[c] for c in layout.columns()]
    out = np.empty((len(rows) - 1, len(layout.names), 3))
    for r, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise InputDataError(
                f"{source}: line {r + 2}: {len(row)} fields, the header has {len(header)}"
            )
        for k, c in enumerate(cols):
            cell = row[c].strip()
            if cell == "":
                value = np.nan
            else:
                try:
                    value = float(cell)
                except ValueError:
                    raise InputDataError(
                        f"{source}: line {r + 2}: column '{header[c]}' is {cell!r}, not a number"
                    ) from None
            out[r, k // 3, k % 3] = value
    return KeypointFrames(layout, out)


def is_keypoint_csv(path: str | Path) -> bool:
    """Whether a CSV's header has the columns of a keypoint layout (any ``<name>_x`` of
    one): such a file is keypoints, and a wrong one is then named against its layout."""
    from hhm_cli.fitting.layouts import LAYOUTS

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
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, load_pair

    if master_file is not None:
        return build_hand(load_hand(master_file))
    return build_hand(load_pair(DEFAULT_PAIR_FILE).master)


def fit_keypoint_file(
    path: str | Path, master, units: str = "m"
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, tuple[str, ...]]:
    """Fit every frame of a keypoint CSV to ``master`` (its kinematics) as a stream, each frame
    warm-started from the last: ``(master joint names, (N, n) joints, (N, 5) residuals in m,
    finger roles)``."""
    from hhm_cli.fitting.layouts import ROLES

    fitted = fit_keypoint_frames(read_keypoint_csv(path), master, units, str(path))
    return master.joint_names, fitted.q, fitted.residual_m, ROLES


@dataclass(frozen=True)
class FittedFrames:
    """Every frame of a keypoint recording fitted to the master hand."""

    q: np.ndarray
    """(N, n) master joints."""
    residual_m: np.ndarray
    """(N, 5) per finger (:data:`hhm_cli.fitting.layouts.ROLES`), RMS keypoint distance."""
    transform_hand_in_input: np.ndarray
    """(N, 4, 4) each frame's palm transform: input coordinates (m) = R @ hand + t."""


def fit_keypoint_frames(
    frames: KeypointFrames, master, units: str = "m", source: str = "<keypoints>"
) -> FittedFrames:
    """Fit frames one after another, each warm-started from the last; a bad frame is one
    line naming ``source``, the frame and the keypoint."""
    from hhm_cli.fitting.fit import KeypointFitter
    from hhm_cli.fitting.layouts import ROLES

    if units not in UNITS:
        raise InputDataError(f"unknown unit '{units}' (valid: {', '.join(UNITS)})")
    fitter = KeypointFitter(master, frames.layout, UNITS[units])
    n = len(frames.points)
    q = np.empty((n, len(master.joint_names)))
    residual = np.empty((n, len(ROLES)))
    transforms = np.empty((n, 4, 4))
    for i, pts in enumerate(frames.points):
        try:
            result = fitter.fit(pts, frame=i)
        except InputDataError as exc:
            raise InputDataError(f"{source}: {exc}") from None
        q[i] = result.q
        residual[i] = [result.residual_m[r] for r in ROLES]
        transforms[i] = result.transform_hand_in_input
    return FittedFrames(q, residual, transforms)


def calibrate_file(
    path: str | Path, output: str | Path, master_file: str | Path | None = None, units: str = "m"
):
    """``hhm calibrate``: the operator hand file from a keypoint CSV; returns the
    :class:`~hhm_cli.fitting.calibrate.Calibration` and the written path."""
    from hhm_cli.atomic import check_writable
    from hhm_cli.fitting.calibrate import calibrate, write_calibration
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.model.pair_file import DEFAULT_PAIR_FILE, load_pair

    if units not in UNITS:
        raise InputDataError(f"unknown unit '{units}' (valid: {', '.join(UNITS)})")
    check_writable(output)
    hand = (
        load_hand(master_file) if master_file is not None else load_pair(DEFAULT_PAIR_FILE).master
    )
    frames = read_keypoint_csv(path)
    try:
        result = calibrate(hand, build_hand(hand), frames.points, frames.layout, UNITS[units])
    except InputDataError as exc:
        raise InputDataError(f"{path}: {exc}") from None
    return result, write_calibration(result, str(path), output)

"""Operator calibration: a master hand file whose segment lengths and finger bases are the
operator's, measured from keypoint frames (issue 13, item 3; ``hhm calibrate``).

A master's keypoints are its fingers' distinct joint origins and tips (:mod:`hhm_cli.fitting.fit`
says which); the distance between two consecutive keypoints of a finger does not depend on the
joint angles. So over any motion, per finger segment, the median of that distance is the
operator's length, and each finger base, seen from the wrist in the palm's own frame (the
rotation that best aligns the observed palm points to the model's), is where the operator's
base is. Frames with a lost keypoint are left out; the median keeps a few bad frames from
mattering.

In a DH chain each segment between two distinct keypoints is the translation (a, d) of
exactly one row: every row with a nonzero translation starts a new joint origin, so no two of
them share a segment. Scaling that row's a and d by the measured ratio gives the segment its
measured length and keeps its direction. Calibration needs DH fingers for that reason; a
model-file master is refused with the finger named.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from hhm_cli.errors import HandFileError, InputDataError
from hhm_cli.fitting.fit import KeypointFitter, model_points
from hhm_cli.fitting.layouts import Layout
from hhm_cli.model.hand_file import DhChain, Hand
from hhm_cli.model.kinematics import HandKinematics

LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}


@dataclass(frozen=True)
class Calibration:
    """The operator's hand, and how it differs from the master file's."""

    document: dict
    """The new hand file's content (YAML-ready, the master file's units)."""
    segment_ratio: dict[str, tuple[float, ...]]
    """Per finger, operator / model length of each segment, base to tip."""
    base_shift_m: dict[str, float]
    """Per finger, how far the operator's finger base is from the model's."""
    frames_used: int
    frames_skipped: int


def _kabsch_rotation(model: np.ndarray, observed: np.ndarray) -> np.ndarray:
    h = (model - model.mean(axis=0)).T @ (observed - observed.mean(axis=0))
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


def _segment_rows(chain, q_home: np.ndarray, n_rows: int) -> list[int]:
    """For each segment between consecutive keypoints, the DH row whose translation it is."""
    pts = chain.joint_positions(q_home)  # every joint origin, then the tip
    keep = [0]
    for i in range(1, len(pts) - 1):
        if np.linalg.norm(pts[i] - pts[keep[-1]]) > 1e-9:
            keep.append(i)
    ends = [*keep[1:], len(pts) - 1]
    # the segment from origin keep[k] to ends[k] is rows keep[k] .. ends[k] - 1; only the last
    # of them translates (an earlier one would have made its own origin)
    return [min(e - 1, n_rows - 1) for e in ends]


def calibrate(
    hand: Hand, master: HandKinematics, points: np.ndarray, layout: Layout, unit_m: float
) -> Calibration:
    """Measure the operator from ``points`` (N, P, 3) of ``layout`` in its unit."""
    for finger in hand.fingers:
        if not isinstance(finger.chain, DhChain):
            raise HandFileError(
                hand.path,
                f"fingers.{finger.role}",
                "calibration rewrites DH tables; this finger is a model-file chain (use a DH "
                "master, such as hands/paradigmatic.yaml)",
            )
    if hand.length_unit not in LENGTH_UNITS:
        raise HandFileError(hand.path, "length_unit", f"'{hand.length_unit}' (valid: m, mm)")
    fitter = KeypointFitter(master, layout, unit_m)
    pts = np.asarray(points, dtype=float) * unit_m
    ok = np.isfinite(pts).all(axis=(1, 2))
    if not ok.any():
        raise InputDataError("no frame has every keypoint: nothing to measure")
    pts = pts[ok]
    home = np.clip(np.zeros(len(master.lower_rad)), master.lower_rad, master.upper_rad)
    rows = fitter.finger_rows
    palm_rows = fitter.palm_rows
    palm_model = fitter.palm_model_m
    wrist = palm_rows[0]
    roles = fitter.roles
    base_obs: dict[str, list[np.ndarray]] = {r: [] for r in roles}
    for frame in pts:
        rot = _kabsch_rotation(palm_model, frame[palm_rows])
        for role in roles:
            base_obs[role].append(rot.T @ (frame[rows[role][0]] - frame[wrist]))
    doc = yaml.safe_load(hand.path.read_text(encoding="utf-8"))
    to_file = 1.0 / LENGTH_UNITS[hand.length_unit]
    ratios: dict[str, tuple[float, ...]] = {}
    shifts: dict[str, float] = {}
    by_role = {f["role"]: f for f in doc["fingers"]}
    for role in roles:
        chain = master.finger(role)
        cols = master.slices[role]
        model_pts = model_points(chain, home[cols])
        obs = pts[:, rows[role]]
        measured = np.median(np.linalg.norm(np.diff(obs, axis=1), axis=2), axis=0)
        model_len = np.linalg.norm(np.diff(model_pts, axis=0), axis=1)
        seg_rows = _segment_rows(chain, home[cols], len(by_role[role]["dh"]["joints"]))
        entry = by_role[role]["dh"]
        finger_ratios = []
        for seg, row in enumerate(seg_rows):
            if model_len[seg] < 1e-9:
                finger_ratios.append(1.0)
                continue
            ratio = float(measured[seg] / model_len[seg])
            finger_ratios.append(ratio)
            dh_row = entry["joints"][row]
            dh_row[1] = float(dh_row[1]) * ratio  # a
            dh_row[2] = float(dh_row[2]) * ratio  # d
        ratios[role] = tuple(finger_ratios)
        base = np.median(np.array(base_obs[role]), axis=0)
        shifts[role] = float(np.linalg.norm(base - model_pts[0]))
        entry["base"]["translation"] = [round(float(v) * to_file, 6) for v in base]
        for dh_row in entry["joints"]:
            dh_row[1] = round(float(dh_row[1]), 6)
            dh_row[2] = round(float(dh_row[2]), 6)
    doc["name"] = f"{doc.get('name', 'master')}_operator"
    return Calibration(doc, ratios, shifts, int(ok.sum()), int((~ok).sum()))


def write_calibration(calibration: Calibration, source: str, output: str | Path) -> Path:
    """The operator hand file, atomically, its provenance and ratios as comments."""
    from hhm_cli.atomic import atomic_text

    lines = [
        f"# Operator hand from `hhm calibrate {source}`: {calibration.frames_used} frames "
        f"({calibration.frames_skipped} with a lost keypoint left out).",
        "# Segment lengths and finger bases are medians over the frames; joint limits, axes",
        "# and frames are the master file's. Operator / model length per segment, base to tip:",
    ]
    for role, r in calibration.segment_ratio.items():
        shift = calibration.base_shift_m[role] * 1e3
        lines.append(f"#   {role}: {', '.join(f'{v:.3f}' for v in r)}; base moved {shift:.1f} mm")
    text = "\n".join(lines) + "\n" + yaml.safe_dump(calibration.document, sort_keys=False)
    with atomic_text(output) as fh:
        fh.write(text)
    return Path(output)

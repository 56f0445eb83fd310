"""Hand-tracking keypoint messages on the wire (``hhm serve --input keypoints``).

Two forms, documented byte for byte in ``docs/serve.md``; both carry metres (a service started
with ``--units mm`` reads millimetres):

- ``binary`` (Zenoh encoding ``application/octet-stream;hhm/keypoints/v1``): the joint form's
  32-byte header with magic ``HHMK`` and ``count`` = the number of keypoints, then
  ``count * 3`` float64 (x, y, z per keypoint) in the layout's order. The count names the
  layout: 21 MediaPipe Hands, 26 OpenXR ``XR_EXT_hand_tracking``.
- ``json`` (``application/json``): ``{"seq", "stamp_ns", "keypoints": [[x, y, z], ...]}`` in
  the layout's order, with either ``"layout": "mediapipe" | "openxr"`` or ``"names"`` (the
  keypoint names, any order); without both, the count decides.

A decoder returns a :class:`KeypointMessage` or raises :class:`DecodeError`. A missing or
non-finite keypoint is not a decode error: it reaches the fit, which names the keypoint, and
the service counts the frame as rejected (``bad-keypoints``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from hhm_cli.errors import TransportError
from hhm_cli.fitting.layouts import LAYOUT_BY_COUNT, LAYOUTS, Layout
from hhm_cli.io.codecs import (
    BINARY_HEADER,
    SEQ_MAX,
    STAMP_MAX,
    STAMP_MIN,
    DecodeError,
    binary_header,
    checked_integer,
)

KEYPOINT_FORMS: tuple[str, ...] = ("binary", "json")
KEYPOINT_MAGIC = b"HHMK"
KEYPOINT_VERSION = 1
KEYPOINT_ZENOH_ENCODING = {
    "binary": "application/octet-stream;hhm/keypoints/v1",
    "json": "application/json",
}


@dataclass(frozen=True)
class KeypointMessage:
    """One frame of keypoints, in its layout's name order, in the sender's unit."""

    seq: int
    stamp_ns: int
    layout: Layout
    points: np.ndarray
    """(P, 3); NaN where the tracker lost a keypoint."""


def layout_of_count(count: int) -> Layout:
    if count not in LAYOUT_BY_COUNT:
        known = ", ".join(f"{n} ({lay.name})" for n, lay in LAYOUT_BY_COUNT.items())
        raise DecodeError("wrong-length", f"{count} keypoints, not a known layout ({known})")
    return LAYOUT_BY_COUNT[count]


def encode_keypoints(message: KeypointMessage, form: str) -> bytes:
    pts = np.ascontiguousarray(message.points, dtype="<f8").reshape(-1, 3)
    if form == "binary":
        head = BINARY_HEADER.pack(
            KEYPOINT_MAGIC, KEYPOINT_VERSION, message.seq, message.stamp_ns, len(pts)
        )
        return head + pts.tobytes()
    if form == "json":
        doc = {
            "seq": message.seq,
            "stamp_ns": message.stamp_ns,
            "layout": message.layout.name,
            "keypoints": [[None if not np.isfinite(v) else float(v) for v in p] for p in pts],
        }
        return json.dumps(doc).encode()
    raise TransportError(f"unknown keypoint encoding '{form}' (valid: {', '.join(KEYPOINT_FORMS)})")


def decode_keypoints(payload: bytes, form: str) -> KeypointMessage:
    if form == "binary":
        seq, stamp, count = binary_header(
            payload, KEYPOINT_MAGIC, KEYPOINT_VERSION, "keypoints", 24
        )
        layout = layout_of_count(count)
        pts = np.frombuffer(payload, dtype="<f8", offset=BINARY_HEADER.size, count=3 * count)
        return KeypointMessage(seq, stamp, layout, pts.reshape(count, 3).astype(float))
    if form == "json":
        try:
            doc = json.loads(payload)
            seq = checked_integer(doc["seq"], "seq", 0, SEQ_MAX)
            stamp = checked_integer(doc["stamp_ns"], "stamp_ns", STAMP_MIN, STAMP_MAX)
            raw = doc["keypoints"]
            pts = np.array([[np.nan if v is None else v for v in p] for p in raw], dtype=float)
            names = doc.get("names")
            layout_name = doc.get("layout")
        except DecodeError:
            raise
        except (ValueError, TypeError, KeyError, AttributeError, RecursionError) as exc:
            raise DecodeError("undecodable", f"bad JSON keypoint message ({exc!r:.80})") from None
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise DecodeError("undecodable", "'keypoints' must be a list of [x, y, z]")
        if names is not None:
            if not isinstance(names, list) or len(names) != len(pts):
                raise DecodeError("wrong-names", "'names' must list one name per keypoint")
            for layout in LAYOUTS.values():
                if set(names) == set(layout.names) and len(set(names)) == len(names):
                    order = [names.index(n) for n in layout.names]
                    return KeypointMessage(seq, stamp, layout, pts[order])
            raise DecodeError("wrong-names", f"names are not one layout's ({', '.join(LAYOUTS)})")
        if layout_name is not None:
            if layout_name not in LAYOUTS:
                raise DecodeError(
                    "undecodable", f"layout '{layout_name}' unknown ({', '.join(LAYOUTS)})"
                )
            layout = LAYOUTS[layout_name]
            if len(pts) != len(layout.names):
                raise DecodeError(
                    "wrong-length", f"{len(pts)} keypoints; {layout.name} has {len(layout.names)}"
                )
            return KeypointMessage(seq, stamp, layout, pts)
        return KeypointMessage(seq, stamp, layout_of_count(len(pts)), pts)
    raise DecodeError("unknown-encoding", f"'{form}' (valid: {', '.join(KEYPOINT_FORMS)})")

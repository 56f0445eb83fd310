"""Joint messages on the wire: compact binary, JSON, and ROS 2 ``sensor_msgs/msg/JointState``.

``docs/serve.md`` documents the forms byte for byte. Every decoder either returns a
:class:`JointMessage` or raises :class:`DecodeError` with a ``kind`` (the service counts
rejections by kind); none returns a partial or non-finite message.

- ``binary`` (default; Zenoh encoding ``application/octet-stream;hhm/joints/v1``): a 32-byte
  little-endian header then float64 positions in the artifact's joint order.
- ``json`` (``application/json``): ``{"seq", "stamp_ns", "names", "position"}``.
- ``jointstate`` (``application/cdr;sensor_msgs/msg/JointState``): ROS 2 CDR through the
  ``rosbags`` type store (``pip install 'hhm[ros]'``), as zenoh-bridge-ros2dds carries it.
  JointState has no sequence number (ROS 2 dropped ``Header.seq``), so the stamp orders the
  stream and the sequence number is taken from ``header.frame_id`` when it is ``seq=<n>``.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass

import numpy as np

from hhm_cli.errors import InputDataError, TransportError

ENCODINGS: tuple[str, ...] = ("binary", "json", "jointstate")
BINARY_MAGIC = b"HHMJ"
BINARY_VERSION = 1
_HEADER = struct.Struct("<4sB3xQqI4x")  # magic, version, pad, seq, stamp_ns, count, pad
SEQ_MAX = 2**64 - 1
STAMP_MIN, STAMP_MAX = -(2**63), 2**63 - 1
JOINTSTATE_STAMP_MIN, JOINTSTATE_STAMP_MAX = -(2**31) * 10**9, 2**31 * 10**9
ZENOH_ENCODING = {
    "binary": "application/octet-stream;hhm/joints/v1",
    "json": "application/json",
    "jointstate": "application/cdr;sensor_msgs/msg/JointState",
}
REJECT_KINDS: tuple[str, ...] = (
    "undecodable",
    "unknown-encoding",
    "encoding-unavailable",
    "wrong-length",
    "wrong-names",
    "non-finite",
    "out-of-order",
    "bad-keypoints",
    "wrong-type",
    "no-attachment",
    "bad-attachment",
)


class DecodeError(InputDataError):
    """A message that cannot become a frame; ``kind`` is one of :data:`REJECT_KINDS`."""

    def __init__(self, kind: str, problem: str) -> None:
        self.kind = kind
        super().__init__(f"{kind}: {problem}")


@dataclass(frozen=True)
class JointMessage:
    """One frame of joints with its sequence number and source stamp."""

    seq: int
    stamp_ns: int
    position: np.ndarray
    names: tuple[str, ...] | None = None
    """Joint names carried by the message (json, jointstate); None for binary."""


def encoding_of(zenoh_encoding: str) -> str:
    """Which form a Zenoh encoding string names; raises DecodeError('unknown-encoding')."""
    base = zenoh_encoding.split(";", 1)[0]
    if base == "application/octet-stream":
        return "binary"
    if base in ("application/json", "text/json"):
        return "json"
    if base == "application/cdr":
        return "jointstate"
    raise DecodeError(
        "unknown-encoding",
        f"'{zenoh_encoding}' (accepted: {', '.join(ZENOH_ENCODING.values())})",
    )


def encode(message: JointMessage, form: str) -> bytes:
    """Serialise ``message`` in ``form`` (one of :data:`ENCODINGS`)."""
    position = np.ascontiguousarray(message.position, dtype="<f8")
    if form == "binary":
        header = _HEADER.pack(
            BINARY_MAGIC, BINARY_VERSION, message.seq, message.stamp_ns, position.size
        )
        return header + position.tobytes()
    if form == "json":
        doc = {
            "seq": message.seq,
            "stamp_ns": message.stamp_ns,
            "names": list(message.names or ()),
            "position": [float(v) for v in position],
        }
        return json.dumps(doc).encode()
    if form == "jointstate":
        if not JOINTSTATE_STAMP_MIN <= message.stamp_ns < JOINTSTATE_STAMP_MAX:
            raise TransportError(
                f"stamp {message.stamp_ns} ns does not fit JointState's int32 seconds "
                "(years 1901-2038)"
            )
        store, js, header, time = _ros_types()
        msg = js(
            header=header(
                stamp=time(sec=message.stamp_ns // 10**9, nanosec=message.stamp_ns % 10**9),
                frame_id=f"seq={message.seq}",
            ),
            name=list(message.names or ()),
            position=position.astype(np.float64),
            velocity=np.zeros(0, dtype=np.float64),
            effort=np.zeros(0, dtype=np.float64),
        )
        return bytes(store.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    raise TransportError(f"unknown encoding '{form}' (valid: {', '.join(ENCODINGS)})")


def binary_header(
    payload: bytes, magic: bytes, version: int, what: str, item_bytes: int
) -> tuple[int, int, int]:
    """``(seq, stamp_ns, count)`` of an hhm binary message (the joint and the keypoint forms
    share this header); DecodeError when the size, magic or version do not fit."""
    if len(payload) < _HEADER.size:
        raise DecodeError("undecodable", f"{len(payload)} bytes, shorter than the header")
    got_magic, got_version, seq, stamp, count = _HEADER.unpack_from(payload)
    if got_magic != magic or got_version != version:
        raise DecodeError("undecodable", f"not an hhm {what} v{version} message")
    body = len(payload) - _HEADER.size
    if body != item_bytes * count:
        raise DecodeError("undecodable", f"header says {count} {what}, body has {body} bytes")
    return seq, stamp, count


BINARY_HEADER = _HEADER
"""The 32-byte header every hhm binary form starts with (docs/serve.md)."""


def decode(payload: bytes, form: str) -> JointMessage:
    """Parse a payload in ``form``; raises :class:`DecodeError` for anything unusable."""
    if form == "binary":
        seq, stamp, count = binary_header(payload, BINARY_MAGIC, BINARY_VERSION, "joints", 8)
        position = np.frombuffer(payload, dtype="<f8", offset=_HEADER.size, count=count)
        return checked(JointMessage(seq, stamp, position.astype(float)))
    if form == "json":
        try:
            doc = json.loads(payload)
            seq = checked_integer(doc["seq"], "seq", 0, SEQ_MAX)
            stamp = checked_integer(doc["stamp_ns"], "stamp_ns", STAMP_MIN, STAMP_MAX)
            names = doc.get("names")
            position = np.array(doc["position"], dtype=float)
        except DecodeError:
            raise
        except (ValueError, TypeError, KeyError, AttributeError, RecursionError) as exc:
            raise DecodeError("undecodable", f"bad JSON joint message ({exc!r:.80})") from None
        if position.ndim != 1:
            raise DecodeError("undecodable", "'position' must be a list of numbers")
        if names is not None and (
            not isinstance(names, list) or not all(isinstance(n, str) for n in names)
        ):
            raise DecodeError("undecodable", "'names' must be a list of strings")
        names = tuple(names) if names else None
        return checked(JointMessage(seq, stamp, position, names))
    if form == "jointstate":
        store = _ros_types()[0]
        try:
            msg = store.deserialize_cdr(payload, "sensor_msgs/msg/JointState")
        except Exception as exc:  # rosbags raises several types for malformed CDR
            raise DecodeError("undecodable", f"bad JointState CDR ({type(exc).__name__})") from None
        stamp = int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)
        frame_id = str(msg.header.frame_id)
        digits = frame_id[4:]
        seq = -1
        if frame_id.startswith("seq=") and digits.isascii() and digits.isdigit():
            seq = checked_integer(int(digits), "header.frame_id seq", 0, SEQ_MAX)
        names = tuple(str(n) for n in msg.name) or None
        return checked(JointMessage(seq, stamp, np.asarray(msg.position, dtype=float), names))
    raise DecodeError("unknown-encoding", f"'{form}' (valid: {', '.join(ENCODINGS)})")


def checked_integer(value: object, field: str, lo: int, hi: int) -> int:
    """A whole number within [lo, hi] (the binary form's u64 seq, i64 stamp), else rejected:
    a value the binary form could not carry must not reach the service's ordering."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise DecodeError("undecodable", f"'{field}' must be a whole number, got {value!r:.40}")
    if not lo <= value <= hi:
        raise DecodeError("undecodable", f"'{field}' {value:.4g} is outside [{lo}, {hi}]")
    return value


def checked(message: JointMessage) -> JointMessage:
    """``message`` if its positions are finite and its names as many; DecodeError if not."""
    if not np.isfinite(message.position).all():
        bad = int(np.flatnonzero(~np.isfinite(message.position))[0])
        raise DecodeError("non-finite", f"position[{bad}] is {message.position[bad]}")
    if message.names is not None and len(message.names) != len(message.position):
        raise DecodeError(
            "wrong-length", f"{len(message.names)} names for {len(message.position)} positions"
        )
    return message


def arrange(message: JointMessage, joint_names: tuple[str, ...]) -> np.ndarray:
    """The message's positions in ``joint_names`` order; DecodeError if they do not fit."""
    if len(message.position) != len(joint_names):
        raise DecodeError(
            "wrong-length", f"{len(message.position)} joints, expected {len(joint_names)}"
        )
    if message.names is None:
        return message.position
    if set(message.names) != set(joint_names) or len(set(message.names)) != len(joint_names):
        missing = [n for n in joint_names if n not in message.names]
        unknown = [n for n in message.names if n not in joint_names]
        raise DecodeError("wrong-names", f"missing {missing[:3]}, unknown {unknown[:3]}")
    index = {n: i for i, n in enumerate(message.names)}
    return message.position[[index[n] for n in joint_names]]


def ros_typestore():
    """The rosbags type store of ROS 2 messages (built once, about 0.1 s); TransportError
    naming the extra when rosbags is not installed."""
    global _STORE
    if _STORE is None:
        try:
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            raise TransportError("ROS 2 messages need rosbags: pip install 'hhm[ros]'") from None
        _STORE = get_typestore(Stores.ROS2_HUMBLE)
    return _STORE


def _ros_types():
    store = ros_typestore()
    return (
        store,
        store.types["sensor_msgs/msg/JointState"],
        store.types["std_msgs/msg/Header"],
        store.types["builtin_interfaces/msg/Time"],
    )


_STORE = None

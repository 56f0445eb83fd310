"""ROS 2 with no bridge: hhm's topics framed the way an rmw_zenoh node frames them.

ROS 2 Jazzy and later can run entirely over Zenoh (``RMW_IMPLEMENTATION=rmw_zenoh_cpp``).
A ROS 2 node there sees a topic only if its samples, and the announcements of who publishes
and subscribes it, follow ros2/rmw_zenoh's ``docs/design.md``; this module is that framing,
nothing more, so that ``hhm serve --ros2-output`` reaches a robot driver as it is and
``--ros2-input`` takes a glove or tracker node's topic:

- **data key** ``<domain_id>/<topic without its leading slash>/<DDS type name>/<type hash>``,
  e.g. ``0/cmd_leap/sensor_msgs::msg::dds_::JointState_/RIHS01_a13e…``; the type hash
  (REP-2016's RIHS01) comes from the ``rosbags`` type store, never pasted;
- **attachment** on every sample, 33 bytes: sequence number (int64 little-endian, +1 per
  sample of a publisher, from 1), source timestamp (int64 ns since the Unix epoch), the GID's
  length (one byte, 16) and the GID (16 bytes);
- **liveliness tokens** ``@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/%/<namespace>/<node>``
  for the node and ``…/<entity id>/MP|MS/%/<namespace>/<node>/<topic, '/' as '%'>/<type>/
  <hash>/<qos>`` for each publisher and subscription: what ``ros2 node list`` and
  ``ros2 topic list`` read.
- **payload** CDR of the message (``rosbags``), ROS units (REP 103: metres, radians).

A received sample is checked in that order: its key's type and hash (a foreign type is
``wrong-type``), its attachment (``no-attachment``, ``bad-attachment``), then the CDR
(``undecodable``). Each raises :class:`~hhm_cli.io.codecs.DecodeError` with that kind, so the
service counts it and maps on.
"""

from __future__ import annotations

import hashlib
import os
import re
import struct
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hhm_cli.errors import TransportError
from hhm_cli.io.codecs import DecodeError, ros_typestore

JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
INPUT_TYPES = {"joints": JOINT_STATE, "keypoints": POSE_ARRAY}
"""The ROS 2 message each ``hhm serve --input`` kind takes on ``--ros2-input``."""
ATTACHMENT = struct.Struct("<qqB16s")
"""sequence number, source timestamp (ns), GID length, GID: 33 bytes (docs/design.md)."""
GID_SIZE = 16
LIVELINESS_PREFIX = "@ros2_lv"
DEFAULT_QOS = "::,10:,:,:,,"
"""Reliable, volatile, keep last 10 in rmw_zenoh's compact form (an empty field is its
default: reliable, volatile, keep-last, infinite deadline and lifespan, automatic liveliness).
Zenoh has no incompatible QoS, so any subscriber's QoS matches this publisher."""
ROUTER_ENDPOINT = "tcp/localhost:7447"
SESSION_LISTEN = "tcp/localhost:0"
"""An rmw_zenoh node's session defaults (docs/design.md): it connects to the router
(``rmw_zenohd``) on this machine, which tells it the other nodes' endpoints (gossip), and
listens on a port of the OS's choice for their direct connections."""
DOMAIN_ID_MAX = 232
"""The largest ROS_DOMAIN_ID ROS 2 accepts."""
_NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def domain_id_from(value: int | None, environ: Mapping[str, str] = os.environ) -> int:
    """``--ros-domain-id``, else ``ROS_DOMAIN_ID``, else 0; one line naming the bad one."""
    where = "--ros-domain-id"
    if value is None:
        text = environ.get("ROS_DOMAIN_ID", "").strip()
        if not text:
            return 0
        where = "ROS_DOMAIN_ID"
        if not text.isdigit():
            raise TransportError(f"{where}={text!r:.20} is not a whole number (valid: 0-232)")
        value = int(text)
    if not 0 <= value <= DOMAIN_ID_MAX:
        raise TransportError(f"{where} {value} is out of range (valid: 0-{DOMAIN_ID_MAX})")
    return value


def qualified_topic(name: str) -> str:
    """The fully qualified topic name (``/`` + a relative name, as a node in the root
    namespace resolves it); raises naming the rule a bad name breaks."""
    text = name if name.startswith("/") else "/" + name
    tokens = text[1:].split("/")
    if not text[1:] or any(not _NAME_TOKEN.match(t) for t in tokens):
        raise TransportError(
            f"ROS 2 topic {name!r:.60} is not a valid name (valid: tokens of letters, digits "
            "and '_', not starting with a digit, separated by '/', e.g. /cmd_leap or "
            "robot1/joint_states)"
        )
    return text


def node_name_for(service_name: str) -> str:
    """The ROS 2 node name of service ``service_name``: ``hhm_<name>``, with every character
    a node name cannot hold as ``_``."""
    return "hhm_" + re.sub(r"[^A-Za-z0-9_]", "_", service_name)


def type_hash(msg_type: str) -> str:
    """REP-2016's ``RIHS01_<sha256>`` of ``msg_type`` (e.g. ``sensor_msgs/msg/JointState``),
    from the rosbags type store."""
    store = ros_typestore()
    try:
        return str(store.hash_rihs01(msg_type))
    except (KeyError, AttributeError) as exc:
        raise TransportError(f"no RIHS01 type hash for {msg_type}: {exc!r:.60}") from None


def dds_type_name(msg_type: str) -> str:
    """``sensor_msgs/msg/JointState`` -> ``sensor_msgs::msg::dds_::JointState_``."""
    package, kind, name = msg_type.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def mangle(name: str) -> str:
    """A name inside one liveliness key chunk: every ``/`` as ``%``."""
    return name.replace("/", "%")


@dataclass(frozen=True)
class Ros2Topic:
    """One ROS 2 topic of one type in one domain, and its keys."""

    name: str
    """Fully qualified, e.g. ``/cmd_leap``."""
    msg_type: str
    domain_id: int
    type_hash: str

    @classmethod
    def of(cls, name: str, msg_type: str, domain_id: int) -> Ros2Topic:
        return cls(qualified_topic(name), msg_type, domain_id, type_hash(msg_type))

    @property
    def dds_type(self) -> str:
        return dds_type_name(self.msg_type)

    @property
    def key(self) -> str:
        """The key its samples are put on."""
        return f"{self.domain_id}/{self.name[1:]}/{self.dds_type}/{self.type_hash}"

    @property
    def any_type_key(self) -> str:
        """Every type's samples on this topic: a subscriber on it sees a foreign type, to
        count it, where one on :attr:`key` would not see it at all."""
        return f"{self.domain_id}/{self.name[1:]}/*/*"

    def check_key(self, key: str) -> None:
        """DecodeError('wrong-type') unless ``key`` carries this topic's type and hash."""
        head, _, hash_ = key.rpartition("/")
        _, _, dds = head.rpartition("/")
        if dds != self.dds_type or hash_ != self.type_hash:
            raise DecodeError(
                "wrong-type",
                f"{self.name} sample of type {dds} {hash_:.20}… (expected "
                f"{self.dds_type} {self.type_hash:.20}…)",
            )


@dataclass(frozen=True)
class Ros2Node:
    """The ROS 2 node a session announces: ``ros2 node list`` shows ``/<name>``."""

    name: str
    domain_id: int
    zid: str
    """The Zenoh session's id (hex), the token's session chunk."""
    node_id: int = 0

    @property
    def token_key(self) -> str:
        return (
            f"{LIVELINESS_PREFIX}/{self.domain_id}/{self.zid}/{self.node_id}/{self.node_id}"
            f"/NN/%/%/{self.name}"
        )

    def entity_token_key(self, entity_id: int, kind: str, topic: Ros2Topic, qos: str) -> str:
        """The token of a publisher (``MP``) or subscription (``MS``) of this node."""
        return (
            f"{LIVELINESS_PREFIX}/{self.domain_id}/{self.zid}/{self.node_id}/{entity_id}"
            f"/{kind}/%/%/{self.name}/{mangle(topic.name)}/{topic.dds_type}/{topic.type_hash}"
            f"/{qos}"
        )


@dataclass(frozen=True)
class Attachment:
    """What rides with every rmw_zenoh sample."""

    seq: int
    stamp_ns: int
    """The source timestamp: when the publisher put the sample (ns since the Unix epoch)."""
    gid: bytes

    def encode(self) -> bytes:
        return ATTACHMENT.pack(self.seq, self.stamp_ns, len(self.gid), self.gid)

    @classmethod
    def parse(cls, raw: bytes | None) -> Attachment:
        if raw is None:
            raise DecodeError("no-attachment", "a ROS 2 sample without its attachment")
        if len(raw) != ATTACHMENT.size:
            raise DecodeError(
                "bad-attachment", f"attachment of {len(raw)} bytes (expected {ATTACHMENT.size})"
            )
        seq, stamp, gid_len, gid = ATTACHMENT.unpack(raw)
        if gid_len != GID_SIZE:
            raise DecodeError("bad-attachment", f"GID length {gid_len} (expected {GID_SIZE})")
        return cls(seq, stamp, gid)


def gid_of(token_key: str) -> bytes:
    """A publisher's GID: 16 bytes of the SHA-256 of its liveliness key, unique per session
    and entity, the same for every sample it puts."""
    return hashlib.sha256(token_key.encode()).digest()[:GID_SIZE]


class Ros2Publisher:
    """One rmw_zenoh publisher: a Zenoh publisher on the topic's key, its ``MP`` token, and
    the sequence number and GID its attachment carries."""

    def __init__(self, session, node: Ros2Node, topic: Ros2Topic, entity_id: int) -> None:
        import zenoh

        token_key = node.entity_token_key(entity_id, "MP", topic, DEFAULT_QOS)
        self.topic = topic
        self.gid = gid_of(token_key)
        self.seq = 0
        self._publisher = session.declare_publisher(
            topic.key, encoding=zenoh.Encoding.APPLICATION_CDR
        )
        self._token = session.liveliness().declare_token(token_key)

    def put(self, payload: bytes) -> None:
        self.seq += 1
        attachment = ATTACHMENT.pack(self.seq, time.time_ns(), GID_SIZE, self.gid)
        self._publisher.put(payload, attachment=attachment)

    @property
    def matched(self) -> bool:
        """Whether a subscriber is there (Zenoh's matching status)."""
        return bool(self._publisher.matching_status.matching)

    def undeclare(self) -> None:
        self._token.undeclare()
        self._publisher.undeclare()


class Ros2Subscription:
    """One rmw_zenoh subscription: its ``MS`` token and a Zenoh subscriber on every type of
    the topic, each sample checked by :meth:`check` before it is decoded."""

    def __init__(self, session, node: Ros2Node, topic: Ros2Topic, entity_id: int, handler):
        self.topic = topic
        self.subscriber = session.declare_subscriber(topic.any_type_key, handler)
        self._token = session.liveliness().declare_token(
            node.entity_token_key(entity_id, "MS", topic, DEFAULT_QOS)
        )

    def check(self, sample) -> Attachment:
        """The sample's attachment, once its key and attachment are a ROS 2 sample of this
        topic's type; DecodeError (wrong-type, no-attachment, bad-attachment) otherwise."""
        self.topic.check_key(str(sample.key_expr))
        raw = sample.attachment
        return Attachment.parse(None if raw is None else bytes(raw.to_bytes()))

    def undeclare(self) -> None:
        self._token.undeclare()
        self.subscriber.undeclare()


def declare_node(session, name: str, domain_id: int):
    """Announce node ``name`` on ``session``: its :class:`Ros2Node` and liveliness token."""
    node = Ros2Node(name, domain_id, str(session.info.zid()))
    return node, session.liveliness().declare_token(node.token_key)


# ------------------------------------------------------------------------------ messages


def _split_stamp(stamp_ns: int) -> tuple[int, int]:
    sec, nanosec = divmod(int(stamp_ns), 10**9)
    if not -(2**31) <= sec < 2**31:
        raise TransportError(f"stamp {stamp_ns} ns does not fit a ROS 2 Time's int32 seconds")
    return sec, nanosec


class JointStateEncoder:
    """``sensor_msgs/msg/JointState`` CDR for one publisher's joint names and frame id.

    Why not rosbags per frame: its serialise takes 28 µs a frame here, a tenth of what the
    service adds at 1 kHz. With the names and frame id fixed, every field but the stamp and
    the positions has the same bytes in every message, so rosbags serialises the message
    once and each frame only writes the stamp and positions into a copy, at the offsets found
    in that serialisation (2 µs). The result is rosbags' bytes exactly (tested against it).
    Velocity and effort are empty: a position command."""

    def __init__(self, names: Sequence[str], frame_id: str) -> None:
        self.names = tuple(names)
        n = len(self.names)
        if n == 0:
            raise TransportError("a JointState needs at least one joint")
        marker = np.arange(1, n + 1, dtype="<f8") * np.pi * 1e5  # bytes no name holds
        stamp = (1_234_567_890, 987_654_321)
        template = self._rosbags(marker, stamp, frame_id)
        self._positions_at = template.find(marker.tobytes())
        if (
            self._positions_at < 0
            or template.find(marker.tobytes(), self._positions_at + 1) >= 0
            or template[4:12] != struct.pack("<iI", *stamp)
        ):  # a layout other than CDR's for this message: refuse rather than guess
            raise TransportError("JointState CDR layout not as expected (rosbags changed?)")
        self._template = bytes(template)
        self._n = n

    def _rosbags(self, position: np.ndarray, stamp: tuple[int, int], frame_id: str) -> bytes:
        types = ros_typestore().types
        msg = types[JOINT_STATE](
            header=types["std_msgs/msg/Header"](
                stamp=types["builtin_interfaces/msg/Time"](sec=stamp[0], nanosec=stamp[1]),
                frame_id=frame_id,
            ),
            name=list(self.names),
            position=np.ascontiguousarray(position, dtype=np.float64),
            velocity=np.zeros(0, dtype=np.float64),
            effort=np.zeros(0, dtype=np.float64),
        )
        return bytes(ros_typestore().serialize_cdr(msg, JOINT_STATE))

    def encode(self, position: np.ndarray, stamp_ns: int) -> bytes:
        """One message: ``header.stamp`` = ``stamp_ns``, ``position`` in the names' order."""
        values = np.ascontiguousarray(position, dtype="<f8")
        if values.shape != (self._n,):
            raise TransportError(f"{values.size} positions for {self._n} joint names")
        buf = bytearray(self._template)
        struct.pack_into("<iI", buf, 4, *_split_stamp(stamp_ns))
        at = self._positions_at
        buf[at : at + 8 * self._n] = values.tobytes()
        return bytes(buf)


def decode_joint_state(payload: bytes) -> tuple[tuple[str, ...], np.ndarray, int]:
    """``(names, position, stamp_ns)`` of a JointState CDR; DecodeError('undecodable')."""
    try:
        msg = ros_typestore().deserialize_cdr(payload, JOINT_STATE)
    except Exception as exc:  # rosbags raises several types for malformed CDR
        raise DecodeError("undecodable", f"bad JointState CDR ({type(exc).__name__})") from None
    stamp = int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)
    return tuple(str(n) for n in msg.name), np.asarray(msg.position, dtype=float), stamp


def encode_pose_array(points_m: np.ndarray, stamp_ns: int, frame_id: str) -> bytes:
    """``geometry_msgs/msg/PoseArray`` CDR of keypoints (P, 3) in metres: one pose per
    keypoint, in the layout's order, identity orientation (a tracker's keypoints are points)."""
    store = ros_typestore()
    types = store.types
    sec, nanosec = _split_stamp(stamp_ns)
    point, quat, pose = (
        types["geometry_msgs/msg/Point"],
        types["geometry_msgs/msg/Quaternion"],
        types["geometry_msgs/msg/Pose"],
    )
    poses = [
        pose(
            position=point(x=float(x), y=float(y), z=float(z)),
            orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
        )
        for x, y, z in np.asarray(points_m, dtype=float).reshape(-1, 3)
    ]
    msg = types[POSE_ARRAY](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
            frame_id=frame_id,
        ),
        poses=poses,
    )
    return bytes(store.serialize_cdr(msg, POSE_ARRAY))


def decode_pose_array(payload: bytes) -> tuple[np.ndarray, int]:
    """``(points (P, 3) in metres, stamp_ns)`` of a PoseArray CDR (the poses' positions);
    DecodeError('undecodable')."""
    try:
        msg = ros_typestore().deserialize_cdr(payload, POSE_ARRAY)
    except Exception as exc:  # rosbags raises several types for malformed CDR
        raise DecodeError("undecodable", f"bad PoseArray CDR ({type(exc).__name__})") from None
    stamp = int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)
    points = np.array(
        [(p.position.x, p.position.y, p.position.z) for p in msg.poses], dtype=float
    ).reshape(-1, 3)
    return points, stamp


# ------------------------------------------------------------------------------ renaming


@dataclass(frozen=True)
class JointNames:
    """The names and order a ROS 2 driver uses for hhm's joints (``--ros2-names FILE``).

    The file (YAML) maps every joint hhm carries to the driver's name for it, in the
    driver's order::

        # LEAP hand node: cmd_leap takes positions named 0..15, in this order
        joints:
          index_mcp_spread: "0"
          index_mcp: "1"
          ...

    Every hhm joint must be listed exactly once and no driver name twice: a robot driven
    with one joint missing or doubled is a mistake to refuse at start, not at run time.
    """

    hhm: tuple[str, ...]
    """hhm's joint names, in the driver's order."""
    ros: tuple[str, ...]
    """The driver's names, in the same order."""

    @classmethod
    def identity(cls, names: Sequence[str]) -> JointNames:
        return cls(tuple(names), tuple(names))

    @classmethod
    def load(cls, path: str | Path, valid: Sequence[str] | None) -> JointNames:
        """Read and check a names file; ``valid`` None checks its form alone (before a
        build, when the hand's joints are not known yet)."""
        import yaml

        path = Path(path)
        try:
            doc = yaml.safe_load(path.read_text())
        except OSError as exc:
            raise TransportError(f"{path}: cannot read: {exc.strerror or exc}") from None
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f"line {mark.line + 1}: " if mark is not None else ""
            raise TransportError(f"{path}: {where}not YAML") from None
        if (
            not isinstance(doc, dict)
            or set(doc) != {"joints"}
            or not isinstance(doc["joints"], dict)
        ):
            raise TransportError(
                f"{path}: expected one key 'joints', a mapping of hhm joint to driver name"
            )
        pairs = []
        for key, value in doc["joints"].items():
            if valid is not None and str(key) not in valid:
                raise TransportError(
                    f"{path}: joints.{key}: not a joint of this hand (valid: {', '.join(valid)})"
                )
            if not isinstance(value, (str, int)) or isinstance(value, bool) or not str(value):
                raise TransportError(f"{path}: joints.{key}: the driver's name must be a string")
            pairs.append((str(key), str(value)))
        missing = [n for n in valid or () if n not in {k for k, _ in pairs}]
        if missing:
            raise TransportError(
                f"{path}: joints: {missing[0]} is not listed (every joint of the hand must be: "
                f"{', '.join(valid)})"
            )
        ros = [v for _, v in pairs]
        twice = sorted({v for v in ros if ros.count(v) > 1})
        if twice:
            raise TransportError(f"{path}: joints: driver name '{twice[0]}' is given twice")
        return cls(tuple(k for k, _ in pairs), tuple(ros))

    def order_of(self, hhm_names: Sequence[str]) -> np.ndarray:
        """Indices taking a vector in ``hhm_names`` order to the driver's order."""
        index = {n: i for i, n in enumerate(hhm_names)}
        return np.array([index[n] for n in self.hhm], dtype=int)

    def to_hhm(self, ros_names: Sequence[str]) -> tuple[str, ...]:
        """A message's driver names as hhm's (an unknown name stays as it is, so that the
        message is refused as ``wrong-names`` naming it)."""
        back = dict(zip(self.ros, self.hhm))
        return tuple(back.get(n, n) for n in ros_names)


# ------------------------------------------------------------------------------ options


@dataclass(frozen=True)
class Ros2Options:
    """What ``hhm serve --ros2-*`` speaks, validated at construction."""

    output_topic: str | None = None
    """Publish each mapped frame as JointState here (``--ros2-output``)."""
    input_topic: str | None = None
    """Take master input from here (``--ros2-input``): JointState for joint input,
    PoseArray for keypoint input."""
    domain_id: int = 0
    frame_id: str | None = None
    """The output's ``header.frame_id``; None: the slave hand's name."""
    output_names: Path | None = None
    """A :class:`JointNames` file renaming and ordering the output for a driver."""
    input_names: Path | None = None
    """A :class:`JointNames` file giving the input publisher's names for the master joints."""

    def __post_init__(self) -> None:
        if self.output_names is not None and self.output_topic is None:
            raise TransportError("--ros2-names renames the output: it needs --ros2-output")
        if self.input_names is not None and self.input_topic is None:
            raise TransportError("--ros2-input-names renames the input: it needs --ros2-input")
        if self.output_topic is None and self.input_topic is None:
            raise TransportError(
                "ROS 2 options without a topic: give --ros2-output TOPIC or --ros2-input TOPIC"
            )
        for field_name in ("output_topic", "input_topic"):
            value = getattr(self, field_name)
            if value is not None:
                object.__setattr__(self, field_name, qualified_topic(value))
        if not 0 <= self.domain_id <= DOMAIN_ID_MAX:
            raise TransportError(
                f"ROS 2 domain id {self.domain_id} is out of range (valid: 0-{DOMAIN_ID_MAX})"
            )
        for path in (self.output_names, self.input_names):
            if path is not None:
                JointNames.load(path, None)  # its form now, its names once the hand is known


class Ros2Endpoint:
    """The ROS 2 side of one ``hhm serve``: its node, its JointState publisher and its input
    subscription, with the names and order the driver and the input node use.

    Built before the session opens, so that a bad topic, names file or a missing rosbags is
    one line before anything starts; :meth:`open` declares everything on the session."""

    def __init__(
        self,
        options: Ros2Options,
        node_name: str,
        input_kind: str,
        output_names: Sequence[str],
        master_names: Sequence[str],
        default_frame_id: str,
    ) -> None:
        self.options = options
        self.node_name = node_name
        self.input_kind = input_kind
        domain = options.domain_id
        self.output = self.input = None
        self.frame_id = default_frame_id if options.frame_id is None else options.frame_id
        if options.output_topic is not None:
            self.output = Ros2Topic.of(options.output_topic, JOINT_STATE, domain)
            names = (
                JointNames.load(options.output_names, output_names)
                if options.output_names is not None
                else JointNames.identity(output_names)
            )
            self.output_names = names
            self._out_order = names.order_of(output_names)
        if options.input_topic is not None:
            if input_kind not in INPUT_TYPES:
                raise TransportError(
                    f"unknown input '{input_kind}' (valid: {', '.join(INPUT_TYPES)})"
                )
            if input_kind == "keypoints" and options.input_names is not None:
                raise TransportError(
                    "--ros2-input-names renames joints; keypoint input (PoseArray) has none"
                )
            self.input = Ros2Topic.of(options.input_topic, INPUT_TYPES[input_kind], domain)
            self.input_names = (
                JointNames.load(options.input_names, master_names)
                if options.input_names is not None
                else JointNames.identity(master_names)
            )
        self._gid: bytes | None = None
        self.publisher: Ros2Publisher | None = None
        self.subscription: Ros2Subscription | None = None
        # the first use of the type store builds it (about 0.1 s): not on the first frame
        if self.output is not None:
            self._encoder = JointStateEncoder(self.output_names.ros, self.frame_id)
        decode_pose_array(encode_pose_array(np.zeros((1, 3)), 0, ""))

    def open(self, session, handler=None):
        """Declare the node, the publisher and (with ``handler``) the subscription; returns
        the Zenoh subscriber of the input, or None."""
        self.node, self._node_token = declare_node(session, self.node_name, self.options.domain_id)
        if self.output is not None:
            self.publisher = Ros2Publisher(session, self.node, self.output, 1)
        if self.input is not None and handler is not None:
            self.subscription = Ros2Subscription(session, self.node, self.input, 2, handler)
            return self.subscription.subscriber
        return None

    def publish(self, q_out: np.ndarray, stamp_ns: int) -> None:
        """One mapped frame as JointState, in the driver's names and order; ``stamp_ns`` (the
        master frame's stamp) as ``header.stamp``."""
        self.publisher.put(self._encoder.encode(q_out[self._out_order], stamp_ns))

    def read(self, sample):
        """``(message, gid)`` of one input sample: a JointMessage (names as hhm's) or a
        KeypointMessage, and its publisher's GID. DecodeError for a sample to refuse."""
        from hhm_cli.io.codecs import JointMessage, checked
        from hhm_cli.io.keypoint_codecs import KeypointMessage, layout_of_count

        attachment = self.subscription.check(sample)
        payload = bytes(sample.payload.to_bytes())
        if self.input_kind == "keypoints":
            points, stamp = decode_pose_array(payload)
            message = KeypointMessage(attachment.seq, stamp, layout_of_count(len(points)), points)
        else:
            names, position, stamp = decode_joint_state(payload)
            hhm_names = self.input_names.to_hhm(names) if names else None
            message = checked(JointMessage(attachment.seq, stamp, position, hhm_names))
        return message, attachment.gid

    def new_publisher(self, gid: bytes) -> bool:
        """Whether an accepted sample's publisher differs from the last accepted one's (a
        new stream: it counts its own sequence numbers)."""
        new = self._gid is not None and gid != self._gid
        self._gid = gid
        return new

    def describe(self) -> dict:
        """The ``ros2`` part of the service's info reply."""
        doc: dict = {"node": f"/{self.node_name}", "domain_id": self.options.domain_id}
        if self.output is not None:
            doc["output"] = {
                "topic": self.output.name,
                "type": self.output.msg_type,
                "key": self.output.key,
                "frame_id": self.frame_id,
                "joint_names": list(self.output_names.ros),
            }
        if self.input is not None:
            doc["input"] = {
                "topic": self.input.name,
                "type": self.input.msg_type,
                "key": self.input.key,
            }
        return doc

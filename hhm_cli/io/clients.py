"""The service's clients: ``hhm send`` (joint and keypoint CSVs, paced, or as a ROS 2 topic),
``hhm echo`` (the slave stream, or a ROS 2 topic) and the ``info`` query.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable

import numpy as np
import zenoh

from hhm_cli.errors import TransportError
from hhm_cli.io.codecs import (
    ENCODINGS,
    ZENOH_ENCODING,
    DecodeError,
    JointMessage,
    arrange,
    checked,
    decode,
    encode,
    encoding_of,
    ros_typestore,
)
from hhm_cli.io.keypoint_codecs import (
    KEYPOINT_ZENOH_ENCODING,
    KeypointMessage,
    encode_keypoints,
)
from hhm_cli.io.session import (
    ServiceKeys,
)


def fetch_info(session: zenoh.Session, keys: ServiceKeys, timeout_s: float = 5.0) -> dict:
    """Ask a running service for its info document; wait for it to come up."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for reply in session.get(keys.info, timeout=1.0):
            if reply.ok is not None:
                return json.loads(bytes(reply.ok.payload.to_bytes()))
        time.sleep(0.1)
    raise TransportError(f"no hhm service answered on {keys.info} within {timeout_s:g} s")


def send_rows(
    session: zenoh.Session,
    keys: ServiceKeys,
    names: tuple[str, ...],
    rows,
    rate_hz: float,
    form: str = "binary",
) -> int:
    """Publish master joint rows at ``rate_hz`` (0: as fast as possible); returns the count."""

    def frame(seq: int, row) -> bytes:
        return encode(JointMessage(seq, time.time_ns(), np.asarray(row, dtype=float), names), form)

    # Encode once before pacing: the first jointstate encode builds the rosbags type store
    # (about 0.1 s), and catching up after it would send a burst the service collapses.
    encode(JointMessage(0, 0, np.zeros(len(names)), names), form)
    return _publish_paced(session, keys.master, ZENOH_ENCODING[form], frame, rows, rate_hz)


def send_keypoints(
    session: zenoh.Session,
    keys: ServiceKeys,
    layout,
    frames,
    rate_hz: float,
    form: str = "binary",
) -> int:
    """Publish keypoint frames ((P, 3) each, the layout's order, the service's unit) at
    ``rate_hz`` to ``hhm/<name>/master/keypoints``; returns the count."""

    def frame(seq: int, points) -> bytes:
        message = KeypointMessage(seq, time.time_ns(), layout, np.asarray(points, dtype=float))
        return encode_keypoints(message, form)

    encoding = KEYPOINT_ZENOH_ENCODING[form]
    return _publish_paced(session, keys.keypoints, encoding, frame, frames, rate_hz)


def _publish_paced(session, key: str, encoding: str, frame, items, rate_hz: float) -> int:
    """Publish ``frame(seq, item)`` of each item on ``key``, paced (:func:`_pace`)."""
    publisher = session.declare_publisher(key, encoding=zenoh.Encoding(encoding))
    try:
        return _pace(
            publisher.put, lambda: publisher.matching_status.matching, frame, items, rate_hz
        )
    finally:
        publisher.undeclare()


def _pace(put, matched, frame, items, rate_hz: float) -> int:
    """The one pacing loop: item ``seq`` goes out at ``start + seq / rate_hz``, once
    ``matched()`` (a subscriber is there) or after 3 s."""
    deadline = time.monotonic() + 3.0  # let the route to the service's subscriber settle
    while not matched() and time.monotonic() < deadline:
        time.sleep(0.02)
    period = 1.0 / rate_hz if rate_hz > 0 else 0.0
    start = time.perf_counter()
    sent = 0
    for seq, item in enumerate(items):
        if period:
            delay = start + seq * period - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        put(frame(seq, item))
        sent += 1
    return sent


def send_ros2(
    session: zenoh.Session,
    topic: str,
    domain_id: int,
    items,
    rate_hz: float,
    names: tuple[str, ...] | None = None,
) -> int:
    """Publish to a ROS 2 topic as an rmw_zenoh node (``hhm_send``) would: joint rows as
    ``sensor_msgs/msg/JointState`` with ``names``, or, with ``names`` None, keypoint frames
    ((P, 3) in metres) as ``geometry_msgs/msg/PoseArray``; stamps are the send time."""
    from hhm_cli.io.ros2 import (
        INPUT_TYPES,
        JointStateEncoder,
        Ros2Publisher,
        Ros2Topic,
        declare_node,
        encode_pose_array,
    )

    kind = "joints" if names is not None else "keypoints"
    ros_topic = Ros2Topic.of(topic, INPUT_TYPES[kind], domain_id)
    encoder = JointStateEncoder(names, "") if names is not None else None

    def frame(seq: int, item) -> bytes:
        if encoder is not None:
            return encoder.encode(np.asarray(item, dtype=float), time.time_ns())
        return encode_pose_array(item, time.time_ns(), "")

    frame(0, np.zeros(len(names)) if names is not None else np.zeros((1, 3)))  # build types
    node, token = declare_node(session, "hhm_send", domain_id)
    publisher = Ros2Publisher(session, node, ros_topic, 1)
    try:
        return _pace(publisher.put, lambda: publisher.matched, frame, items, rate_hz)
    finally:
        publisher.undeclare()
        token.undeclare()


def echo_ros2(
    session: zenoh.Session,
    topic: str,
    domain_id: int,
    emit: Callable[[tuple[str, ...], JointMessage], None],
    count: int | None,
    stop: threading.Event,
) -> tuple[int, dict[str, int]]:
    """Receive ``sensor_msgs/msg/JointState`` from a ROS 2 topic as an rmw_zenoh
    subscription (node ``hhm_echo``) does, handing each to ``emit(names, message)`` in the
    first message's joint order, until ``count`` or ``stop``. Returns the count and the
    samples refused, by kind (another type, no attachment, bad CDR, other names)."""
    from hhm_cli.io.ros2 import (
        JOINT_STATE,
        Ros2Subscription,
        Ros2Topic,
        declare_node,
        decode_joint_state,
    )

    ros_topic = Ros2Topic.of(topic, JOINT_STATE, domain_id)
    ros_typestore()  # build the types before the first sample
    received = 0
    refused: dict[str, int] = {}
    names: tuple[str, ...] | None = None
    done = threading.Event()
    subscription: list = []

    def on_sample(sample: zenoh.Sample) -> None:
        nonlocal received, names
        if done.is_set() or not subscription:
            return
        try:
            attachment = subscription[0].check(sample)
            got_names, position, stamp = decode_joint_state(bytes(sample.payload.to_bytes()))
            message = checked(JointMessage(attachment.seq, stamp, position, got_names or None))
            if names is None:
                names = got_names or tuple(f"joint_{i}" for i in range(len(position)))
            position = arrange(message, names)
        except DecodeError as exc:
            refused[exc.kind] = refused.get(exc.kind, 0) + 1
            return
        emit(names, JointMessage(message.seq, message.stamp_ns, position, names))
        received += 1
        if count is not None and received >= count:
            done.set()

    node, token = declare_node(session, "hhm_echo", domain_id)
    subscription.append(Ros2Subscription(session, node, ros_topic, 1, on_sample))
    try:
        while not done.is_set() and not stop.is_set():
            done.wait(0.1)
    finally:
        subscription[0].undeclare()
        token.undeclare()
    return received, refused


def echo_rows(
    session: zenoh.Session,
    keys: ServiceKeys,
    slave_names: tuple[str, ...],
    emit: Callable[[JointMessage], None],
    count: int | None,
    stop: threading.Event,
    only_encoding: str | None = None,
) -> int:
    """Receive slave frames and hand each to ``emit`` until ``count`` or ``stop``; with
    ``only_encoding``, frames in other encodings are ignored."""
    received = 0
    done = threading.Event()
    unavailable: dict[str, str] = {}  # forms that cannot decode here, and why
    problem: list[str] = []
    for form in (only_encoding,) if only_encoding else ENCODINGS:  # first use builds codecs
        try:
            decode(encode(JointMessage(0, 0, np.zeros(len(slave_names)), slave_names), form), form)
        except TransportError as exc:
            unavailable[form] = str(exc)

    def on_sample(sample: zenoh.Sample) -> None:
        nonlocal received
        if done.is_set():
            return
        try:
            form = encoding_of(str(sample.encoding))
            if only_encoding is not None and form != only_encoding:
                return
            if form in unavailable:  # it will not change: said once, and the echo ends
                problem.append(f"the service sends {form} frames: {unavailable[form]}")
                done.set()
                return
            message = decode(bytes(sample.payload.to_bytes()), form)
            position = arrange(message, slave_names)
        except DecodeError:
            return
        emit(JointMessage(message.seq, message.stamp_ns, position, slave_names))
        received += 1
        if count is not None and received >= count:
            done.set()

    subscriber = session.declare_subscriber(keys.slave, on_sample)
    while not done.is_set() and not stop.is_set():
        done.wait(0.1)
    subscriber.undeclare()
    if problem:
        raise TransportError(problem[0])
    return received

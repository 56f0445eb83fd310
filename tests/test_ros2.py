"""ROS 2 with no bridge: hhm's output and input framed as an rmw_zenoh node frames them.

The ROS 2 side of these tests is written from ros2/rmw_zenoh's ``docs/design.md`` alone, not
from hhm's code: its own key assembly (``<domain>/<topic>/<pkg>::msg::dds_::<Type>_/<hash>``,
the hash from rosbags' *Jazzy* type store where hhm uses Humble's), its own parser of the
33-byte attachment (``<q`` sequence number, ``<q`` source timestamp, one byte GID length, 16
bytes GID), its own reading of the liveliness tokens, and rosbags for the CDR. The values
are checked against ``hhm map`` of the same motion (the batch mapper), not against the
service's own encoder.
"""

from __future__ import annotations

import json
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import zenoh
from conftest import HANDS, REFERENCE_MOTION, free_port
from conftest import wait_for as _wait
from rosbags.typesys import Stores, get_typestore

from hhm_cli.errors import TransportError
from hhm_cli.io.codecs import ZENOH_ENCODING, JointMessage, encode
from hhm_cli.io.service import MappingService
from hhm_cli.io.session import open_session, zenoh_config

PAIR = str(HANDS / "paradigmatic_ubhand.yaml")
STORE = get_typestore(Stores.ROS2_JAZZY)
JOINT_STATE = "sensor_msgs/msg/JointState"
DESIGN_ATTACHMENT = struct.Struct("<qqB16s")  # docs/design.md, "Publishers"


def design_key(domain: int, topic: str, msg_type: str) -> str:
    """docs/design.md, "Topic and Service name mapping to Zenoh key expressions"."""
    package, kind, name = msg_type.split("/")
    dds = f"{package}::{kind}::dds_::{name}_"
    return f"{domain}/{topic.lstrip('/')}/{dds}/{STORE.hash_rihs01(msg_type)}"


class DesignSubscriber:
    """A ROS 2 subscription as docs/design.md describes one, on its own session."""

    def __init__(self, session, domain: int, topic: str) -> None:
        self.samples: list[tuple[int, int, bytes, object]] = []
        self.done = threading.Event()
        self.want = None
        self._sub = session.declare_subscriber(
            design_key(domain, topic, JOINT_STATE), self._on_sample
        )

    def _on_sample(self, sample) -> None:
        raw = bytes(sample.attachment.to_bytes())
        seq, stamp, gid_len, gid = DESIGN_ATTACHMENT.unpack(raw)
        assert gid_len == 16 and len(raw) == 33
        msg = STORE.deserialize_cdr(bytes(sample.payload.to_bytes()), JOINT_STATE)
        self.samples.append((seq, stamp, gid, msg))
        if self.want is not None and len(self.samples) >= self.want:
            self.done.set()

    def undeclare(self) -> None:
        self._sub.undeclare()


class DesignPublisher:
    """A ROS 2 publisher as docs/design.md describes one: CDR, the attachment, seq from 1."""

    def __init__(self, session, domain: int, topic: str, gid: bytes = b"G" * 16) -> None:
        self._pub = session.declare_publisher(design_key(domain, topic, JOINT_STATE))
        self.gid = gid
        self.seq = 0

    def put(self, names, position, stamp_ns: int) -> None:
        self.seq += 1
        self._pub.put(
            joint_state_cdr(names, position, stamp_ns),
            attachment=DESIGN_ATTACHMENT.pack(self.seq, time.time_ns(), 16, self.gid),
        )

    @property
    def matched(self) -> bool:
        return self._pub.matching_status.matching


def joint_state_cdr(names, position, stamp_ns: int) -> bytes:
    t = STORE.types
    msg = t[JOINT_STATE](
        header=t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
            frame_id="",
        ),
        name=list(names),
        position=np.ascontiguousarray(position, dtype=np.float64),
        velocity=np.zeros(0),
        effort=np.zeros(0),
    )
    return bytes(STORE.serialize_cdr(msg, JOINT_STATE))


def tokens(session, domain: int) -> list[list[str]]:
    """Every ROS 2 liveliness token of ``domain``, split into its chunks."""
    return [
        str(r.ok.key_expr).split("/")
        for r in session.liveliness().get(f"@ros2_lv/{domain}/**", timeout=2.0)
        if r.ok is not None
    ]


# ------------------------------------------------------------------------ no build needed


def test_key_and_hash_are_design_md_s_own_example():
    """docs/design.md's example key for demo_nodes_cpp's chatter, byte for byte."""
    from hhm_cli.io.ros2 import Ros2Topic

    topic = Ros2Topic.of("chatter", "std_msgs/msg/String", 0)
    assert topic.key == (
        "0/chatter/std_msgs::msg::dds_::String_/"
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    )
    assert Ros2Topic.of("/robot1/chatter", "std_msgs/msg/String", 2).key.startswith(
        "2/robot1/chatter/std_msgs::msg::dds_::String_/RIHS01_df66"
    )


def test_attachment_round_trips_design_md_s_layout():
    from hhm_cli.io.codecs import DecodeError
    from hhm_cli.io.ros2 import Attachment

    raw = DESIGN_ATTACHMENT.pack(7, 1_765_000_000_123_456_789, 16, bytes(range(16)))
    got = Attachment.parse(raw)
    assert (got.seq, got.stamp_ns, got.gid) == (7, 1_765_000_000_123_456_789, bytes(range(16)))
    assert got.encode() == raw
    for bad, kind in ((None, "no-attachment"), (raw[:20], "bad-attachment")):
        with pytest.raises(DecodeError) as err:
            Attachment.parse(bad)
        assert err.value.kind == kind
    with pytest.raises(DecodeError, match="GID length 8"):
        Attachment.parse(DESIGN_ATTACHMENT.pack(1, 2, 8, bytes(16)))


def test_domain_and_topic_names_are_checked_in_one_line():
    from hhm_cli.io.ros2 import domain_id_from, qualified_topic

    assert domain_id_from(None, {}) == 0
    assert domain_id_from(None, {"ROS_DOMAIN_ID": "42"}) == 42
    assert domain_id_from(3, {"ROS_DOMAIN_ID": "42"}) == 3  # the option wins
    with pytest.raises(TransportError, match="ROS_DOMAIN_ID='x1' is not a whole number"):
        domain_id_from(None, {"ROS_DOMAIN_ID": "x1"})
    with pytest.raises(TransportError, match=r"--ros-domain-id 233 .*0-232"):
        domain_id_from(233, {})
    assert qualified_topic("cmd_leap") == "/cmd_leap"
    assert qualified_topic("/robot1/joint_states") == "/robot1/joint_states"
    for bad in ("", "/", "a//b", "9lives", "a b", "/a/", "~/x", "{ns}/x"):
        with pytest.raises(TransportError, match="not a valid name"):
            qualified_topic(bad)


def test_names_file_renames_and_orders_and_refuses_mistakes(tmp_path):
    from hhm_cli.io.ros2 import JointNames

    hhm = ("a", "b", "c")
    good = tmp_path / "driver.yaml"
    good.write_text("joints:\n  c: '0'\n  a: 1\n  b: j2\n")
    names = JointNames.load(good, hhm)
    assert names.ros == ("0", "1", "j2")
    assert list(np.array([10.0, 20.0, 30.0])[names.order_of(hhm)]) == [30.0, 10.0, 20.0]
    assert names.to_hhm(("j2", "0", "1", "zz")) == ("b", "c", "a", "zz")
    cases = {
        "joints:\n  a: '0'\n  b: '1'\n": "c is not listed",
        "joints:\n  a: '0'\n  b: '0'\n  c: '1'\n": "driver name '0' is given twice",
        "joints:\n  a: '0'\n  b: '1'\n  c: '2'\n  d: '3'\n": r"joints.d: not a joint .*a, b, c",
        "names: {}\n": "expected one key 'joints'",
        "joints: [a, b]\n": "expected one key 'joints'",
        "joints:\n  a: [1]\n  b: '1'\n  c: '2'\n": "joints.a: the driver's name must be a string",
        "joints: {a: '0'\n": "not YAML",
    }
    for text, message in cases.items():
        bad = tmp_path / "bad.yaml"
        bad.write_text(text)
        with pytest.raises(TransportError, match=message) as err:
            JointNames.load(bad, hhm)
        assert str(bad) in str(err.value)


def test_serve_ros2_mistakes_are_one_line_and_exit_2(tmp_path):
    """Checked before any build or session: a bad topic, domain or names file."""
    missing = tmp_path / "none.yaml"
    cases = [
        (["--ros2-output", "9bad"], "not a valid name"),
        (["--ros2-output", "/ok", "--ros-domain-id", "300"], "out of range (valid: 0-232)"),
        (["--ros2-names", str(missing)], "--ros2-names renames the output: it needs --ros2-output"),
        (["--ros2-output", "/ok", "--ros2-names", str(missing)], "none.yaml: cannot read"),
        (
            ["--ros2-input", "/glove", "--ros2-input-names", str(missing), "--ros2-output", "x y"],
            "not a valid name",
        ),
    ]
    from typer.testing import CliRunner

    from hhm_cli.cli import app

    runner = CliRunner()
    for extra, message in cases:  # in this process: each is refused before anything loads
        result = runner.invoke(app, ["serve", "--pair", PAIR, *extra])
        assert result.exit_code == 2, (extra, result.output)
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], (extra, result.output)
    result = runner.invoke(app, ["echo", "--ros2", "/x"], env={"ROS_DOMAIN_ID": "nine"})
    assert result.exit_code == 2 and "ROS_DOMAIN_ID='nine'" in result.output


# ------------------------------------------------------------------------ with the seed pair


def _parse_token(chunks: list[str]) -> dict:
    """A liveliness token read by docs/design.md's "Graph Cache" format."""
    doc = {
        "domain": chunks[1],
        "zid": chunks[2],
        "node_id": chunks[3],
        "id": chunks[4],
        "kind": chunks[5],
        "enclave": chunks[6],
        "namespace": chunks[7],
        "node": chunks[8],
    }
    if len(chunks) > 9:
        doc.update(
            topic=chunks[9].replace("%", "/"), type=chunks[10], hash=chunks[11], qos=chunks[12]
        )
    return doc


def test_a_ros2_subscriber_from_design_md_gets_every_frame_equal_to_hhm_map(
    seed_build, seed_mapper, seed_batch
):
    """`hhm serve --ros2-output` as a subprocess, the authors' 801-frame motion sent at
    200 Hz with `hhm send`: a subscriber written from docs/design.md gets every frame,
    sequence numbers consecutive, stamps increasing, one GID, joint names the slave URDF's,
    values equal to `hhm map` within 1e-9 rad; the liveliness tokens read as a node and a
    publisher of that topic and type. hhm's own keys answer as before."""
    port, domain, topic = free_port(), 17, "/hhm_test/cmd"
    endpoint = f"tcp/127.0.0.1:{port}"
    serve = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hhm_cli",
            "serve",
            "--artifact",
            str(seed_build.path),
            "--pair",
            PAIR,
            "--listen",
            endpoint,
            "--ros2-output",
            topic.lstrip("/"),
            "--ros-domain-id",
            str(domain),
            "--max-lag-ms",  # what is checked is the framing: a stalled CI machine keeps
            "1000",  # every frame instead of dropping the stale ones
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = serve.stdout.readline()
        assert "ready" in line and "/hhm_hand" in line and topic in line, line + serve.stderr.read()
        session = open_session(zenoh_config(connect=[endpoint]))
        sub = DesignSubscriber(session, domain, topic)
        sub.want = 801
        time.sleep(0.3)
        found = [_parse_token(t) for t in tokens(session, domain)]
        send = subprocess.run(
            [
                sys.executable,
                "-m",
                "hhm_cli",
                "send",
                str(REFERENCE_MOTION),
                "--rate",
                "200",
                "--connect",
                endpoint,
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert send.returncode == 0, send.stderr
        assert sub.done.wait(timeout=30), f"received {len(sub.samples)} of 801"
        sub.undeclare()
        info = json.loads(bytes(next(iter(session.get("hhm/hand/info"))).ok.payload.to_bytes()))
        session.close()
    finally:
        serve.send_signal(signal.SIGTERM)
        assert serve.wait(timeout=10) == 0

    seqs = [s[0] for s in sub.samples]
    assert seqs == list(range(seqs[0], seqs[0] + 801))
    stamps = np.array([s[1] for s in sub.samples])
    assert (np.diff(stamps) > 0).all()
    assert abs(stamps[-1] * 1e-9 - time.time()) < 120  # nanoseconds since the Unix epoch
    assert len({s[2] for s in sub.samples}) == 1
    header_ns = np.array(
        [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for *_, m in sub.samples]
    )
    assert (np.diff(header_ns) > 0).all()  # the master frames' stamps, in order
    assert {m.header.frame_id for *_, m in sub.samples} == {seed_mapper.slave.hand.name}
    names = seed_mapper.output_joint_names()
    assert all(tuple(m.name) == names for *_, m in sub.samples)
    out = np.array([m.position for *_, m in sub.samples])
    assert np.abs(out - seed_mapper.output_joints(seed_batch.q_slave)).max() <= 1e-9

    nodes = [t for t in found if t["kind"] == "NN"]
    pubs = [t for t in found if t["kind"] == "MP"]
    assert [(t["node"], t["namespace"], t["domain"]) for t in nodes] == [
        ("hhm_hand", "%", str(domain))
    ]
    assert len(pubs) == 1
    pub = pubs[0]
    assert (pub["node"], pub["zid"], pub["topic"]) == ("hhm_hand", nodes[0]["zid"], topic)
    assert pub["type"] == "sensor_msgs::msg::dds_::JointState_"
    assert pub["hash"] == STORE.hash_rihs01(JOINT_STATE)
    history = pub["qos"].split(":")[2]
    assert history.split(",")[1].isdigit()  # keep-last depth, rmw_zenoh's compact QoS
    assert info["ros2"]["output"]["key"] == design_key(domain, topic, JOINT_STATE)
    assert info["counters"]["mapped"] == 801


def test_a_ros2_publisher_from_design_md_drives_the_service_and_bad_samples_are_counted(
    seed_build, seed_mapper, seed_batch, reference_motion
):
    """`--ros2-input`: JointState from a publisher written from docs/design.md (names in
    reverse order, 200 Hz) maps to `hhm map`'s output within 1e-9 rad, received on the ROS 2
    output. Bad samples sent in the middle are counted by kind; the service maps on."""
    from hhm_cli.io.ros2 import Ros2Options

    domain, in_topic, out_topic = 5, "/glove/joint_states", "/robot/cmd"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    seed_mapper.reset()  # a fresh start, as a new service's mapper has: no earlier warm start
    svc = MappingService(
        seed_mapper,
        str(seed_build.path),
        listen=[endpoint],
        log=lambda _: None,
        max_lag_s=1.0,
        ros2=Ros2Options(output_topic=out_topic, input_topic=in_topic, domain_id=domain),
    )
    svc.start()
    client = open_session(zenoh_config(connect=[endpoint]))
    try:
        sub = DesignSubscriber(client, domain, out_topic)
        pub = DesignPublisher(client, domain, in_topic)
        assert _wait(lambda: pub.matched, timeout=10)
        names = seed_mapper.master_joint_names[::-1]
        rows = reference_motion[:, ::-1]
        raw = client.declare_publisher(design_key(domain, in_topic, JOINT_STATE))
        foreign = client.declare_publisher(
            f"{domain}/{in_topic[1:]}/sensor_msgs::msg::dds_::JointState_/RIHS01_{'0' * 64}"
        )
        good_cdr = joint_state_cdr(names, rows[0], 1)
        attach = DESIGN_ATTACHMENT.pack(10**6, time.time_ns(), 16, pub.gid)
        bad = {
            "no-attachment": lambda: raw.put(good_cdr),
            "wrong-type": lambda: foreign.put(good_cdr, attachment=attach),
            "bad-attachment": lambda: raw.put(good_cdr, attachment=attach[:17]),
            "undecodable": lambda: raw.put(good_cdr[:30], attachment=attach),
            "wrong-names": lambda: raw.put(
                joint_state_cdr(["x" + n for n in names], rows[0], 1), attachment=attach
            ),
        }
        start = time.perf_counter()
        for i, row in enumerate(rows):
            delay = start + i / 200 - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            pub.put(names, row, 10**18 + i * 5_000_000)
            if i == 400:
                for send_bad in bad.values():
                    send_bad()
        sub.want = len(rows)
        assert sub.done.wait(timeout=30), f"received {len(sub.samples)} of {len(rows)}"
        status = svc.status()
    finally:
        client.close()
        svc.stop()
    for kind in bad:
        assert status["rejected"][kind] == 1, (kind, status["rejected"])
    assert status["frames_mapped"] == len(rows) and status["stream_restarts"] == 0
    out = np.array([m.position for *_, m in sub.samples])
    assert np.abs(out - seed_mapper.output_joints(seed_batch.q_slave)).max() <= 1e-9
    header_ns = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for *_, m in sub.samples]
    assert header_ns == [10**18 + i * 5_000_000 for i in range(len(rows))]  # the input's stamps


def test_send_serve_echo_over_ros2_in_one_pipeline_with_a_driver_s_names(
    seed_build, seed_mapper, seed_batch, tmp_path
):
    """`hhm send --ros2` -> `hhm serve --ros2-input --ros2-output --ros2-names` ->
    `hhm echo --ros2`: the echo prints the driver's names, in its order, and the values of
    `hhm map` for the first 200 frames."""
    names = seed_mapper.output_joint_names()
    order = list(reversed(range(len(names))))
    names_file = tmp_path / "driver.yaml"
    names_file.write_text(
        "joints:\n" + "".join(f"  {names[i]}: 'motor_{k}'\n" for k, i in enumerate(order))
    )
    motion = tmp_path / "motion.csv"
    motion.write_text("".join(REFERENCE_MOTION.read_text().splitlines(True)[:201]))
    endpoint = f"tcp/127.0.0.1:{free_port()}"

    def hhm(*args, **kw):
        return subprocess.Popen(
            [sys.executable, "-m", "hhm_cli", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            **kw,
        )

    serve = hhm(
        "serve",
        "--artifact",
        str(seed_build.path),
        "--pair",
        PAIR,
        "--listen",
        endpoint,
        "--max-lag-ms",
        "1000",
        "--ros2-input",
        "glove",
        "--ros2-output",
        "cmd",
        "--ros2-names",
        str(names_file),
    )
    try:
        assert "ready" in serve.stdout.readline(), serve.stderr.read()
        echo = hhm("echo", "--ros2", "cmd", "--count", "200", "--connect", endpoint)
        time.sleep(1.0)
        send = hhm("send", str(motion), "--ros2", "/glove", "--rate", "200", "--connect", endpoint)
        assert send.wait(timeout=60) == 0, send.stderr.read()
        out, err = echo.communicate(timeout=30)
        assert echo.returncode == 0, err
    finally:
        serve.send_signal(signal.SIGTERM)
        serve.wait(timeout=10)
    lines = out.splitlines()
    assert lines[0].split(",") == [f"motor_{k}" for k in range(len(names))]
    got = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    expected = seed_mapper.output_joints(seed_batch.q_slave[:200])[:, order]
    assert got.shape == expected.shape and np.abs(got - expected).max() <= 1e-6  # CSV digits
    assert "200 frames from ROS 2 topic /cmd" in err


def test_through_a_router_as_rmw_zenohd_runs_it(seed_build, seed_mapper, reference_motion):
    """The ROS 2 set-up: a Zenoh router (here zenoh-python's, in rmw_zenohd's place, gossip
    on), the service and a ROS 2 subscriber both connecting to it only. Frames reach the
    subscriber, and the service sees the router."""
    from hhm_cli.io.ros2 import Ros2Options

    router_endpoint = f"tcp/127.0.0.1:{free_port()}"
    conf = zenoh_config(listen=[router_endpoint])
    conf.insert_json5("mode", '"router"')
    router = open_session(conf)
    seed_mapper.reset()  # a fresh start, as a new service's mapper has: no earlier warm start
    svc = MappingService(
        seed_mapper,
        str(seed_build.path),
        listen=["tcp/127.0.0.1:0"],
        connect=[router_endpoint],
        log=lambda _: None,
        max_lag_s=1.0,
        ros2=Ros2Options(output_topic="cmd", domain_id=0),
    )
    svc.start()
    peer = open_session(zenoh_config(listen=["tcp/127.0.0.1:0"], connect=[router_endpoint]))
    try:
        sub = DesignSubscriber(peer, 0, "/cmd")
        sub.want = 50
        master = peer.declare_publisher(
            svc.keys.master, encoding=zenoh.Encoding(ZENOH_ENCODING["binary"])
        )

        assert _wait(lambda: master.matching_status.matching, timeout=10)
        time.sleep(0.3)
        for i, row in enumerate(reference_motion[:50]):
            master.put(encode(JointMessage(i, i + 1, row), "binary"))
            time.sleep(0.005)
        assert sub.done.wait(timeout=10), f"received {len(sub.samples)} of 50"
        assert svc.routers() == [str(router.info.zid())]
        # gossip: the router told each peer the other's endpoint, and they connected
        assert str(peer.info.zid()) in [str(z) for z in svc._session.info.peers_zid()]
    finally:
        peer.close()
        svc.stop()
        router.close()


def pose_array_cdr(points_m, stamp_ns: int) -> bytes:
    t = STORE.types
    poses = [
        t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z)),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        for x, y, z in points_m
    ]
    msg = t["geometry_msgs/msg/PoseArray"](
        header=t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
            frame_id="tracker",
        ),
        poses=poses,
    )
    return bytes(STORE.serialize_cdr(msg, "geometry_msgs/msg/PoseArray"))


def test_a_tracker_s_pose_array_drives_keypoint_input(seed_build, seed_mapper):
    """`--input keypoints --ros2-input`: a real hand's poses (handy.js, right, WebXR's 25
    joints, metres) as PoseArray from a publisher written from docs/design.md map to the
    library's stream fit then map of the same frames; a PoseArray of 5 poses is refused as
    wrong-length and the next frame maps."""
    from conftest import DATA

    from hhm_cli.fitting.fit import FitOptions, KeypointFitter
    from hhm_cli.fitting.layouts import LAYOUTS
    from hhm_cli.io.codecs import decode
    from hhm_cli.io.ros2 import Ros2Options
    from hhm_cli.mapping.mapper import HybridMapper

    frames = np.load(DATA / "recordings" / "handy_js" / "handy_poses_right_webxr25_m.npy")
    frames = frames[:30]
    domain, topic = 3, "/hand_tracker/keypoints"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    seed_mapper.reset()  # a fresh start, as a new service's mapper has: no earlier warm start
    svc = MappingService(
        seed_mapper,
        str(seed_build.path),
        listen=[endpoint],
        log=lambda _: None,
        input_kind="keypoints",
        max_lag_s=1.0,
        ros2=Ros2Options(input_topic=topic, domain_id=domain),
    )
    svc.start()
    client = open_session(zenoh_config(connect=[endpoint]))
    got = []
    try:
        client.declare_subscriber(
            svc.keys.slave, lambda s: got.append(decode(bytes(s.payload.to_bytes()), "binary"))
        )
        key = design_key(domain, topic, "geometry_msgs/msg/PoseArray")
        pub = client.declare_publisher(key)
        assert _wait(lambda: pub.matching_status.matching, timeout=10)
        time.sleep(0.3)
        for i, f in enumerate(frames):
            attach = DESIGN_ATTACHMENT.pack(i + 1, time.time_ns(), 16, b"T" * 16)
            pub.put(pose_array_cdr(f, 10**18 + i * 10**7), attachment=attach)
            if i == 10:
                pub.put(pose_array_cdr(f[:5], 1), attachment=attach)
            time.sleep(0.01)
        assert _wait(lambda: len(got) == len(frames), timeout=10), f"{len(got)} of {len(frames)}"
        status = svc.status()
    finally:
        client.close()
        svc.stop()
    assert status["rejected"]["wrong-length"] == 1
    ref = HybridMapper.from_files(seed_build.path)
    fitter = KeypointFitter(  # as the service builds it: with the pair's contact regions
        seed_mapper.master, LAYOUTS["webxr"], 1.0, None, FitOptions(), ref.master_contact_regions()
    )
    expected = np.array([ref.map(fitter.fit(f).q).q_slave for f in frames])
    assert np.abs(np.array([m.position for m in got]) - expected).max() < 1e-9


def test_the_shipped_allegro_driver_order_loads_and_orders_0_to_15():
    from hhm_cli.io.ros2 import JointNames
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand

    allegro = build_hand(load_hand(HANDS / "allegro_right.yaml")).model_joint_names
    names = JointNames.load(HANDS / "ros2" / "allegro_driver.yaml", allegro)
    assert names.ros == tuple(f"joint_{i}.0" for i in range(16))
    values = np.array([float(n[6:-2]) for n in allegro])  # each joint's number, hhm's order
    assert list(values[names.order_of(allegro)]) == list(range(16))


def test_joint_state_encoder_writes_rosbags_own_bytes():
    """The template encoder against rosbags' serialiser (Jazzy's store here), for names and
    frame ids of every length modulo the CDR alignments, and stamps either side of 0."""
    from hhm_cli.io.ros2 import JointStateEncoder

    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 7, 16, 22):
        for frame_len in (0, 1, 2, 3, 4, 5):
            names = ["j" * int(rng.integers(1, 9)) + str(i) for i in range(n)]
            frame_id = "f" * frame_len
            encoder = JointStateEncoder(names, frame_id)
            for stamp in (0, 1, 10**18 + 123, -(10**9) - 5, int(rng.integers(0, 2**31 * 10**9))):
                q = rng.normal(size=n)
                expected = joint_state_cdr(names, q, stamp) if frame_len == 0 else None
                if expected is None:
                    t = STORE.types
                    sec, ns = divmod(stamp, 10**9)
                    msg = t[JOINT_STATE](
                        header=t["std_msgs/msg/Header"](
                            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=ns),
                            frame_id=frame_id,
                        ),
                        name=names,
                        position=q,
                        velocity=np.zeros(0),
                        effort=np.zeros(0),
                    )
                    expected = bytes(STORE.serialize_cdr(msg, JOINT_STATE))
                assert encoder.encode(q, stamp) == expected, (n, frame_len, stamp)
    with pytest.raises(TransportError, match="3 positions for 2 joint names"):
        JointStateEncoder(["a", "b"], "").encode(np.zeros(3), 0)


def test_input_names_file_takes_a_glove_node_s_own_names(
    seed_build, seed_mapper, seed_batch, reference_motion, tmp_path
):
    """`--ros2-input-names`: a glove node publishing the master's joints under its own names
    (glove_0..) maps as the master's; a name the file does not give is `wrong-names`."""
    from hhm_cli.io.ros2 import Ros2Options

    master = seed_mapper.master_joint_names
    names_file = tmp_path / "glove.yaml"
    names_file.write_text(
        "joints:\n" + "".join(f"  {n}: glove_{i}\n" for i, n in enumerate(master))
    )
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    seed_mapper.reset()
    svc = MappingService(
        seed_mapper,
        str(seed_build.path),
        listen=[endpoint],
        log=lambda _: None,
        max_lag_s=1.0,
        ros2=Ros2Options(input_topic="/glove", output_topic="/cmd", input_names=names_file),
    )
    svc.start()
    client = open_session(zenoh_config(connect=[endpoint]))
    try:
        sub = DesignSubscriber(client, 0, "/cmd")
        sub.want = 40
        pub = DesignPublisher(client, 0, "/glove")
        assert _wait(lambda: pub.matched, timeout=10)
        glove = [f"glove_{i}" for i in range(len(master))]
        for i, row in enumerate(reference_motion[:40]):
            pub.put(glove, row, i + 1)
            time.sleep(0.005)
        pub.put([*glove[:-1], "glove_x"], row, 99)
        assert sub.done.wait(timeout=10), f"{len(sub.samples)} of 40"
        assert _wait(lambda: svc.status()["rejected"]["wrong-names"] == 1, timeout=10)
    finally:
        client.close()
        svc.stop()
    out = np.array([m.position for *_, m in sub.samples])
    assert np.abs(out - seed_mapper.output_joints(seed_batch.q_slave[:40])).max() <= 1e-9


def test_with_no_endpoint_given_serve_joins_the_ros2_router_and_says_when_there_is_none(
    seed_build,
):
    """With `--ros2-*` and no `--listen`/`--connect` the session is an rmw_zenoh node's:
    connect to tcp/localhost:7447, listen on a free port. No router there: one line, and the
    service runs on (it keeps trying)."""
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", 7447))
        except OSError:
            pytest.skip("something listens on 7447 here (a router?): not the case to test")
    serve = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hhm_cli",
            "serve",
            "--artifact",
            str(seed_build.path),
            "--pair",
            PAIR,
            "--ros2-output",
            "cmd",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert "ready" in serve.stdout.readline()
        time.sleep(0.5)
        assert serve.poll() is None  # running
    finally:
        serve.send_signal(signal.SIGTERM)
        _, err = serve.communicate(timeout=10)
    assert serve.returncode == 0
    assert "no Zenoh router on tcp/localhost:7447 yet" in err and "rmw_zenohd" in err

"""`hhm serve`: live mapping over Zenoh (loopback, explicit endpoints, no multicast)."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import zenoh
from conftest import HANDS, REFERENCE_MOTION, free_port
from conftest import wait_for as _wait

from hhm_cli.errors import TransportError
from hhm_cli.io.codecs import ZENOH_ENCODING, JointMessage, decode, encode
from hhm_cli.io.service import DEFAULT_MAX_LAG_S, MAX_WAITING, MappingService
from hhm_cli.io.session import ServiceKeys, open_session, zenoh_config

PAIR = str(HANDS / "paradigmatic_ubhand.yaml")


def _hhm(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "hhm_cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


def _serve(seed_build, endpoint: str, *extra: str) -> subprocess.Popen:
    """`hhm serve` of the seed artifact on ``endpoint`` as a subprocess."""
    return _hhm(
        "serve", "--artifact", str(seed_build.path), "--pair", PAIR, "--listen", endpoint, *extra
    )


def _wait_ready(proc: subprocess.Popen, timeout: float = 60.0) -> str:
    line = proc.stdout.readline()
    assert "ready" in line, line + proc.stderr.read()
    return line


def test_end_to_end_matches_hhm_map(seed_build, seed_batch):
    """serve as a subprocess, send the 801-frame motion with `hhm send`, receive with an
    independent subscriber: every frame, in order, equal to map_batch within 1e-6 rad."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    serve = _serve(seed_build, endpoint)
    try:
        line = _wait_ready(serve)
        assert "hhm/hand/master/joints" in line and "hhm/hand/slave/joints" in line
        session = open_session(zenoh_config(connect=[endpoint]))
        got: list[JointMessage] = []
        done = threading.Event()

        def on_sample(sample):
            got.append(decode(bytes(sample.payload.to_bytes()), "binary"))
            if len(got) == 801:
                done.set()

        sub = session.declare_subscriber("hhm/hand/slave/joints", on_sample)
        send = _hhm("send", str(REFERENCE_MOTION), "--rate", "50", "--connect", endpoint)
        assert send.wait(timeout=120) == 0, send.stderr.read()
        assert done.wait(timeout=30), f"received {len(got)} of 801"
        sub.undeclare()
        info = json.loads(bytes(next(iter(session.get("hhm/hand/info"))).ok.payload.to_bytes()))
        session.close()
        assert [m.seq for m in got] == list(range(801))
        out = np.array([m.position for m in got])
        assert np.abs(out - seed_batch.q_slave).max() <= 1e-6
        assert info["counters"]["dropped_stale"] == 0 and info["counters"]["mapped"] == 801
        assert info["max_lag_ms"] == DEFAULT_MAX_LAG_S * 1e3  # the CLI keeps the default
        assert info["process"]["realtime_priority"] is None  # real-time only when asked
        assert info["process"]["gc_frozen_objects"] > 10_000  # the heap was frozen once up
        serve.send_signal(signal.SIGTERM)
        assert serve.wait(timeout=10) == 0  # clean exit on SIGTERM, session closed, no hang
    finally:
        if serve.poll() is None:
            serve.kill()


@pytest.fixture
def service(seed_mapper, seed_build):
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    logs: list[str] = []
    svc = MappingService(
        seed_mapper, str(seed_build.path), name="t", listen=[endpoint], log=logs.append
    )
    svc.start()
    client = open_session(zenoh_config(connect=[endpoint]))
    received: list[JointMessage] = []
    statuses: list[dict] = []
    client.declare_subscriber(
        svc.keys.slave, lambda s: received.append(decode(bytes(s.payload.to_bytes()), "binary"))
    )
    client.declare_subscriber(
        svc.keys.status, lambda s: statuses.append(json.loads(bytes(s.payload.to_bytes())))
    )
    time.sleep(0.5)
    yield svc, client, received, statuses, logs
    client.close()
    svc.stop()


def _put(client, key, payload, form):
    client.put(key, payload, encoding=zenoh.Encoding(ZENOH_ENCODING.get(form, form)))


@contextlib.contextmanager
def _service_of(mapper, seed_build, **options):
    """A service of ``mapper`` on a free port and a client whose list receives the seq of
    every slave frame; both closed on the way out. Yields (service, client, seqs)."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    svc = MappingService(mapper, str(seed_build.path), listen=[endpoint], **options)
    svc.start()
    client = open_session(zenoh_config(connect=[endpoint]))
    try:
        seqs: list[int] = []
        client.declare_subscriber(
            svc.keys.slave,
            lambda s: seqs.append(decode(bytes(s.payload.to_bytes()), "binary").seq),
        )
        time.sleep(0.5)
        yield svc, client, seqs
    finally:
        client.close()
        svc.stop()


def test_bad_input_is_rejected_by_kind_and_service_keeps_mapping(service, reference_motion):
    svc, client, received, _, logs = service
    key = svc.keys.master
    names = svc.mapper.master_joint_names
    good = reference_motion[0]
    _put(client, key, encode(JointMessage(5, 1, good), "binary"), "binary")
    assert _wait(lambda: len(received) == 1)
    bad = [
        ("wrong-length", encode(JointMessage(6, 2, good[:7]), "binary"), "binary"),
        (
            "wrong-names",
            encode(JointMessage(7, 3, good, tuple("x" + n for n in names)), "json"),
            "json",
        ),
        ("non-finite", encode(JointMessage(8, 4, np.r_[good[:-1], np.nan]), "binary"), "binary"),
        ("undecodable", b"\x00\x01garbage", "binary"),
        ("undecodable", b"{not json", "json"),
        ("unknown-encoding", b"1,2,3", "text/csv"),
        ("out-of-order", encode(JointMessage(3, 5, good), "binary"), "binary"),
    ]
    for _, payload, form in bad:
        _put(client, key, payload, form)
    expected = {}
    for kind, _, _ in bad:
        expected[kind] = expected.get(kind, 0) + 1
    assert _wait(lambda: all(svc.counters.rejected[k] == v for k, v in expected.items()))
    time.sleep(0.3)
    assert len(received) == 1  # nothing published for a rejected message
    # still mapping good frames (JSON with names in another order is fine too)
    order = list(reversed(names))
    named = JointMessage(9, 6, good[[names.index(n) for n in order]], tuple(order))
    _put(client, key, encode(named, "json"), "json")
    assert _wait(lambda: len(received) == 2)
    assert received[-1].seq == 9 and received[-1].stamp_ns == 6  # input's seq and stamp
    np.testing.assert_allclose(received[-1].position, received[0].position, atol=1e-9)
    slave = svc.mapper.slave
    assert (received[-1].position >= slave.lower_rad).all()
    assert 1 <= sum("rejected" in line for line in logs) <= len(expected)  # rate-limited logs


class GatedMapper:
    """The seed mapper behind a gate: ``map`` waits until the test opens it, so that the test
    decides how long the worker stays busy and which frames wait meanwhile."""

    def __init__(self, mapper) -> None:
        self._mapper = mapper
        self.gate = threading.Event()
        self.entered = threading.Event()

    def __getattr__(self, name: str):
        return getattr(self._mapper, name)

    def map(self, q_master):
        self.entered.set()
        assert self.gate.wait(timeout=20)
        return self._mapper.map(q_master)


@pytest.mark.parametrize(
    ("max_lag_s", "spacing_s", "n_frames", "mapped_seqs", "dropped"),
    [
        (0.5, 0.02, 5, [0, 1, 2, 3, 4], 0),  # bunched frames within the allowance: all mapped
        (0.15, 0.3, 5, [0, 4], 3),  # each waited longer than the allowance: latest wins
        (0.0, 0.02, 5, [0, 4], 3),  # no allowance: strictly the newest
        (0.5, 0.0, 70, [0, *range(6, 70)], 5),  # 69 waiting: the oldest beyond 64 dropped
    ],
)
def test_waiting_frames_are_dropped_only_past_the_lag_allowance(
    seed_mapper, seed_build, reference_motion, max_lag_s, spacing_s, n_frames, mapped_seqs, dropped
):
    """While the worker is held on frame 0, the other frames arrive ``spacing_s`` apart. A
    waiting frame is dropped as stale only once a newer one waits and it has waited
    ``max_lag_s`` (or more than MAX_WAITING wait); what is mapped is in order and ends with
    the newest. The frames wait in Zenoh's channel, untouched by the held worker: how long
    each waited comes from the stamp Zenoh gave it on arrival."""
    assert MAX_WAITING == 64
    gated = GatedMapper(seed_mapper)
    with _service_of(gated, seed_build, max_lag_s=max_lag_s) as (svc, client, received):
        try:
            arrived: list[int] = []  # a second subscriber in the service's session sees what
            svc._session.declare_subscriber(svc.keys.master, lambda s: arrived.append(1))  # arrives
            time.sleep(0.2)
            for seq in range(n_frames):
                message = JointMessage(seq, seq, reference_motion[seq])
                _put(client, svc.keys.master, encode(message, "binary"), "binary")
                if seq == 0:
                    assert gated.entered.wait(timeout=5)  # the worker now holds frame 0
                time.sleep(spacing_s)
            assert _wait(lambda: len(arrived) == n_frames)
            time.sleep(0.2)  # and in the worker's own channel, before the gate opens
            assert svc.counters.received == 1  # the others wait in Zenoh, untaken
            gated.gate.set()
            assert _wait(lambda: len(received) == len(mapped_seqs))
            time.sleep(0.2)
            assert received == mapped_seqs
            assert svc.counters.dropped_stale == dropped
            assert svc.counters.dropped_off_cpu == dropped  # the worker slept behind the gate
        finally:
            gated.gate.set()  # never leave the worker held


class SpinningMapper:
    """The seed mapper, but the first frame keeps the worker computing (on its CPU) for
    ``spin_s``: frames that go stale meanwhile are the mapping load's, not the OS's."""

    def __init__(self, mapper, spin_s: float) -> None:
        self._mapper = mapper
        self._spin_s = spin_s
        self.entered = threading.Event()

    def __getattr__(self, name: str):
        return getattr(self._mapper, name)

    def map(self, q_master):
        if not self.entered.is_set():
            self.entered.set()
            until = time.thread_time() + self._spin_s
            while time.thread_time() < until:
                pass
        return self._mapper.map(q_master)


def test_frames_dropped_while_the_worker_computes_are_not_put_on_the_os(
    seed_mapper, seed_build, reference_motion
):
    """dropped_off_cpu counts only the drops during which the worker was not running: frames
    that went stale while it computed count in dropped_stale alone."""
    spinning = SpinningMapper(seed_mapper, spin_s=0.6)
    with _service_of(spinning, seed_build, max_lag_s=0.1) as (svc, client, received):
        _send_seqs(client, svc.keys.master, [0], reference_motion[0])
        assert spinning.entered.wait(timeout=5)
        _send_seqs(client, svc.keys.master, range(1, 4), reference_motion[0], period_s=0.15)
        assert _wait(lambda: received[-1:] == [3], timeout=10)
        assert svc.counters.dropped_stale == 2  # 1 and 2 waited past 0.1 s behind 3
        assert svc.counters.dropped_off_cpu == 0


def test_the_added_latency_counts_the_wait_in_zenoh(seed_mapper, seed_build, reference_motion):
    """The whole-run latency in info counts from the frame's arrival in Zenoh, not from when
    the worker took it: a frame that arrived while the worker was held on another shows at
    least the hold, measured here by the test's own clock."""
    gated = GatedMapper(seed_mapper)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    svc = MappingService(gated, str(seed_build.path), listen=[endpoint], max_lag_s=1.0)
    svc.start()
    client = open_session(zenoh_config(connect=[endpoint]))
    try:
        arrived: list[float] = []
        svc._session.declare_subscriber(svc.keys.master, lambda s: arrived.append(time.monotonic()))
        time.sleep(0.5)
        _put(
            client,
            svc.keys.master,
            encode(JointMessage(0, 0, reference_motion[0]), "binary"),
            "binary",
        )
        assert gated.entered.wait(timeout=5)
        _put(
            client,
            svc.keys.master,
            encode(JointMessage(1, 1, reference_motion[1]), "binary"),
            "binary",
        )
        assert _wait(lambda: len(arrived) == 2)
        time.sleep(0.3)
        released = time.monotonic()
        gated.gate.set()
        assert _wait(lambda: svc.counters.mapped == 2)
        run = svc.run_latency()
        assert run["frames"] == 2
        assert run["max_ms"] >= (released - arrived[1]) * 1e3  # frame 1's wait, at least
        assert run["p99_ms"] <= run["max_ms"] + 0.01  # the histogram's bin is 0.01 ms
    finally:
        gated.gate.set()
        client.close()
        svc.stop()


def test_frames_stamped_by_their_sender_are_mapped(service, reference_motion):
    """A sender whose own session stamps its samples (Zenoh keeps the first stamp): that
    clock says nothing of the wait here, so the service counts from taking the frame, and
    maps every frame as usual."""
    svc, _client, received, _, _ = service
    endpoint = json.loads(svc._conf.get_json("listen/endpoints"))[0]
    conf = zenoh_config(connect=[endpoint])
    conf.insert_json5("timestamping/enabled", "true")
    stamping = open_session(conf)
    stamps: list[str] = []
    svc._session.declare_subscriber(
        svc.keys.master, lambda s: stamps.append(str(s.timestamp.get_id()))
    )
    try:
        time.sleep(0.5)
        _send_seqs(stamping, svc.keys.master, range(3), reference_motion[0], period_s=0.02)
        assert _wait(lambda: len(received) == 3)
        assert stamps == [str(stamping.info.zid())] * 3  # the sender's stamps, not ours
        assert svc.counters.internal_errors == 0
        assert svc.run_latency()["frames"] == 3
    finally:
        stamping.close()


def test_an_input_channel_closed_behind_the_services_back_is_said(seed_mapper, seed_build):
    """If Zenoh closes the input channel while the service runs (not through stop()), the
    worker says so in one line and counts it as an internal error instead of dying silently."""
    logs: list[str] = []
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    svc = MappingService(seed_mapper, str(seed_build.path), listen=[endpoint], log=logs.append)
    svc.start()
    try:
        svc._subscriber.undeclare()
        assert _wait(lambda: svc.counters.internal_errors == 1)
        assert logs == ["hhm serve: the input channel closed; the service stops"]
        assert _wait(lambda: not svc.working())  # `hhm serve` exits 1 on this
    finally:
        svc._subscriber = None  # already undeclared
        svc.stop()


def test_busy_wait_default_and_range(seed_mapper, seed_build):
    """2 ms by default, none under real-time scheduling unless asked; out of range: one
    line, exit 2."""
    assert MappingService(seed_mapper, str(seed_build.path)).busy_wait_s == 2e-3
    rt = MappingService(seed_mapper, str(seed_build.path), realtime_priority=5)
    assert rt.busy_wait_s == 0.0
    asked = MappingService(seed_mapper, "x", realtime_priority=5, busy_wait_s=1e-3)
    assert asked.busy_wait_s == 1e-3
    with pytest.raises(TransportError, match=r"busy wait 200 ms is out of range \(valid: 0-100\)"):
        MappingService(seed_mapper, str(seed_build.path), busy_wait_s=0.2)
    proc = _serve(seed_build, f"tcp/127.0.0.1:{free_port()}", "--busy-wait-ms", "-1")
    assert proc.wait(timeout=60) == 2
    err = proc.stderr.read()
    assert "busy wait -1 ms is out of range (valid: 0-100)" in err and err.count("\n") == 1


def test_bad_lag_allowance_is_refused(seed_mapper, seed_build):
    with pytest.raises(TransportError, match=r"max lag -1 ms is out of range \(valid: 0-1000\)"):
        MappingService(seed_mapper, str(seed_build.path), max_lag_s=-1e-3)


def _may_use_realtime() -> bool:
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0


def test_realtime_priority_reaches_every_thread(seed_build):
    """`--realtime-priority 3`: every thread of the service, the Zenoh runtime's included,
    runs under SCHED_FIFO at 3, and info says so; where the process may not use real-time
    scheduling, the service exits 2 with one line saying what it needs."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    serve = _serve(seed_build, endpoint, "--realtime-priority", "3")
    try:
        if not _may_use_realtime():
            assert serve.wait(timeout=60) == 2
            err = serve.stderr.read()
            assert "may not use real-time priority 3" in err and err.count("\n") == 1
            return
        _wait_ready(serve)
        session = open_session(zenoh_config(connect=[endpoint]))
        info = json.loads(bytes(next(iter(session.get("hhm/hand/info"))).ok.payload.to_bytes()))
        session.close()
        assert info["process"]["realtime_priority"] == 3
        assert info["busy_wait_ms"] == 0.0  # no polling under SCHED_FIFO by default
        assert info["process"]["gc_frozen_objects"] > 10_000  # the heap was frozen once loaded
        tasks = [int(t) for t in os.listdir(f"/proc/{serve.pid}/task")]
        assert len(tasks) >= 5  # main, worker, status and the Zenoh runtime
        for tid in tasks:
            assert os.sched_getscheduler(tid) == os.SCHED_FIFO
            assert os.sched_getparam(tid).sched_priority == 3
        serve.send_signal(signal.SIGTERM)
        assert serve.wait(timeout=10) == 0
    finally:
        if serve.poll() is None:
            serve.kill()


def test_realtime_priority_out_of_range_exits_2(seed_build):
    proc = _serve(seed_build, f"tcp/127.0.0.1:{free_port()}", "--realtime-priority", "0")
    assert proc.wait(timeout=60) == 2
    err = proc.stderr.read()
    assert "real-time priority 0 is out of range (valid: 1-99)" in err and err.count("\n") == 1


def test_sequence_gaps_are_counted(service, reference_motion):
    svc, client, received, _, _ = service
    for seq in (0, 1, 5):
        _put(
            client,
            svc.keys.master,
            encode(JointMessage(seq, seq, reference_motion[0]), "binary"),
            "binary",
        )
        time.sleep(0.05)
    assert _wait(lambda: len(received) == 3)
    assert svc.counters.sequence_gaps == 1


def test_info_reply(service):
    svc, client, _, _, _ = service
    reply = next(iter(client.get(svc.keys.info))).ok
    assert str(reply.encoding).startswith("application/json")
    info = json.loads(bytes(reply.payload.to_bytes()))
    assert info["slave_joint_names"][:2] == ["thumb_1", "thumb_2"]
    assert len(info["master_joint_names"]) == 20
    assert info["pairs"] == ["index", "middle", "ring", "little"]
    assert info["artifact_input_sha256"] == svc.mapper.artifact.input_sha256
    assert set(info["input_encodings"]) == {"binary", "json", "jointstate"}
    assert "rejected" in info["counters"]


def test_liveliness_token(service):
    svc, client, _, _, _ = service
    replies = list(client.liveliness().get(svc.keys.alive))
    assert [str(r.ok.key_expr) for r in replies] == [svc.keys.alive]


def test_status_once_a_second_and_stale_after_input_stops(service, reference_motion):
    svc, client, _received, statuses, _ = service
    for seq in range(20):
        _put(
            client,
            svc.keys.master,
            encode(JointMessage(seq, seq, reference_motion[seq]), "binary"),
            "binary",
        )
        time.sleep(0.01)
    assert _wait(lambda: any(s["state"] == "OK" for s in statuses), timeout=3)
    ok = next(s for s in statuses if s["state"] == "OK")
    for field in (
        "input_rate_hz",
        "output_rate_hz",
        "frames_mapped",
        "dropped_stale",
        "rejected",
        "sequence_gaps",
        "latency_ms_p50",
        "latency_ms_p99",
        "last_input_age_s",
    ):
        assert field in ok
    assert ok["frames_mapped"] >= 1 and ok["latency_ms_p50"] > 0
    assert _wait(lambda: statuses[-1]["state"] == "STALE", timeout=4)


def test_jointstate_cdr_round_trip_with_rosbags(seed_mapper):
    """Our JointState bytes decode with rosbags' own type store, and rosbags' bytes decode
    with ours (ROS 2 sensor_msgs/msg/JointState in CDR)."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    names = seed_mapper.slave_joint_names
    msg = JointMessage(42, 1_700_000_000_123_456_789, np.linspace(0, 1, 20), names)
    raw = encode(msg, "jointstate")
    ros = store.deserialize_cdr(raw, "sensor_msgs/msg/JointState")
    assert list(ros.name) == list(names)
    np.testing.assert_array_equal(ros.position, msg.position)
    assert (ros.header.stamp.sec, ros.header.stamp.nanosec) == (1_700_000_000, 123_456_789)
    back = decode(bytes(store.serialize_cdr(ros, "sensor_msgs/msg/JointState")), "jointstate")
    assert (back.seq, back.stamp_ns, back.names) == (42, msg.stamp_ns, names)
    np.testing.assert_array_equal(back.position, msg.position)


def test_binary_and_json_round_trip():
    msg = JointMessage(7, -3, np.array([0.5, -1.25, 3.0]), None)
    raw = encode(msg, "binary")
    assert len(raw) == 32 + 3 * 8 and raw[:4] == b"HHMJ"
    back = decode(raw, "binary")
    assert (back.seq, back.stamp_ns) == (7, -3)
    np.testing.assert_array_equal(back.position, msg.position)
    back = decode(encode(JointMessage(1, 2, msg.position, ("a", "b", "c")), "json"), "json")
    assert back.names == ("a", "b", "c")


def test_startup_errors_exit_2(seed_build, tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_text("not hdf5")
    proc = _hhm("serve", "--artifact", str(bad), "--listen", f"tcp/127.0.0.1:{free_port()}")
    assert proc.wait(timeout=60) == 2 and "not a readable HDF5" in proc.stderr.read()
    missing = tmp_path / "absent.json5"
    proc = _serve(seed_build, f"tcp/127.0.0.1:{free_port()}", "--config", str(missing))
    assert proc.wait(timeout=60) == 2
    assert f"{missing}: bad Zenoh configuration" in proc.stderr.read()
    proc = _serve(seed_build, "bogus/x")
    assert proc.wait(timeout=60) == 2 and "cannot open the Zenoh session" in proc.stderr.read()
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = _serve(seed_build, f"tcp/127.0.0.1:{port}")
        assert proc.wait(timeout=60) == 2
        err = proc.stderr.read()
        assert "Address already in use" in err and err.count("\n") == 1


def test_keys_are_named_after_the_service():
    keys = ServiceKeys.for_name("left")
    assert keys.master == "hhm/left/master/joints" and keys.status == "hhm/left/status"


def test_tools_fail_cleanly_without_a_service(tmp_path):
    """`hhm echo`/`hhm send` with no service on the endpoint: one line, exit 2."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    proc = _hhm("echo", "--count", "1", "--connect", endpoint)
    assert proc.wait(timeout=60) == 2
    err = proc.stderr.read()
    assert "no hhm service answered on hhm/hand/info" in err and err.count("\n") == 1
    proc = _hhm("send", str(REFERENCE_MOTION), "--encoding", "xml", "--connect", endpoint)
    assert proc.wait(timeout=60) == 2
    assert "unknown encoding 'xml' (valid: binary, json, jointstate)" in proc.stderr.read()


def test_jointstate_in_and_out_through_the_tools(seed_build, seed_batch, tmp_path):
    """JointState CDR both ways through send -> serve -> echo: every frame, equal to the map
    (the codecs are warmed before the first frame, so rosbags' set-up drops nothing)."""
    motion = tmp_path / "m.csv"
    motion.write_text("\n".join(REFERENCE_MOTION.read_text().splitlines()[:31]) + "\n")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    serve = _serve(seed_build, endpoint, "--encoding", "jointstate")
    try:
        _wait_ready(serve)
        echo = _hhm("echo", "--count", "30", "--connect", endpoint)
        time.sleep(1.5)
        send = _hhm(
            "send", str(motion), "--rate", "50", "--encoding", "jointstate", "--connect", endpoint
        )
        assert send.wait(timeout=60) == 0, send.stderr.read()
        out, _ = echo.communicate(timeout=30)
        got = np.loadtxt(out.splitlines()[1:], delimiter=",", ndmin=2)
        np.testing.assert_allclose(got, seed_batch.q_slave[:30], atol=1e-9)
    finally:
        serve.terminate()
        serve.wait(timeout=10)


def test_realtime_refusal_and_vanished_threads(monkeypatch):
    """A refused SCHED_FIFO is one RealtimeError saying what it needs; a thread that ends
    between the listing and the call is skipped, not an error."""
    from hhm_cli.errors import RealtimeError
    from hhm_cli.io import realtime

    def refuse(tid, policy, param):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(realtime.os, "sched_setscheduler", refuse)
    with pytest.raises(RealtimeError, match=r"may not use real-time priority 5: not permitted"):
        realtime.set_realtime_priority(5)
    calls: list[int] = []

    def vanished(tid, policy, param):
        calls.append(tid)
        if len(calls) == 1:
            raise ProcessLookupError(3, "No such process")

    monkeypatch.setattr(realtime.os, "sched_setscheduler", vanished)
    threads = len(os.listdir("/proc/self/task"))
    assert realtime.set_realtime_priority(5) == threads - 1 and len(calls) == threads


def test_realtime_failure_after_the_session_opened_closes_it(seed_mapper, seed_build, monkeypatch):
    """If the second SCHED_FIFO pass fails (after the session opened), start() closes the
    session and raises rather than leaving a half-started service."""
    from hhm_cli.errors import RealtimeError
    from hhm_cli.io import service

    calls: list[int] = []

    def second_fails(priority):
        calls.append(priority)
        if len(calls) == 2:
            raise RealtimeError("refused the second time")
        return 1

    monkeypatch.setattr(service, "set_realtime_priority", second_fails)
    svc = MappingService(
        seed_mapper,
        str(seed_build.path),
        listen=[f"tcp/127.0.0.1:{free_port()}"],
        realtime_priority=5,
    )
    with pytest.raises(RealtimeError, match="refused the second time"):
        svc.start()
    assert calls == [5, 5] and svc._session.is_closed()


# ------------------------------------------------------------------------------ never mute


def _send_seqs(client, key, seqs, q, period_s=0.002):
    for seq in seqs:
        _put(client, key, encode(JointMessage(seq, time.time_ns(), q), "binary"), "binary")
        time.sleep(period_s)


def test_a_restarted_sender_is_a_new_stream(service, reference_motion):
    """A second `hhm send` numbers from 0 again: no frame of it is refused as out of order.
    (A frame may still be dropped as stale on a loaded machine; the newest never is.)"""
    svc, client, received, _, logs = service
    _send_seqs(client, svc.keys.master, range(100), reference_motion[0])
    assert _wait(lambda: received and received[-1].seq == 99)
    _send_seqs(client, svc.keys.master, range(100), reference_motion[1])
    # every frame handled, and every published one delivered here (the counters move before
    # the last outputs reach this subscriber: a fresh clone's run read seqs[-1] == 97)
    assert _wait(
        lambda: (
            svc.counters.mapped + svc.counters.dropped_stale == 200
            and len(received) == svc.counters.mapped
        )
    )
    seqs = [m.seq for m in received]
    restart = next(i for i in range(1, len(seqs)) if seqs[i] < seqs[i - 1])
    assert seqs[:restart] == sorted(seqs[:restart]) and seqs[restart:] == sorted(seqs[restart:])
    assert seqs[-1] == 99 and len(seqs) == svc.counters.mapped
    assert svc.counters.stream_restarts == 1 and svc.counters.rejected["out-of-order"] == 0
    assert any("new input stream (seq " in line for line in logs)


def test_a_sender_restarted_after_a_few_frames_is_a_new_stream(service, reference_motion):
    """Restarted within the reorder window: seq 0 itself starts the new stream."""
    svc, client, received, _, _ = service
    _send_seqs(client, svc.keys.master, [0, 1, 2, 0, 1, 2], reference_motion[0], 0.02)
    assert _wait(lambda: len(received) == 6)
    assert [m.seq for m in received] == [0, 1, 2, 0, 1, 2] and svc.counters.stream_restarts == 1


def test_the_largest_seq_cannot_mute_the_service(service, reference_motion):
    svc, client, received, _, _ = service
    _send_seqs(client, svc.keys.master, [2**64 - 1], reference_motion[0])
    assert _wait(lambda: len(received) == 1)
    _send_seqs(client, svc.keys.master, range(5), reference_motion[0])
    assert _wait(lambda: len(received) == 6)
    assert svc.counters.stream_restarts == 1


def test_a_late_frame_within_the_window_is_still_rejected(service, reference_motion):
    """Seq 9 after 12 is refused as out of order and never published; the others are mapped
    in order. (On a loaded machine one of 10-12 may be dropped as stale, counted as such:
    frames 2 ms apart are within the lag allowance; the newest, 13, never is.)"""
    svc, client, received, _, _ = service
    _send_seqs(client, svc.keys.master, [10, 11, 12, 9, 13], reference_motion[0])
    assert _wait(lambda: any(m.seq == 13 for m in received))
    time.sleep(0.2)
    seqs = [m.seq for m in received]
    assert seqs == sorted(seqs) and set(seqs) <= {10, 11, 12, 13} and seqs[-1] == 13
    assert len(seqs) + svc.counters.dropped_stale == 4
    assert svc.counters.rejected["out-of-order"] == 1 and svc.counters.stream_restarts == 0


def test_a_seq_behind_after_stale_starts_a_new_stream(seed_mapper, seed_build, reference_motion):
    """After more than 1 s without input, even a seq one behind starts a new stream."""
    from hhm_cli.io.service import STALE_AFTER_S

    svc = MappingService(seed_mapper, str(seed_build.path), listen=[])
    svc._last_input_t = None
    now = 100.0
    frame = JointMessage(50, 1, reference_motion[0])
    assert svc._in_order(frame, now)
    svc._last_input_t = now
    late = JointMessage(49, 2, reference_motion[0])
    assert not svc._in_order(late, now + 0.5)  # live: a late frame
    assert svc._in_order(late, now + STALE_AFTER_S + 0.1)  # stale: a new stream
    assert svc.counters.stream_restarts == 1


def test_json_seq_outside_u64_is_rejected_at_decode(service, reference_motion):
    svc, client, received, _, _ = service
    names = svc.mapper.master_joint_names
    for seq in (2**70, -1, 1.5):
        doc = {"seq": seq, "stamp_ns": 1, "names": list(names), "position": [0.0] * 20}
        _put(client, svc.keys.master, json.dumps(doc).encode(), "json")
    assert _wait(lambda: svc.counters.rejected["undecodable"] == 3)
    _send_seqs(client, svc.keys.master, [0], reference_motion[0])
    assert _wait(lambda: len(received) == 1)
    assert svc.counters.mapping_failed == 0


class FailingMapper:
    """The seed mapper, raising on frames whose first joint is exactly 1.0."""

    def __init__(self, mapper) -> None:
        self._mapper = mapper

    def __getattr__(self, name: str):
        return getattr(self._mapper, name)

    def map(self, q_master):
        if q_master[0] == 1.0:
            raise FloatingPointError("injected")
        return self._mapper.map(q_master)


def test_mapping_failures_are_counted_as_such_and_error_clears(
    seed_mapper, seed_build, reference_motion
):
    logs: list[str] = []
    failing = FailingMapper(seed_mapper)
    with _service_of(failing, seed_build, log=logs.append) as (svc, client, received):
        bad = reference_motion[0].copy()
        bad[0] = 1.0
        _send_seqs(client, svc.keys.master, [0], bad)
        assert _wait(lambda: svc.counters.mapping_failed == 1)
        assert svc.status()["state"] == "ERROR"
        assert svc.counters.rejected["undecodable"] == 0
        assert any("mapping failed (1 so far) for the frame seq 0" in x for x in logs), logs
        assert any("FloatingPointError: injected" in x for x in logs)
        _send_seqs(client, svc.keys.master, [1], reference_motion[0])
        assert _wait(lambda: received == [1])
        assert svc.status()["state"] == "OK"


def test_the_status_thread_survives_a_failed_publish(service):
    svc, _client, _received, statuses, logs = service
    real = svc._status_pub

    class Flaky:
        calls = 0

        def put(self, payload):
            Flaky.calls += 1
            if Flaky.calls == 1:
                raise RuntimeError("publisher hiccup")
            real.put(payload)

    before = len(statuses)
    svc._status_pub = Flaky()
    assert _wait(lambda: len(statuses) >= before + 2, timeout=6.0)
    assert svc.counters.internal_errors == 1
    assert any("status not published" in line for line in logs)


def test_after_10000_random_payloads_and_a_restart_a_good_frame_is_mapped(
    service, reference_motion
):
    """Hostile traffic: random bytes in every encoding and binary frames with random seqs,
    then a sender that restarts from 0. The service keeps up and maps the good frame.

    The publishers block rather than drop (Zenoh's default for a put is to drop when its
    send buffer is full): a burst of 10,000 puts from a test on a loaded machine lost some in
    the sender, and the service, which counts what arrives, then never reached 10,000. What
    is tested is the service, so every payload has to reach it."""
    svc, client, received, _, _ = service
    rng = np.random.default_rng(20261215)
    forms = ["binary", "json", "jointstate", "text/plain"]
    pub = {
        f: client.declare_publisher(
            svc.keys.master,
            encoding=zenoh.Encoding(ZENOH_ENCODING.get(f, f)),
            congestion_control=zenoh.CongestionControl.BLOCK,
        )
        for f in forms
    }
    for i in range(10_000):
        kind = i % 5
        if kind == 4:  # a well-formed binary frame with a random (possibly huge) seq
            seq = int(rng.integers(0, 2**63)) * int(rng.integers(1, 3))
            payload = encode(JointMessage(seq, i, rng.normal(size=20)), "binary")
            pub["binary"].put(payload)
        else:
            pub[forms[kind]].put(rng.bytes(int(rng.integers(0, 400))))
    assert _wait(lambda: svc.counters.received >= 10_000, timeout=60)
    mapped_before = len(received)
    _send_seqs(client, svc.keys.master, [0, 1], reference_motion[300])
    assert _wait(lambda: len(received) >= mapped_before + 2, timeout=10)
    assert [m.seq for m in received[-2:]] == [0, 1]
    assert svc.counters.internal_errors == 0


def test_default_lag_allowance_is_two_input_periods_or_2_ms(seed_mapper, seed_build):
    """The default allowance is the longer of 2 ms and two input periods (the same two frames
    at 100 Hz as at 1 kHz); an explicit --max-lag-ms is taken as given. Checked on the waiting
    line itself with arrival times set by hand."""
    from hhm_cli.io.codecs import JointMessage as Msg

    def drops(svc, period_s, waited_s):
        svc._period_s = period_s
        svc._waiting.clear()
        svc.counters.dropped_stale = 0
        frame = Msg(0, 0, np.zeros(len(seed_mapper.master_joint_names)))
        now = 100.0
        svc._waiting.extend([(frame, now - waited_s, 0), (frame, now, 0)])
        svc._drop_stale(now)
        return svc.counters.dropped_stale

    default = MappingService(seed_mapper, str(seed_build.path))
    assert drops(default, 0.010, 0.015) == 0  # 100 Hz: 15 ms < 2 periods (20 ms)
    assert drops(default, 0.010, 0.021) == 1
    assert drops(default, 0.001, 0.0019) == 0  # 1 kHz: 2 ms, as before
    assert drops(default, 0.001, 0.0021) == 1
    fixed = MappingService(seed_mapper, str(seed_build.path), max_lag_s=2e-3)
    assert drops(fixed, 0.010, 0.0021) == 1  # given explicitly: 2 ms whatever the rate
    strict = MappingService(seed_mapper, str(seed_build.path), max_lag_s=0.0)
    assert drops(strict, 0.010, 0.0) == 1


def test_echo_of_frames_this_install_cannot_decode_says_so_and_ends(monkeypatch):
    """`hhm echo` against a service that sends jointstate frames, on an install without
    rosbags, used to print nothing, forever: the frames were dropped as undecodable. It now
    ends at the first such frame with one line saying what is missing."""
    import threading
    import types

    from hhm_cli.io import clients, codecs, session

    def no_rosbags():
        raise TransportError("the jointstate encoding needs rosbags: pip install 'hhm[ros]'")

    monkeypatch.setattr(codecs, "_ros_types", no_rosbags)

    class Session:  # delivers one jointstate sample to the subscriber, as Zenoh would
        def declare_subscriber(self, key, callback):
            sample = types.SimpleNamespace(
                encoding="application/cdr", payload=types.SimpleNamespace(to_bytes=lambda: b"")
            )
            threading.Timer(0.05, callback, (sample,)).start()
            return types.SimpleNamespace(undeclare=lambda: None)

    keys = session.ServiceKeys.for_name("hand")
    stop = threading.Event()
    threading.Timer(5.0, stop.set).start()  # the old echo waited for good frames forever
    with pytest.raises(TransportError, match=r"sends jointstate frames.*pip install"):
        clients.echo_rows(Session(), keys, ("a", "b"), lambda m: None, None, stop)

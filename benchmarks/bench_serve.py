"""A 1 kHz master stream through a running ``hhm serve``: latency, drops, memory growth.

Run: ``python benchmarks/bench_serve.py [--seconds 60] [--rate 1000] [--realtime-priority N]
[--max-lag-ms MS] [--ros2-output] [--mtls]``.
The service runs as a subprocess on a free loopback port; this process publishes the 801-frame
motion in a loop (stamps = send time) and subscribes to the slave stream. Latency is receive
time minus the source stamp. Targets (issue 6): p50 < 1 ms, p99 < 3 ms, zero drops, RSS
growth < 20 MB.

With ``--ros2-output`` the service also publishes every frame on a ROS 2 topic as an rmw_zenoh
node does (``hhm serve --ros2-output /bench_cmd``), and this process subscribes that topic too:
the latency the service adds then includes the second publication.

With ``--mtls`` the service listens on a ``tls/`` endpoint with mutual TLS and access control
(certificates from ``hhm tls init`` in a temporary folder, ``--allow-publisher operator``) and
this process connects with the operator's certificate.

With ``--realtime-priority N`` the service runs ``hhm serve --realtime-priority N`` and this
process (the stand-in for a glove's driver) runs under ``SCHED_FIFO`` at N - 1.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np
from _common import machine

from hhm_cli.evaluation.motion import tips_to_tips
from hhm_cli.io.batch import load_mapper
from hhm_cli.io.codecs import ZENOH_ENCODING, JointMessage, decode, encode
from hhm_cli.io.realtime import set_realtime_priority
from hhm_cli.io.session import open_session, zenoh_config


def rss_mb(pid: int, field: str = "VmRSS") -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field):
            return int(line.split()[1]) / 1024
    return float("nan")


def cpu_s(pid: int) -> float:
    """User plus system CPU time of process ``pid`` so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> None:
    import zenoh

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--realtime-priority", type=int, default=None)
    parser.add_argument("--max-lag-ms", type=float, default=None, help="default: the service's")
    parser.add_argument(
        "--busy-wait-ms", type=float, default=None, help="default: the service's (2 ms)"
    )
    parser.add_argument(
        "--input",
        choices=("joints", "keypoints"),
        default="joints",
        help="keypoints: send MediaPipe keypoints of the motion (the master's FK, within its "
        "limits) to `hhm serve --input keypoints` instead of joints",
    )
    parser.add_argument(
        "--smooth",
        type=float,
        default=0.0,
        metavar="MM",
        help="with --input keypoints: add Gaussian noise of MM per coordinate to the keypoints "
        "and serve with `--smooth MM`",
    )
    parser.add_argument(
        "--ros2-output",
        action="store_true",
        help="serve with --ros2-output /bench_cmd and receive that topic too",
    )
    parser.add_argument(
        "--mtls",
        action="store_true",
        help="serve over mutual TLS with access control (--allow-publisher operator)",
    )
    args = parser.parse_args()
    mapper = load_mapper()  # build or reuse the default artifact before timing anything
    serve_options = []
    if args.input == "keypoints":
        serve_options += ["--input", "keypoints"]
        if args.smooth > 0:
            serve_options += ["--smooth", str(args.smooth)]
    if args.realtime_priority is not None:
        serve_options += ["--realtime-priority", str(args.realtime_priority)]
        set_realtime_priority(max(1, args.realtime_priority - 1))
    if args.max_lag_ms is not None:
        serve_options += ["--max-lag-ms", str(args.max_lag_ms)]
    if args.busy_wait_ms is not None:
        serve_options += ["--busy-wait-ms", str(args.busy_wait_ms)]
    if args.ros2_output:
        serve_options += ["--ros2-output", "/bench_cmd"]
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    endpoint = f"tcp/127.0.0.1:{port}"
    client_tls = None
    if args.mtls:
        import tempfile

        from hhm_cli.io.certificates import init_lab
        from hhm_cli.io.security import TlsOptions

        lab = init_lab(Path(tempfile.mkdtemp()) / "lab")
        endpoint = f"tls/127.0.0.1:{port}"
        serve_options += [
            "--tls-certificate",
            str(lab.service_certificate),
            "--tls-key",
            str(lab.service_key),
            "--tls-client-ca",
            str(lab.ca_certificate),
            "--allow-publisher",
            lab.operator,
        ]
        client_tls = TlsOptions(lab.operator_certificate, lab.operator_key, lab.ca_certificate)
    serve = subprocess.Popen(
        [sys.executable, "-m", "hhm_cli", "serve", "--listen", endpoint, *serve_options],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        assert "ready" in serve.stdout.readline()
        session = open_session(zenoh_config(connect=[endpoint], tls=client_tls))
        latencies: list[float] = []
        seen: list[int] = []
        lock = threading.Lock()

        def on_sample(sample) -> None:
            now = time.time_ns()
            msg = decode(bytes(sample.payload.to_bytes()), "binary")
            with lock:
                latencies.append((now - msg.stamp_ns) / 1e6)
                seen.append(msg.seq)

        session.declare_subscriber("hhm/hand/slave/joints", on_sample)
        ros_latencies: list[float] = []
        if args.ros2_output:
            import struct

            from hhm_cli.io.ros2 import JOINT_STATE, Ros2Topic

            def on_ros2(sample) -> None:
                now = time.time_ns()
                # header.stamp right after CDR's 4-byte encapsulation: int32 s, uint32 ns
                # (read here by hand: a full decode per frame would load this 2-core machine)
                sec, nanosec = struct.unpack_from("<iI", bytes(sample.payload.to_bytes()), 4)
                stamp = sec * 10**9 + nanosec
                with lock:
                    ros_latencies.append((now - stamp) / 1e6)

            session.declare_subscriber(Ros2Topic.of("/bench_cmd", JOINT_STATE, 0).key, on_ros2)
        windows: list[tuple[float, float]] = []  # the service's own p50, p99 per status

        def on_status(sample) -> None:
            doc = json.loads(bytes(sample.payload.to_bytes()))
            if doc.get("latency_ms_p99") is not None and doc.get("input_rate_hz", 0) > 0:
                with lock:
                    windows.append((doc["latency_ms_p50"], doc["latency_ms_p99"]))

        session.declare_subscriber("hhm/hand/status", on_status)
        if args.input == "keypoints":
            from hhm_cli.fitting.fit import KeypointFitter
            from hhm_cli.fitting.layouts import LAYOUTS
            from hhm_cli.io.keypoint_codecs import (
                KEYPOINT_ZENOH_ENCODING,
                KeypointMessage,
                encode_keypoints,
            )

            layout = LAYOUTS["mediapipe"]
            maker = KeypointFitter(mapper.master, layout)
            m = mapper.master
            motion = np.array(
                [
                    maker.keypoints_of(q)
                    for q in np.clip(tips_to_tips(801).q, m.lower_rad, m.upper_rad)
                ]
            )
            if args.smooth > 0:
                noise = np.random.default_rng(1).normal(0.0, args.smooth * 1e-3, motion.shape)
                motion = motion + noise
            key, enc = "hhm/hand/master/keypoints", KEYPOINT_ZENOH_ENCODING["binary"]

            def payload(seq: int, row) -> bytes:
                message = KeypointMessage(seq, time.time_ns(), layout, row)
                return encode_keypoints(message, "binary")
        else:
            motion = tips_to_tips(801).q
            key, enc = "hhm/hand/master/joints", ZENOH_ENCODING["binary"]

            def payload(seq: int, row) -> bytes:
                return encode(JointMessage(seq, time.time_ns(), row), "binary")

        pub = session.declare_publisher(key, encoding=zenoh.Encoding(enc))
        time.sleep(1.0)
        # warm-up: one pass at the target rate, then measure memory from here
        rss_start = rss_mb(serve.pid)
        cpu_start = cpu_s(serve.pid)
        period = 1.0 / args.rate
        n_frames = int(args.seconds * args.rate)
        # Paced like a device: one frame per period, never two within half a period. After
        # a stall of this process (the scheduler on 2 busy cores) the schedule restarts
        # from there; catching up would send a burst, which the service must (and does)
        # answer by dropping all but the newest, so a burst would measure this sender's
        # scheduling, not the service.
        t0 = next_t = time.perf_counter()
        sent_at = np.empty(n_frames)
        for seq in range(n_frames):
            delay = next_t - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            pub.put(payload(seq, motion[seq % len(motion)]))
            sent_at[seq] = now = time.perf_counter()
            next_t = max(next_t + period, now + 0.5 * period)
        time.sleep(1.0)
        send_s = time.perf_counter() - t0
        gaps_ms = np.diff(sent_at) * 1e3
        info = json.loads(bytes(next(iter(session.get("hhm/hand/info"))).ok.payload.to_bytes()))
        rss_end = rss_mb(serve.pid)
        service_cpu = (cpu_s(serve.pid) - cpu_start) / send_s
        rss_peak = rss_mb(serve.pid, "VmHWM")
        session.close()
    finally:
        serve.terminate()
        serve.wait(timeout=10)
    lat = np.array(latencies)
    counters = info["counters"]
    print(f"machine: {machine()}")
    print(
        f"{n_frames} {args.input} frames at {args.rate:g} Hz over {send_s:.1f} s (the motion in "
        "a loop)"
    )
    print(
        f"service options: {' '.join(serve_options) or 'none'}; info says max lag "
        f"{info['max_lag_ms']:g} ms, busy wait {info['busy_wait_ms']:g} ms, {info['process']}"
    )
    print(
        f"sender gaps: median {np.median(gaps_ms):.3f} ms, min {gaps_ms.min():.3f} ms, "
        f"{int((gaps_ms > 2 * period * 1e3).sum())} stalls over two periods "
        f"(longest {gaps_ms.max():.2f} ms)"
    )
    print(
        f"received {len(seen)} mapped frames; service: mapped {counters['mapped']}, "
        f"dropped stale {counters['dropped_stale']} ({counters['dropped_off_cpu']} while the "
        f"worker was off its CPU), rejected {sum(counters['rejected'].values())}"
    )
    if lat.size:
        print(
            f"send-to-receive latency of delivered frames: p50 {np.percentile(lat, 50):.2f} ms, "
            f"p99 {np.percentile(lat, 99):.2f} ms, max {lat.max():.2f} ms"
        )
    if args.ros2_output:
        ros = np.array(ros_latencies)
        print(
            f"ROS 2 topic /bench_cmd: received {ros.size} frames; send-to-receive latency p50 "
            f"{np.percentile(ros, 50):.2f} ms, p99 {np.percentile(ros, 99):.2f} ms"
        )
    if windows:
        w = np.array(windows)
        print(
            f"added by the service (receive to published, its status; each over its last 2000 "
            f"frames, {len(w)} reports): p50 median {np.median(w[:, 0]):.3f} ms, p99 median "
            f"{np.median(w[:, 1]):.3f} ms, worst p99 {w[:, 1].max():.3f} ms"
        )
    run = info.get("latency_since_start", {})
    target = " (target p99 <= 0.5 ms, issue 14)" if args.input == "joints" else ""
    if run.get("frames"):
        print(
            f"added by the service over the whole run (arrival in Zenoh to published, "
            f"{run['frames']} frames): p50 {run['p50_ms']:.2f} ms, p99 {run['p99_ms']:.2f} ms, "
            f"p99.9 {run['p999_ms']:.2f} ms, max {run['max_ms']:.2f} ms{target}"
        )
    print(f"service CPU: {service_cpu:.0%} of one core over the run")
    print(
        f"service RSS {rss_start:.0f} -> {rss_end:.0f} MB (growth {rss_end - rss_start:+.1f} MB, "
        f"peak {rss_peak:.0f} MB)"
    )


if __name__ == "__main__":
    main()

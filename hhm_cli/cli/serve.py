"""The live service and its clients: ``hhm serve``, ``send``, ``echo``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from hhm_cli.cli.common import (
    FitOption,
    HandOption,
    PairMasterOption,
    RateOption,
    RosDomainOption,
    SmoothAccelOption,
    SmoothOption,
    TlsCaOption,
    TlsCertificateOption,
    TlsKeyOption,
    TouchOption,
    app,
    client_session,
    client_tls,
    exit_with,
    or_exit,
    stage_progress,
)
from hhm_cli.errors import HhmError


@app.command("serve")
def serve_cmd(
    artifact: Annotated[Path | None, typer.Option("--artifact", help="Artifact to serve.")] = None,
    pair: Annotated[
        Path | None,
        typer.Option("--pair", help="Pair file (its default artifact is built/reused)."),
    ] = None,
    name: Annotated[str, typer.Option("--name", help="Service name in the keys.")] = "hand",
    listen: Annotated[
        list[str] | None, typer.Option("--listen", help="Endpoint to listen on (repeatable).")
    ] = None,
    connect: Annotated[
        list[str] | None, typer.Option("--connect", help="Endpoint to connect to (repeatable).")
    ] = None,
    config: Annotated[Path | None, typer.Option("--config", help="Zenoh config (json5).")] = None,
    encoding: Annotated[
        str, typer.Option("--encoding", help="Output: binary, json or jointstate.")
    ] = "binary",
    multicast: Annotated[
        bool, typer.Option("--multicast", help="Enable multicast scouting.")
    ] = False,
    realtime_priority: Annotated[
        int | None,
        typer.Option(
            "--realtime-priority",
            help="Run the service's threads under SCHED_FIFO at this priority (1-99; needs "
            "root, CAP_SYS_NICE or an rtprio limit). Off by default.",
        ),
    ] = None,
    max_lag_ms: Annotated[
        float | None,
        typer.Option(
            "--max-lag-ms",
            help="How long a frame may wait while a newer one waits too before it is dropped "
            "as stale (0: keep only the newest). Default: 2 ms or two input periods, whichever "
            "is longer.",
        ),
    ] = None,
    actuated_only: Annotated[
        bool,
        typer.Option(
            "--actuated-only",
            help="Publish the slave's independent joints only (default: every joint).",
        ),
    ] = False,
    input_kind: Annotated[
        str,
        typer.Option(
            "--input",
            help="joints (hhm/<name>/master/joints) or keypoints (hhm/<name>/master/keypoints, "
            "MediaPipe or OpenXR, fitted to the master first).",
        ),
    ] = "joints",
    units: Annotated[str, typer.Option("--units", help="Keypoint unit: m or mm.")] = "m",
    smooth: SmoothOption = 0.0,
    smooth_accel: SmoothAccelOption = None,
    rate: RateOption = None,
    touch: TouchOption = True,
    busy_wait_ms: Annotated[
        float | None,
        typer.Option(
            "--busy-wait-ms",
            help="After each frame, poll this long for the next before sleeping (0-100; 0: "
            "sleep at once). Polling uses CPU, a whole core at 500 Hz and more, and halves the "
            "latency the service adds. Default: 2 ms, 0 with --realtime-priority.",
        ),
    ] = None,
    master: PairMasterOption = None,
    fit: FitOption = "person",
    hand: HandOption = "right",
    ros2_output: Annotated[
        str | None,
        typer.Option(
            "--ros2-output",
            help="Also publish each frame as sensor_msgs/msg/JointState on this ROS 2 topic, "
            "as an rmw_zenoh node does (a ROS 2 driver takes it with no bridge).",
        ),
    ] = None,
    ros2_input: Annotated[
        str | None,
        typer.Option(
            "--ros2-input",
            help="Take the master input from this ROS 2 topic instead of hhm's key: "
            "sensor_msgs/msg/JointState (joints) or geometry_msgs/msg/PoseArray (--input "
            "keypoints, metres, one pose per keypoint in a layout's order).",
        ),
    ] = None,
    ros_domain_id: RosDomainOption = None,
    ros2_frame_id: Annotated[
        str | None,
        typer.Option(
            "--ros2-frame-id", help="The output's header.frame_id (default: the slave's name)."
        ),
    ] = None,
    ros2_names: Annotated[
        Path | None,
        typer.Option(
            "--ros2-names",
            help="YAML renaming and ordering the output joints for a driver (docs/serve.md).",
        ),
    ] = None,
    ros2_input_names: Annotated[
        Path | None,
        typer.Option(
            "--ros2-input-names",
            help="YAML giving the input publisher's names for the master joints.",
        ),
    ] = None,
    tls_certificate: Annotated[
        Path | None,
        typer.Option(
            "--tls-certificate",
            help="The service's TLS certificate (PEM) for tls/ endpoints (hhm tls init).",
        ),
    ] = None,
    tls_key: TlsKeyOption = None,
    tls_client_ca: Annotated[
        Path | None,
        typer.Option(
            "--tls-client-ca",
            help="Mutual TLS: only peers with a certificate signed by this CA connect.",
        ),
    ] = None,
    allow_publisher: Annotated[
        list[str] | None,
        typer.Option(
            "--allow-publisher",
            help="Only this certificate common name may publish the master input (repeatable; "
            "needs --tls-client-ca). Others connect, watch, and are refused.",
        ),
    ] = None,
    insecure: Annotated[
        bool,
        typer.Option(
            "--insecure",
            help="Allow a plain tcp/udp listen beyond loopback (anyone there drives the hand).",
        ),
    ] = False,
) -> None:
    """Serve the mapping live over Zenoh: master joints (or keypoints) in, slave joints out."""
    import signal
    import threading

    from hhm_cli.fitting.fit import fit_options_from
    from hhm_cli.fitting.tracking import smoothing_from
    from hhm_cli.io.batch import load_mapper
    from hhm_cli.io.ros2 import ROUTER_ENDPOINT, SESSION_LISTEN, Ros2Options, domain_id_from
    from hhm_cli.io.security import check_service
    from hhm_cli.io.service import MappingService
    from hhm_cli.io.session import DEFAULT_ENDPOINT, SERVICE_LISTEN_DEFAULT, zenoh_config

    tls = None
    if tls_certificate is not None or tls_key is not None or tls_client_ca is not None:
        from hhm_cli.io.security import TlsOptions

        tls = or_exit(
            lambda: TlsOptions(
                tls_certificate, tls_key, tls_client_ca, mutual=tls_client_ca is not None
            )
        )
    ros2 = None
    ros2_given = (
        ros2_output,
        ros2_input,
        ros_domain_id,
        ros2_frame_id,
        ros2_names,
        ros2_input_names,
    )
    if any(v is not None for v in ros2_given):
        ros2 = or_exit(
            lambda: Ros2Options(
                output_topic=ros2_output,
                input_topic=ros2_input,
                domain_id=domain_id_from(ros_domain_id),
                frame_id=ros2_frame_id,
                output_names=ros2_names,
                input_names=ros2_input_names,
            )
        )
        if not listen and not connect:  # what an rmw_zenoh node does: via the router
            listen, connect = [SESSION_LISTEN], [ROUTER_ENDPOINT]
    listen = listen or ([] if connect else [DEFAULT_ENDPOINT])
    or_exit(  # before any build: an open listen, TLS without a TLS endpoint
        lambda: check_service(
            zenoh_config(
                listen or ([SERVICE_LISTEN_DEFAULT] if config is None else []),
                connect or [],
                config,
                multicast,
                tls,
            ),
            tls,
            tuple(allow_publisher or ()),
            insecure,
        )
    )
    smoothing = or_exit(lambda: smoothing_from(smooth, smooth_accel, rate, touch))
    fit_options = or_exit(lambda: fit_options_from(fit, hand))
    progress, update = stage_progress()
    with progress:
        mapper = or_exit(lambda: load_mapper(artifact, pair, update, master))
    artifact_name = str(artifact) if artifact else mapper.artifact.pair_name
    service = or_exit(
        lambda: MappingService(
            mapper,
            artifact_name,
            name=name,
            listen=listen,
            connect=connect or [],
            config_file=config,
            output_encoding=encoding,
            multicast=multicast,
            realtime_priority=realtime_priority,
            max_lag_s=None if max_lag_ms is None else max_lag_ms * 1e-3,
            actuated_only=actuated_only,
            input_kind=input_kind,
            keypoint_units=units,
            smoothing=smoothing,
            fit_options=fit_options,
            busy_wait_s=None if busy_wait_ms is None else busy_wait_ms * 1e-3,
            ros2=ros2,
            tls=tls,
            allow_publishers=tuple(allow_publisher or ()),
            insecure=insecure,
        )
    )
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    or_exit(service.start)
    k = service.keys
    ros = ""
    if service.ros2 is not None:
        r = service.ros2.describe()
        ros = f", ROS 2 node {r['node']} (domain {r['domain_id']})"
        ros += f" publishing {r['output']['topic']}" if "output" in r else ""
        ros += f" subscribed {r['input']['topic']}" if "input" in r else ""
    typer.echo(
        f"hhm serve: ready: subscribed {service.input_key}, "
        f"publishing {k.slave} ({encoding}), "
        f"info {k.info}, status {k.status}, alive {k.alive}{ros}"
    )
    sys.stdout.flush()
    if service.ros2 is not None and connect == [ROUTER_ENDPOINT] and not service.routers():
        typer.echo(
            f"hhm serve: no Zenoh router on {ROUTER_ENDPOINT} yet: ROS 2 nodes find hhm once "
            "one runs (ros2 run rmw_zenoh_cpp rmw_zenohd); hhm keeps trying",
            err=True,
        )
    try:
        while not stop.wait(0.2) and service.working():
            pass
    finally:
        failed = not stop.is_set()
        service.stop()
    typer.echo(f"hhm serve: stopped after {service.counters.mapped} frames", err=True)
    if failed:  # the worker ended on its own (it has said why): not a clean stop
        raise typer.Exit(1)


@app.command("send")
def send_cmd(
    file: Annotated[
        str, typer.Argument(help="Master joint or keypoint CSV, or - for stdin (joints).")
    ],
    rate: Annotated[float, typer.Option("--rate", help="Frames per second (0: unpaced).")] = 100.0,
    encoding: Annotated[
        str, typer.Option("--encoding", help="binary, json or jointstate.")
    ] = "binary",
    name: Annotated[str, typer.Option("--name", help="Service name.")] = "hand",
    connect: Annotated[
        list[str] | None, typer.Option("--connect", help="Service endpoint (repeatable).")
    ] = None,
    units: Annotated[str, typer.Option("--units", help="A keypoint CSV's unit: m or mm.")] = "m",
    ros2: Annotated[
        str | None,
        typer.Option(
            "--ros2",
            help="Publish to this ROS 2 topic as an rmw_zenoh node does instead: a joint CSV "
            "as sensor_msgs/msg/JointState (its header's names), a keypoint CSV as "
            "geometry_msgs/msg/PoseArray (metres).",
        ),
    ] = None,
    ros_domain_id: RosDomainOption = None,
    tls_ca: TlsCaOption = None,
    tls_certificate: TlsCertificateOption = None,
    tls_key: TlsKeyOption = None,
) -> None:
    """Publish a master joint CSV, or a keypoint CSV, as a stream to a running `hhm serve`."""
    from hhm_cli.io.clients import fetch_info, send_rows
    from hhm_cli.io.codecs import ENCODINGS
    from hhm_cli.io.csvio import JointCsvReader, open_stdin, read_joint_csv

    tls = client_tls(tls_ca, tls_certificate, tls_key)
    if ros2 is not None:
        _send_ros2(file, ros2, ros_domain_id, rate, connect, units, tls)
        return
    if encoding not in ENCODINGS:
        or_exit(
            lambda: (_ for _ in ()).throw(
                HhmError(f"unknown encoding '{encoding}' (valid: {', '.join(ENCODINGS)})")
            )
        )
    if file != "-" and or_exit(lambda: _is_keypoint_csv(file)):
        _send_keypoints(file, rate, encoding, name, connect, units, tls)
        return
    session, keys = client_session(name, connect, tls)
    try:
        info = or_exit(lambda: fetch_info(session, keys))
        names = tuple(info["master_joint_names"])
        if file == "-":
            reader = or_exit(lambda: JointCsvReader(open_stdin(), "<stdin>", names))
            rows = (r.values for r in reader.rows())
        else:
            rows = or_exit(lambda: read_joint_csv(file, names))
        sent = or_exit(lambda: send_rows(session, keys, names, rows, rate, encoding))
    finally:
        session.close()
    typer.echo(f"hhm send: {sent} frames to {keys.master}", err=True)


def _send_ros2(file, topic, domain, rate, connect, units, tls) -> None:
    from hhm_cli.io.clients import send_ros2
    from hhm_cli.io.csvio import read_named_joint_csv
    from hhm_cli.io.keypoint_csv import convert_units, read_keypoint_csv
    from hhm_cli.io.ros2 import domain_id_from, qualified_topic

    domain_id = or_exit(lambda: domain_id_from(domain))
    topic = or_exit(lambda: qualified_topic(topic))
    if file == "-":
        exit_with(HhmError("hhm send --ros2 reads a file, not standard input"))
    if or_exit(lambda: _is_keypoint_csv(file)):
        frames = or_exit(lambda: read_keypoint_csv(file))
        items, names = or_exit(lambda: convert_units(frames.points, units, "m")), None
    else:
        names, items = or_exit(lambda: read_named_joint_csv(file))
    session, _ = client_session("hand", connect, tls)
    try:
        sent = or_exit(lambda: send_ros2(session, topic, domain_id, items, rate, names))
    finally:
        session.close()
    typer.echo(f"hhm send: {sent} frames to ROS 2 topic {topic} (domain {domain_id})", err=True)


def _is_keypoint_csv(file: str) -> bool:
    from hhm_cli.io.keypoint_csv import is_keypoint_csv

    return is_keypoint_csv(file)


def _send_keypoints(file, rate, encoding, name, connect, units, tls) -> None:
    from hhm_cli.io.clients import fetch_info, send_keypoints
    from hhm_cli.io.keypoint_csv import convert_units, read_keypoint_csv

    frames = or_exit(lambda: read_keypoint_csv(file))
    session, keys = client_session(name, connect, tls)
    try:
        info = or_exit(lambda: fetch_info(session, keys))
        if info.get("input") != "keypoints":
            exit_with(
                HhmError(
                    f"{file}: keypoints, but the service on {keys.info} maps joints (start it "
                    "with hhm serve --input keypoints)"
                )
            )
        points = or_exit(
            lambda: convert_units(frames.points, units, info.get("keypoint_units") or "m")
        )
        sent = or_exit(lambda: send_keypoints(session, keys, frames.layout, points, rate, encoding))
    finally:
        session.close()
    typer.echo(f"hhm send: {sent} keypoint frames to {keys.keypoints}", err=True)


@app.command("echo")
def echo_cmd(
    count: Annotated[int | None, typer.Option("--count", help="Stop after N frames.")] = None,
    encoding: Annotated[
        str | None, typer.Option("--encoding", help="Accept only this encoding (default: any).")
    ] = None,
    name: Annotated[str, typer.Option("--name", help="Service name.")] = "hand",
    connect: Annotated[
        list[str] | None, typer.Option("--connect", help="Service endpoint (repeatable).")
    ] = None,
    ros2: Annotated[
        str | None,
        typer.Option(
            "--ros2",
            help="Print sensor_msgs/msg/JointState from this ROS 2 topic instead (rmw_zenoh "
            "framing; header from the first message's names).",
        ),
    ] = None,
    ros_domain_id: RosDomainOption = None,
    tls_ca: TlsCaOption = None,
    tls_certificate: TlsCertificateOption = None,
    tls_key: TlsKeyOption = None,
) -> None:
    """Print the slave stream of a running `hhm serve` as CSV on stdout."""
    import signal
    import threading

    from hhm_cli.io.clients import echo_rows, fetch_info
    from hhm_cli.io.csvio import format_row

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    tls = client_tls(tls_ca, tls_certificate, tls_key)
    if ros2 is not None:
        _echo_ros2(ros2, ros_domain_id, count, connect, stop, tls)
        return
    session, keys = client_session(name, connect, tls)
    try:
        info = or_exit(lambda: fetch_info(session, keys))
        names = tuple(info["slave_joint_names"])
        typer.echo(",".join(names))
        sys.stdout.flush()

        def emit(message) -> None:
            sys.stdout.write(format_row(message.position) + "\n")
            sys.stdout.flush()

        received = or_exit(lambda: echo_rows(session, keys, names, emit, count, stop, encoding))
    finally:
        session.close()
    typer.echo(f"hhm echo: {received} frames from {keys.slave}", err=True)


def _echo_ros2(topic, domain, count, connect, stop, tls) -> None:
    from hhm_cli.io.clients import echo_ros2
    from hhm_cli.io.csvio import format_row
    from hhm_cli.io.ros2 import domain_id_from, qualified_topic

    domain_id = or_exit(lambda: domain_id_from(domain))
    topic = or_exit(lambda: qualified_topic(topic))
    header: list[tuple[str, ...]] = []

    def emit(names, message) -> None:
        if not header:
            header.append(names)
            sys.stdout.write(",".join(names) + "\n")
        sys.stdout.write(format_row(message.position) + "\n")
        sys.stdout.flush()

    session, _ = client_session("hand", connect, tls)
    try:
        received, refused = or_exit(lambda: echo_ros2(session, topic, domain_id, emit, count, stop))
    finally:
        session.close()
    said = "".join(f", refused {n} {kind}" for kind, n in sorted(refused.items()))
    typer.echo(f"hhm echo: {received} frames from ROS 2 topic {topic}{said}", err=True)

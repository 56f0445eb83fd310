"""Who may drive the hand: TLS, mutual TLS and access control on `hhm serve`.

Certificates are made in the test (`hhm tls init`, `hhm tls add`, and a second lab as a
foreign CA); what is checked is what reaches the mapper (the service's own counters) and what
comes out (compared with `hhm map` of the same motion, the batch mapper).
"""

from __future__ import annotations

import json
import stat
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import HANDS, REFERENCE_MOTION, free_port

from hhm_cli.errors import TransportError
from hhm_cli.io.codecs import ZENOH_ENCODING, JointMessage, decode, encode
from hhm_cli.io.security import TlsOptions, check_listen
from hhm_cli.io.service import MappingService
from hhm_cli.io.session import open_session, zenoh_config

PAIR = str(HANDS / "paradigmatic_ubhand.yaml")


def _hhm(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hhm_cli", *args], capture_output=True, text=True, timeout=120, **kw
    )


@pytest.fixture(scope="module")
def labs(tmp_path_factory):
    """The lab (CA, service, operator, and a second identity 'intruder' of the same CA) and
    a foreign lab whose operator certificate has the allowed name but another CA."""
    root = tmp_path_factory.mktemp("tls")
    for args in (
        ("tls", "init", str(root / "lab"), "--host", "127.0.0.1"),
        ("tls", "add", str(root / "lab"), "intruder"),
        ("tls", "init", str(root / "foreign")),
    ):
        done = _hhm(*args)
        assert done.returncode == 0, done.stderr
    return root / "lab", root / "foreign"


# ------------------------------------------------------------------------ no build needed


def test_plain_listen_beyond_loopback_is_refused_unless_insecure():
    for ok in (
        "tcp/127.0.0.1:7447",
        "tcp/localhost:0",
        "tcp/[::1]:7447",
        "tls/0.0.0.0:7447",
        "quic/0.0.0.0:7447",
        "tcp/127.0.0.2:9",
    ):
        check_listen([ok], insecure=False)
    for bad in (
        "tcp/0.0.0.0:7447",
        "tcp/[::]:7447",
        "udp/192.168.1.5:7447",
        "tcp/robot:7447",
        "ws/10.0.0.1:80",
        "tcp/0.0.0.0:7447#iface=eth0",
    ):
        with pytest.raises(TransportError, match="anyone on the network drive the hand"):
            check_listen([bad], insecure=False)
        check_listen([bad], insecure=True)


def test_serve_refuses_an_open_listen_in_one_line_before_any_build(tmp_path):
    """Checked before the artifact is loaded or built (the pair's artifact is not built
    here: the command would take a minute if it got that far)."""
    cases = [
        (["--listen", "tcp/0.0.0.0:7447"], "plain tcp beyond loopback"),
        (
            [
                "--listen",
                "tcp/127.0.0.1:7447",
                "--tls-certificate",
                str(tmp_path / "none.pem"),
                "--tls-key",
                str(tmp_path / "none.key"),
            ],
            "cannot read",
        ),
        (["--allow-publisher", "operator"], "--allow-publisher needs mutual TLS"),
    ]
    from typer.testing import CliRunner

    from hhm_cli.cli import app

    for extra, message in cases:  # in this process: each is refused before anything loads
        result = CliRunner().invoke(
            app, ["serve", "--pair", PAIR, "--artifact", str(tmp_path / "missing.h5"), *extra]
        )
        assert result.exit_code == 2, (extra, result.output)
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], (extra, result.output)


def test_tls_options_name_what_is_wrong(labs, tmp_path):
    lab, _ = labs
    with pytest.raises(TransportError, match="--tls-certificate and --tls-key go together"):
        TlsOptions(certificate=lab / "service.pem")
    text = tmp_path / "x.pem"
    text.write_text("not a certificate\n")
    with pytest.raises(TransportError, match=r"--tls-ca .*x\.pem: not a PEM file"):
        TlsOptions(ca=text)
    done = _hhm("echo", "--tls-ca", str(lab / "ca.pem"), "--connect", "tcp/127.0.0.1:1")
    assert done.returncode == 2 and "no tls/ endpoint: give --connect tls/HOST:PORT" in done.stderr


def test_tls_init_makes_a_ca_and_certificates_it_signed_with_private_keys(labs):
    """Checked with cryptography's own verification, not hhm's: each certificate is
    issued by the CA, the service's names the hosts, keys are 0600 in a 0700 folder, and
    nothing is overwritten."""
    from cryptography import x509
    from cryptography.x509.oid import NameOID

    lab, foreign = labs
    ca = x509.load_pem_x509_certificate((lab / "ca.pem").read_bytes())
    for name in ("service", "operator", "intruder"):
        cert = x509.load_pem_x509_certificate((lab / f"{name}.pem").read_bytes())
        cert.verify_directly_issued_by(ca)
        assert cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == name
        assert stat.S_IMODE((lab / f"{name}.key").stat().st_mode) == 0o600
    other = x509.load_pem_x509_certificate((foreign / "operator.pem").read_bytes())
    with pytest.raises(Exception):  # noqa: B017 - another CA's signature: any failure
        other.verify_directly_issued_by(ca)
    service = x509.load_pem_x509_certificate((lab / "service.pem").read_bytes())
    alt = service.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert "localhost" in alt.get_values_for_type(x509.DNSName)
    assert [str(a) for a in alt.get_values_for_type(x509.IPAddress)] == ["127.0.0.1"]
    assert stat.S_IMODE(lab.stat().st_mode) == 0o700
    again = _hhm("tls", "init", str(lab))
    assert again.returncode == 2 and "exists (hhm tls init never overwrites" in again.stderr
    from typer.testing import CliRunner

    from hhm_cli.cli import app

    twice = CliRunner().invoke(app, ["tls", "add", str(lab), "intruder"])
    assert twice.exit_code == 2 and "intruder.pem: exists" in twice.output
    nowhere = CliRunner().invoke(app, ["tls", "add", str(lab / "none"), "viewer"])
    assert nowhere.exit_code == 2 and "ca.pem: cannot read" in nowhere.output
    bad_name = CliRunner().invoke(app, ["tls", "init", str(lab / "x"), "--operator", "a b"])
    assert bad_name.exit_code == 2 and "not a usable certificate name" in bad_name.output


# ------------------------------------------------------------------------ with the seed pair


def _client(lab, who, endpoint):
    """A session as `who`: None (no certificate, trusting the lab's CA), a name of ``lab``,
    or a path (folder, name) of another lab."""
    folder, name = (lab, who) if isinstance(who, str) or who is None else who
    tls = TlsOptions(
        certificate=None if name is None else folder / f"{name}.pem",
        key=None if name is None else folder / f"{name}.key",
        ca=lab / "ca.pem",
    )
    conf = zenoh_config(connect=[endpoint], tls=tls)
    conf.insert_json5("connect/timeout_ms", "2000")
    return open_session(conf)


def test_only_the_allowed_identity_drives_the_hand(
    labs, seed_build, seed_mapper, seed_batch, reference_motion
):
    """Mutual TLS and `--allow-publisher operator`: a peer with no certificate, or with the
    allowed name from another CA, never connects, and nothing of theirs is received; a peer
    of the lab's CA named otherwise connects, may watch the output, and its master frames
    never reach the mapper (listed in status as a peer that may not drive); the operator's
    `hhm send` of the authors' motion maps to `hhm map`'s output."""
    lab, foreign = labs
    endpoint = f"tls/127.0.0.1:{free_port()}"
    seed_mapper.reset()
    svc = MappingService(
        seed_mapper,
        str(seed_build.path),
        listen=[endpoint],
        log=lambda _: None,
        tls=TlsOptions(lab / "service.pem", lab / "service.key", lab / "ca.pem", mutual=True),
        allow_publishers=("operator",),
        max_lag_s=1.0,  # what is checked is who drives: a stalled CI machine drops nothing
    )
    svc.start()
    master = ZENOH_ENCODING["binary"]
    try:
        import zenoh

        for who in (None, (foreign, "operator")):
            try:
                session = _client(lab, who, endpoint)
            except TransportError:
                continue  # refused at open: the connection itself failed
            assert list(session.info.peers_zid()) == []  # no link to the service
            session.put(
                svc.keys.master,
                encode(JointMessage(0, 1, reference_motion[0]), "binary"),
                encoding=zenoh.Encoding(master),
            )
            session.close()
        intruder = _client(lab, "intruder", endpoint)
        watched = []
        intruder.declare_subscriber(svc.keys.slave, lambda s: watched.append(1))
        time.sleep(0.5)
        for i, row in enumerate(reference_motion[:20]):
            intruder.put(
                svc.keys.master,
                encode(JointMessage(i, i + 1, row), "binary"),
                encoding=zenoh.Encoding(master),
            )
        time.sleep(0.5)
        assert svc.counters.received == 0  # nothing of theirs reached the service
        status = svc.status()
        peers = {p["identity"]: p for p in status["peers"]}
        assert peers["intruder"]["may_drive"] is False and status["refused_peers"] == 1
        assert status["refused_connections"] == 1 and status["refused_identities"] == ["intruder"]
        info = json.loads(bytes(next(iter(intruder.get(svc.keys.info))).ok.payload.to_bytes()))
        assert info["security"]["allowed_publishers"] == ["operator"]  # it may still ask

        out = []
        sub_session = _client(lab, "operator", endpoint)
        sub_session.declare_subscriber(
            svc.keys.slave, lambda s: out.append(decode(bytes(s.payload.to_bytes()), "binary"))
        )
        echo = subprocess.Popen(  # the intruder's `hhm echo` over TLS: watching is allowed
            [
                sys.executable,
                "-m",
                "hhm_cli",
                "echo",
                "--count",
                "801",
                "--connect",
                endpoint,
                "--tls-ca",
                str(lab / "ca.pem"),
                "--tls-certificate",
                str(lab / "intruder.pem"),
                "--tls-key",
                str(lab / "intruder.key"),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        time.sleep(2.0)  # the echo's session is up and subscribed
        send = _hhm(
            "send",
            str(REFERENCE_MOTION),
            "--rate",
            "200",
            "--connect",
            endpoint,
            "--tls-ca",
            str(lab / "ca.pem"),
            "--tls-certificate",
            str(lab / "operator.pem"),
            "--tls-key",
            str(lab / "operator.key"),
        )
        assert send.returncode == 0, send.stderr
        deadline = time.monotonic() + 20
        while len(out) < 801 and time.monotonic() < deadline:
            time.sleep(0.05)
        echoed, echo_err = echo.communicate(timeout=30)
        final = svc.status()
        sub_session.close()
        intruder.close()
    finally:
        svc.stop()
    assert [m.seq for m in out] == list(range(801))
    assert np.abs(np.array([m.position for m in out]) - seed_batch.q_slave).max() <= 1e-9
    assert len(watched) == 801  # the intruder may watch, not drive
    assert echo.returncode == 0, echo_err
    rows = np.loadtxt(echoed.splitlines()[1:], delimiter=",")
    assert rows.shape == seed_batch.q_slave.shape
    assert np.abs(rows - seed_batch.q_slave).max() <= 1e-6  # the CSV's digits
    assert final["frames_mapped"] == 801 and svc.counters.received == 801
    assert {p["identity"]: p["may_drive"] for p in final["peers"]}["operator"] is True


def test_the_ros2_input_topic_is_a_master_key_too(labs, seed_build, seed_mapper, reference_motion):
    """With `--ros2-input`, the ROS 2 topic is the master input: under access control only
    the operator's JointState samples (rmw_zenoh framing, written from docs/design.md)
    reach the service."""
    from test_ros2 import DesignPublisher

    from hhm_cli.io.ros2 import Ros2Options

    lab, _ = labs
    endpoint = f"tls/127.0.0.1:{free_port()}"
    seed_mapper.reset()
    svc = MappingService(
        seed_mapper,
        str(seed_build.path),
        listen=[endpoint],
        log=lambda _: None,
        tls=TlsOptions(lab / "service.pem", lab / "service.key", lab / "ca.pem", mutual=True),
        allow_publishers=("operator",),
        max_lag_s=1.0,
        ros2=Ros2Options(input_topic="/glove"),
    )
    svc.start()
    names = seed_mapper.master_joint_names
    try:
        sessions = {who: _client(lab, who, endpoint) for who in ("intruder", "operator")}
        pubs = {
            who: DesignPublisher(s, 0, "/glove", gid=who[:1].encode() * 16)
            for who, s in sessions.items()
        }
        time.sleep(0.5)
        for i, row in enumerate(reference_motion[:10]):
            pubs["intruder"].put(names, row, 2 * i + 1)
            pubs["operator"].put(names, row, 2 * i + 2)
            time.sleep(0.01)
        deadline = time.monotonic() + 10
        while svc.counters.mapped < 10 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)
        for s in sessions.values():
            s.close()
    finally:
        svc.stop()
    assert svc.counters.received == 10 and svc.counters.mapped == 10
    assert svc.counters.stream_restarts == 0  # one publisher's frames only


def test_a_service_that_only_connects_listens_on_loopback_alone(seed_mapper, seed_build):
    """Zenoh's default for a peer is to listen on every interface (tcp/[::]:0); a service
    given only --connect (a router's address) listens on loopback, so it is not open to the
    network through the back door (found by the listen check itself)."""
    import zenoh

    from hhm_cli.io.security import endpoints_of

    assert endpoints_of(zenoh.Config(), "listen") == ["tcp/[::]:0"]  # what Zenoh would do
    svc = MappingService(seed_mapper, str(seed_build.path), listen=[], connect=["tcp/127.0.0.1:1"])
    assert endpoints_of(svc._conf, "listen") == ["tcp/127.0.0.1:0"]
    done = _hhm(
        "serve",
        "--pair",
        PAIR,
        "--artifact",
        str(seed_build.path),
        "--connect",
        "tcp/127.0.0.1:1",
        "--insecure",
        "--name",
        "x",
        "--max-lag-ms",
        "-1",
    )
    assert done.returncode == 2 and "max lag" in done.stderr  # past the listen check


def test_view_takes_the_client_tls_options(tmp_path):
    """`hhm view --connect` carries `--tls-ca` to its session: with a plain endpoint it is
    the same one line as `echo` and `send` (nothing opened, nothing loaded)."""
    from typer.testing import CliRunner

    from hhm_cli.cli import app

    ca = tmp_path / "ca.pem"
    ca.write_text("-----BEGIN CERTIFICATE-----\n-----END CERTIFICATE-----\n")
    result = CliRunner().invoke(
        app, ["view", "--connect", "tcp/127.0.0.1:1", "--tls-ca", str(ca), "--port", "0"]
    )
    assert result.exit_code == 2, result.output
    assert "no tls/ endpoint: give --connect tls/HOST:PORT" in result.output

"""Zenoh sessions for hhm: the service's keys, a config from endpoints (peer on loopback by
default, multicast scouting off), and opening a session with its failure as one line.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import zenoh

from hhm_cli.errors import TransportError

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"

SERVICE_LISTEN_DEFAULT = "tcp/127.0.0.1:0"
"""Where a service given only ``--connect`` listens (loopback, a port of the OS's choice)."""


@dataclass(frozen=True)
class ServiceKeys:
    """The key expressions of one service."""

    master: str
    slave: str
    info: str
    alive: str
    status: str
    keypoints: str
    """Master hand-tracking keypoints (``hhm serve --input keypoints``)."""

    @classmethod
    def for_name(cls, name: str) -> ServiceKeys:
        base = f"hhm/{name}"
        return cls(
            f"{base}/master/joints",
            f"{base}/slave/joints",
            f"{base}/info",
            f"{base}/alive",
            f"{base}/status",
            f"{base}/master/keypoints",
        )


def zenoh_config(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    config_file: str | Path | None = None,
    multicast: bool = False,
    tls=None,
) -> zenoh.Config:
    """A peer-mode config: explicit endpoints, multicast scouting off unless asked, and with
    ``tls`` (:class:`~hhm_cli.io.security.TlsOptions`) its certificates."""
    try:
        conf = zenoh.Config.from_file(str(config_file)) if config_file else zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "true" if multicast else "false")
        if listen:
            conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
        if connect:
            conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
        if tls is not None:
            from hhm_cli.io.security import apply_tls

            apply_tls(conf, tls)
    except zenoh.ZError as exc:
        where = f"{config_file}: " if config_file else ""
        raise TransportError(f"{where}bad Zenoh configuration: {first_line(exc)}") from None
    return conf


def open_session(conf: zenoh.Config) -> zenoh.Session:
    """Open a session; a port in use or a bad endpoint becomes a one-line TransportError."""
    try:
        return zenoh.open(conf)
    except zenoh.ZError as exc:
        raise TransportError(f"cannot open the Zenoh session: {first_line(exc)}") from None


def first_line(exc: Exception) -> str:
    text = str(exc).split(" at /", 1)[0]
    return text.splitlines()[0] if text else type(exc).__name__

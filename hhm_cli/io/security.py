"""Who may drive the hand: TLS, client certificates and access control for ``hhm serve``.

``hhm serve`` moves a robot. Without this, anyone who reaches its endpoint drives it. Three
set-ups (docs/serve.md, "Security"):

- **loopback** (the default): plain TCP on ``127.0.0.1``; only this machine's users reach it.
  A plain ``tcp/``, ``udp/`` or ``ws/`` listen on any other address is refused unless
  ``--insecure`` (:func:`check_listen`).
- **TLS** (``--tls-certificate``, ``--tls-key`` on a ``tls/`` endpoint): the link is
  encrypted and clients know they reach the service; anyone with the CA's trust can still
  connect.
- **mutual TLS with access control** (``--tls-client-ca``, ``--allow-publisher CN``): only
  peers with a certificate signed by that CA connect at all, and of those only the named
  common names may publish the master keys. The rule is Zenoh's own access control
  (:func:`access_control`), applied inside Zenoh before a sample reaches any subscriber:
  another identity's master samples never reach the mapper.

Zenoh drops a refused sample without telling the application, so hhm counts refusals by
identity instead: the status lists every connected peer with the common name of its
certificate and whether it may drive (:func:`peer_identities`, from the session's links), and
counts the connections of identities that may not.
"""

from __future__ import annotations

import ipaddress
import json
import socket
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hhm_cli.errors import TransportError

PLAIN_SCHEMES = ("tcp", "udp", "ws")
"""Endpoint schemes that carry samples in the clear, unauthenticated."""
MESSAGES_OBSERVE_IN = (
    "declare_subscriber",
    "query",
    "declare_liveliness_subscriber",
    "liveliness_query",
    "liveliness_token",
    "declare_queryable",
)
"""What any connected peer may send the service: interest (subscribe, query), never data."""
MESSAGES_ALL = (
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
)


@dataclass(frozen=True)
class TlsOptions:
    """This side's TLS: its certificate and key, and the CA it checks the other side with.

    On the service, ``ca`` is the client CA: with it, mutual TLS (a peer without a
    certificate signed by it cannot connect). On a client (``send``, ``echo``, ``view``),
    ``ca`` is the CA that signed the service's certificate, and a certificate and key make
    it an identity for a service that asks for one."""

    certificate: Path | None = None
    key: Path | None = None
    ca: Path | None = None
    mutual: bool = False

    def __post_init__(self) -> None:
        if (self.certificate is None) != (self.key is None):
            raise TransportError("--tls-certificate and --tls-key go together: give both")
        for flag, path in (
            ("--tls-certificate", self.certificate),
            ("--tls-key", self.key),
            ("--tls-ca" if not self.mutual else "--tls-client-ca", self.ca),
        ):
            if path is not None:
                _check_pem(Path(path), flag)

    @property
    def identity(self) -> bool:
        return self.certificate is not None


def _check_pem(path: Path, flag: str) -> None:
    try:
        head = path.read_bytes()[:4096]
    except OSError as exc:
        raise TransportError(f"{flag} {path}: cannot read: {exc.strerror or exc}") from None
    if b"-----BEGIN " not in head:
        raise TransportError(f"{flag} {path}: not a PEM file (expected '-----BEGIN ...')")


def apply_tls(conf, tls: TlsOptions) -> None:
    """Write ``tls`` into a Zenoh config (``transport/link/tls``): the certificate serves
    both for listening and for connecting out (a peer does both)."""

    def put(key: str, value) -> None:
        conf.insert_json5(f"transport/link/tls/{key}", json.dumps(value))

    if tls.ca is not None:
        put("root_ca_certificate", str(Path(tls.ca).resolve()))
    if tls.identity:
        for side in ("listen", "connect"):
            put(f"{side}_certificate", str(Path(tls.certificate).resolve()))
            put(f"{side}_private_key", str(Path(tls.key).resolve()))
    put("enable_mtls", tls.mutual or tls.identity)


def endpoints_of(conf, section: str) -> list[str]:
    """The endpoints a Zenoh config lists under ``section`` (``listen``, ``connect``):
    a list, or per mode (``{"peer": [...]}``)."""
    value = json.loads(conf.get_json(f"{section}/endpoints"))
    if isinstance(value, dict):
        value = value.get("peer") or []
    return [str(v) for v in value or ()]


def _host(endpoint: str) -> tuple[str, str]:
    scheme, _, rest = endpoint.partition("/")
    address = rest.split("#", 1)[0].split("?", 1)[0]
    if address.startswith("["):  # [v6]:port
        return scheme, address[1:].split("]", 1)[0]
    return scheme, address.rsplit(":", 1)[0]


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_listen(endpoints: Sequence[str], insecure: bool) -> None:
    """Refuse a plain listen beyond loopback unless ``insecure``: there, anyone on the
    network would drive the hand."""
    if insecure:
        return
    for endpoint in endpoints:
        scheme, host = _host(endpoint)
        if scheme in PLAIN_SCHEMES and not is_loopback(host):
            raise TransportError(
                f"--listen {endpoint}: plain {scheme} beyond loopback lets anyone on the "
                "network drive the hand; use TLS (hhm tls init DIR, then --listen "
                f"tls/{host or 'HOST'}:PORT --tls-certificate DIR/service.pem --tls-key "
                "DIR/service.key --tls-client-ca DIR/ca.pem --allow-publisher operator) or "
                "say --insecure"
            )


def check_tls_endpoints(endpoints: Sequence[str], tls: TlsOptions | None, flag: str) -> None:
    """TLS options with no ``tls/`` endpoint would be silently unused: one line instead."""
    if tls is not None and not any(e.startswith(("tls/", "quic/")) for e in endpoints):
        raise TransportError(
            f"TLS options given but no tls/ endpoint: give {flag} tls/HOST:PORT "
            f"(have: {', '.join(endpoints) or 'none'})"
        )


def check_service(conf, tls: TlsOptions | None, allowed: Sequence[str], insecure: bool) -> None:
    """Everything about a service's security that can be wrong, before it starts (or
    builds): an open plain listen, TLS options with no TLS endpoint, publishers named
    without the client certificates that name them."""
    listening = endpoints_of(conf, "listen")
    check_listen(listening, insecure)
    check_tls_endpoints(listening + endpoints_of(conf, "connect"), tls, "--listen")
    if allowed and (tls is None or not tls.mutual):
        raise TransportError(
            "--allow-publisher needs mutual TLS, where identities come from client "
            "certificates: give --tls-client-ca CA.pem (and a tls/ --listen)"
        )


def access_control(
    drive_keys: Sequence[str], observe_keys: Sequence[str], allowed: Sequence[str]
) -> dict:
    """Zenoh's ``access_control`` section for a service: by default nothing passes; any
    connected peer may subscribe, query and see liveliness on ``observe_keys`` and receive
    what the service sends; only the common names in ``allowed`` may put on
    ``drive_keys`` (the master input).

    "Any connected peer" is Zenoh's subject of every interface of this machine (a subject
    names attributes of a link, and every link comes in on one of them); under mutual TLS
    every connected peer holds a certificate of the client CA."""
    interfaces = sorted(name for _, name in socket.if_nameindex())
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": [
            {
                "id": "observe-in",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": list(MESSAGES_OBSERVE_IN),
                "key_exprs": list(observe_keys) + list(drive_keys),
            },
            {
                "id": "service-out",
                "permission": "allow",
                "flows": ["egress"],
                "messages": list(MESSAGES_ALL),
                "key_exprs": ["**"],
            },
            {
                "id": "drive",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ["put", "delete"],
                "key_exprs": list(drive_keys),
            },
        ],
        "subjects": [
            {"id": "connected", "interfaces": interfaces},
            {"id": "operators", "cert_common_names": list(allowed)},
        ],
        "policies": [
            {"rules": ["observe-in", "service-out"], "subjects": ["connected"]},
            {"rules": ["drive"], "subjects": ["operators"]},
        ],
    }


def link_identity(link) -> str | None:
    """The common name of the certificate a Zenoh link authenticated with (None: none)."""
    name = getattr(link, "auth_identifier", None)
    return name if isinstance(name, str) and name else None


def peer_identities(session, allowed: Sequence[str]) -> list[dict]:
    """Every connected peer: its Zenoh id, the common name of its certificate (None on a
    link without one) and whether it may drive."""
    peers: dict[str, str | None] = {}
    for link in session.info.links():
        zid = str(link.zid)
        peers[zid] = link_identity(link) or peers.get(zid)
    return [
        {"zid": z, "identity": name, "may_drive": name in allowed}
        for z, name in sorted(peers.items())
    ]

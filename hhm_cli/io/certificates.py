"""Certificates for a lab set-up of ``hhm serve`` over mutual TLS (``hhm tls init DIR``).

Why a command at all: a robot hand that anyone on the network can drive needs TLS with
client certificates, and the usual ``openssl`` incantations for a CA, a server certificate
with the right subject alternative names and a client certificate are where set-ups go
wrong. This writes the smallest complete set, with PyCA's ``cryptography``:

- ``ca.pem`` / ``ca.key``: the lab's certificate authority (keep ``ca.key`` offline: it
  makes new identities);
- ``service.pem`` / ``service.key``: the service's certificate, valid for ``localhost``,
  ``127.0.0.1`` and every ``--host`` (names or addresses clients connect to);
- ``<operator>.pem`` / ``<operator>.key``: one operator's client certificate; its common
  name is the identity ``hhm serve --allow-publisher`` names. ``hhm tls add DIR NAME`` makes
  more (another operator, a viewer), signed by the same ``ca.key``.

Keys are ECDSA P-256, certificates valid ``days`` days; private keys are written ``0600``
in a folder of mode ``0700``, and nothing existing is overwritten.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hhm_cli.errors import HhmError

_CN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,62}\Z")


class CertificateError(HhmError):
    """Certificates cannot be made or read (a bad name, a file in the way, no cryptography)."""


@dataclass(frozen=True)
class LabCertificates:
    """The files :func:`init_lab` wrote."""

    folder: Path
    ca_certificate: Path
    ca_key: Path
    service_certificate: Path
    service_key: Path
    operator_certificate: Path
    operator_key: Path
    operator: str
    hosts: tuple[str, ...]


def _crypto():
    try:
        from cryptography import x509
        from cryptography.hazmat.primitives import hashes, serialization
        from cryptography.hazmat.primitives.asymmetric import ec
        from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID
    except ImportError:
        raise CertificateError(
            "hhm tls needs the cryptography package: pip install 'hhm[tls]'"
        ) from None
    return x509, hashes, serialization, ec, ExtendedKeyUsageOID, NameOID


def check_common_name(name: str, what: str = "name") -> str:
    if not _CN.match(name):
        raise CertificateError(
            f"{what} {name!r:.40} is not a usable certificate name (valid: letters, digits, "
            "'.', '-', '_', at most 63, starting with a letter or digit)"
        )
    return name


def _host_entry(x509, host: str):
    try:
        return x509.IPAddress(ipaddress.ip_address(host))
    except ValueError:
        pass
    if not re.fullmatch(r"[A-Za-z0-9]([A-Za-z0-9.-]{0,252})", host):
        raise CertificateError(f"--host {host!r:.40} is neither an IP address nor a host name")
    return x509.DNSName(host)


def init_lab(
    folder: str | Path,
    hosts: Sequence[str] = (),
    operator: str = "operator",
    days: int = 365,
) -> LabCertificates:
    """Write a CA, a service certificate and an operator certificate into ``folder``."""
    x509, hashes, serialization, ec, eku, oid = _crypto()
    check_common_name(operator, "--operator")
    if not 1 <= days <= 3650:
        raise CertificateError(f"--days {days} is out of range (valid: 1-3650)")
    all_hosts = tuple(dict.fromkeys(["localhost", "127.0.0.1", *hosts]))
    entries = [_host_entry(x509, h) for h in all_hosts]
    folder = Path(folder)
    names = ("ca", "service", operator)
    paths = [folder / f"{n}.{ext}" for n in names for ext in ("pem", "key")]
    existing = [p for p in paths if p.exists()]
    if existing:
        raise CertificateError(f"{existing[0]}: exists (hhm tls init never overwrites a file)")
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        raise CertificateError(f"{folder}: cannot create: {exc.strerror or exc}") from None

    now = datetime.datetime.now(datetime.timezone.utc)
    start, end = now - datetime.timedelta(minutes=5), now + datetime.timedelta(days=days)

    def subject(cn: str):
        return x509.Name([x509.NameAttribute(oid.COMMON_NAME, cn)])

    def builder(cn: str, issuer, public_key):
        return (
            x509.CertificateBuilder()
            .subject_name(subject(cn))
            .issuer_name(issuer)
            .public_key(public_key)
            .serial_number(x509.random_serial_number())
            .not_valid_before(start)
            .not_valid_after(end)
        )

    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_cert = (
        builder("hhm lab CA", subject("hhm lab CA"), ca_key.public_key())
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                key_cert_sign=True,
                crl_sign=True,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .sign(ca_key, hashes.SHA256())
    )

    def leaf(cn: str, usage, alt_names):
        key = ec.generate_private_key(ec.SECP256R1())
        cert = builder(cn, ca_cert.subject, key.public_key()).add_extension(
            x509.BasicConstraints(ca=False, path_length=None), critical=True
        )
        cert = cert.add_extension(x509.ExtendedKeyUsage(usage), critical=False)
        if alt_names:
            cert = cert.add_extension(x509.SubjectAlternativeName(alt_names), critical=False)
        return key, cert.sign(ca_key, hashes.SHA256())

    # the service is a TLS server to its clients and, in a peer mesh, a client too
    service_key, service_cert = leaf("service", [eku.SERVER_AUTH, eku.CLIENT_AUTH], entries)
    operator_key, operator_cert = leaf(
        operator, [eku.CLIENT_AUTH, eku.SERVER_AUTH], [x509.DNSName(operator)]
    )

    def pem_key(key) -> bytes:
        return key.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        )

    contents = {
        "ca": (ca_cert, ca_key),
        "service": (service_cert, service_key),
        operator: (operator_cert, operator_key),
    }
    written: list[Path] = []
    try:
        for name, (cert, key) in contents.items():
            for path, data, mode in (
                (folder / f"{name}.pem", cert.public_bytes(serialization.Encoding.PEM), 0o644),
                (folder / f"{name}.key", pem_key(key), 0o600),
            ):
                _write(path, data, mode)
                written.append(path)
    except CertificateError:
        for path in written:  # a set or nothing: half a lab's files is no set-up
            path.unlink(missing_ok=True)
        raise
    return LabCertificates(
        folder,
        folder / "ca.pem",
        folder / "ca.key",
        folder / "service.pem",
        folder / "service.key",
        folder / f"{operator}.pem",
        folder / f"{operator}.key",
        operator,
        all_hosts,
    )


def _write(path: Path, data: bytes, mode: int) -> None:
    """Create ``path`` with ``mode`` from the start (a key is never readable by others, not
    even for a moment), failing if it exists."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    except OSError as exc:
        raise CertificateError(f"{path}: cannot write: {exc.strerror or exc}") from None
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    os.chmod(path, mode)  # whatever the umask


def add_identity(folder: str | Path, name: str, days: int = 365) -> tuple[Path, Path]:
    """Another client certificate ``NAME.pem`` / ``NAME.key`` signed by ``folder``'s CA."""
    x509, hashes, serialization, ec, eku, oid = _crypto()
    check_common_name(name, "NAME")
    if not 1 <= days <= 3650:
        raise CertificateError(f"--days {days} is out of range (valid: 1-3650)")
    folder = Path(folder)
    try:
        ca_cert = x509.load_pem_x509_certificate((folder / "ca.pem").read_bytes())
        ca_key = serialization.load_pem_private_key((folder / "ca.key").read_bytes(), None)
    except OSError as exc:
        raise CertificateError(
            f"{exc.filename}: cannot read: {exc.strerror or exc} (made by hhm tls init?)"
        ) from None
    except ValueError as exc:
        raise CertificateError(f"{folder}: ca.pem or ca.key is not PEM: {exc}") from None
    cert_path, key_path = folder / f"{name}.pem", folder / f"{name}.key"
    for path in (cert_path, key_path):
        if path.exists():
            raise CertificateError(f"{path}: exists (hhm tls never overwrites a file)")
    now = datetime.datetime.now(datetime.timezone.utc)
    key = ec.generate_private_key(ec.SECP256R1())
    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(oid.COMMON_NAME, name)]))
        .issuer_name(ca_cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.ExtendedKeyUsage([eku.CLIENT_AUTH, eku.SERVER_AUTH]), critical=False)
        .add_extension(x509.SubjectAlternativeName([x509.DNSName(name)]), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    _write(cert_path, cert.public_bytes(serialization.Encoding.PEM), 0o644)
    try:
        _write(
            key_path,
            key.private_bytes(
                serialization.Encoding.PEM,
                serialization.PrivateFormat.PKCS8,
                serialization.NoEncryption(),
            ),
            0o600,
        )
    except CertificateError:
        cert_path.unlink(missing_ok=True)
        raise
    return cert_path, key_path

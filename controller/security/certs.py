"""A lab's certificate authority and its identities, with ``cryptography``.

A lab folder holds the CA (``ca.pem``, ``ca.key``) and one certificate and key per identity
(``NAME.pem``, ``NAME.key``): the daemon's, and each client's. The certificate's common name
is the identity that zenoh's access control matches and that the daemon names in its answers.
Keys are ECDSA P-256 (what rustls, zenoh's TLS, takes), written readable by their owner only.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

CA_NAME = "ca"
NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")
#: How long certificates are good for [days].
CA_DAYS = 3650
IDENTITY_DAYS = 825


def default_lab() -> Path:
    """``$XDG_CONFIG_HOME/tether/lab`` (``~/.config/tether/lab``)."""
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "tether" / "lab"


@dataclass(frozen=True)
class Identity:
    """The files of one identity (or of the CA) in a lab folder."""

    name: str
    certificate: Path
    key: Path
    ca: Path


def identity(lab: Path, name: str) -> Identity:
    """The files of ``name`` in ``lab``; raises ValueError if they are missing."""
    check_name(name)
    found = Identity(name, lab / f"{name}.pem", lab / f"{name}.key", lab / f"{CA_NAME}.pem")
    for path in (found.certificate, found.key, found.ca):
        if not path.is_file():
            raise ValueError(f"--tls: {path} is missing (tether certs issue {name} --lab {lab})")
    return found


def common_name(certificate: Path) -> str:
    """The common name of a PEM certificate: the identity zenoh's access control knows it
    by. Raises ValueError for a file that is not one."""
    try:
        cert = x509.load_pem_x509_certificate(Path(certificate).read_bytes())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{certificate}: not a readable PEM certificate ({exc})") from None
    names = cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    if not names:
        raise ValueError(f"{certificate}: the certificate has no common name")
    return str(names[0].value)


def check_name(name: str) -> str:
    if not NAME.fullmatch(name) or name == CA_NAME:
        raise ValueError(f"name: {name!r} must match {NAME.pattern} and not be {CA_NAME!r}")
    return name


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    data = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _now() -> datetime.datetime:
    return datetime.datetime.now(datetime.UTC)


def init_lab(lab: Path, organisation: str = "tether lab") -> Path:
    """Make the lab's CA in ``lab``; returns the CA certificate. Refuses to replace one."""
    lab.mkdir(parents=True, exist_ok=True)
    cert_path = lab / f"{CA_NAME}.pem"
    if cert_path.exists():
        raise ValueError(f"{cert_path} exists: this lab has its CA already")
    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name(
        [
            x509.NameAttribute(NameOID.ORGANIZATION_NAME, organisation),
            x509.NameAttribute(NameOID.COMMON_NAME, f"{organisation} CA"),
        ]
    )
    now = _now()
    cert = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=CA_DAYS))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                key_cert_sign=True,
                crl_sign=True,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .sign(key, hashes.SHA256())
    )
    _write_key(lab / f"{CA_NAME}.key", key)
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return cert_path


def issue(lab: Path, name: str, hosts: Sequence[str] = ()) -> Identity:
    """A certificate for ``name`` signed by the lab's CA, good as a TLS server and client;
    ``hosts`` (names or addresses) are the places a daemon is reached at."""
    check_name(name)
    try:
        ca_key = serialization.load_pem_private_key((lab / f"{CA_NAME}.key").read_bytes(), None)
        ca_cert = x509.load_pem_x509_certificate((lab / f"{CA_NAME}.pem").read_bytes())
    except FileNotFoundError:
        raise ValueError(f"{lab} has no CA: run `tether certs init --lab {lab}` first") from None
    assert isinstance(ca_key, ec.EllipticCurvePrivateKey)
    key = ec.generate_private_key(ec.SECP256R1())
    names: list[x509.GeneralName] = [x509.DNSName(name)]
    for host in hosts:
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            names.append(x509.DNSName(host))
    now = _now()
    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
        .issuer_name(ca_cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=IDENTITY_DAYS))
        .add_extension(x509.SubjectAlternativeName(names), critical=False)
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(
            x509.ExtendedKeyUsage(
                [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
            ),
            critical=False,
        )
        .sign(ca_key, hashes.SHA256())
    )
    _write_key(lab / f"{name}.key", key)
    (lab / f"{name}.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return identity(lab, name)

"""How a command reaches the daemon: the ``--tls NAME`` and ``--lab DIR`` flags every networked
command shares (mutual TLS with an identity of the lab, docs/security.md), and the daemon at
``--connect`` or a sim daemon of the command's own."""

from __future__ import annotations

import argparse
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from controller.client import TetherClient
from controller.security.certs import default_lab, identity
from controller.transport import TlsSettings, TransportConfig


def add_tls_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("mutual TLS")
    group.add_argument(
        "--tls",
        metavar="NAME",
        help="talk over tls/ endpoints as this identity of the lab (tether certs issue NAME)",
    )
    group.add_argument(
        "--lab", type=Path, help="the lab's folder of certificates (~/.config/tether/lab)"
    )


def tls_settings(args: argparse.Namespace) -> TlsSettings | None:
    """This side's TLS identity, if ``--tls`` names one."""
    if getattr(args, "tls", None) is None:
        return None
    found = identity(args.lab or default_lab(), args.tls)
    return TlsSettings(found.ca, found.certificate, found.key)


def client_transport(args: argparse.Namespace) -> TransportConfig:
    """How a client command reaches the daemon: ``--connect`` (default: loopback), ``--tls``."""
    connect = (args.connect,) if args.connect else ()
    return TransportConfig(connect=connect, tls=tls_settings(args))


@contextmanager
def daemon_client(args: argparse.Namespace, own_daemon: Sequence[str]) -> Iterator[TetherClient]:
    """A client of the daemon at ``--connect`` (with ``--tls``), or, without ``--connect``, of
    a daemon of this command's own, started with ``own_daemon`` and stopped afterwards."""
    from tether.daemon_process import DaemonProcess

    daemon = None if args.connect else DaemonProcess(own_daemon).start()
    try:
        transport = client_transport(args) if daemon is None else daemon.transport
        with TetherClient(transport=transport) as client:
            yield client
    finally:
        if daemon is not None:
            daemon.stop()

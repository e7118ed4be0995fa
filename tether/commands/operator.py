"""``tether operator done [--connect ENDPOINT]``: tell the daemon the operator did what it
asked (``srv/world/reset``: put the mechanism back at its start by hand)."""

from __future__ import annotations

import argparse

from tether.commands.connection import add_tls_arguments


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("operator", help="answer the daemon's requests to the operator")
    actions = parser.add_subparsers(dest="operator_command", metavar="{done}", required=True)
    done = actions.add_parser("done", help="the mechanism is back at its start")
    done.add_argument("--connect", metavar="ENDPOINT", help="the daemon's zenoh endpoint")
    add_tls_arguments(done)
    done.set_defaults(run=run_done)


def run_done(args: argparse.Namespace) -> int:
    from controller.client import TetherClient
    from controller.protocol import tether_pb2 as pb
    from tether.commands.connection import client_transport

    transport = client_transport(args)
    with TetherClient(transport=transport, name="operator") as client:
        reply = client.call("operator/done", pb.OperatorDoneRequest(), pb.OperatorDoneReply)
    print("the daemon goes on" if reply.was_asked else "the daemon was not waiting for you")
    return 0

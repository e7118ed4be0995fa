"""``tether certs init|issue|list``: a lab's certificate authority, identities and rights, for
mutual TLS and zenoh's access control (docs/security.md)."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("certs", help="the lab's CA, identities and their rights (mTLS)")
    parser.add_argument(
        "--lab", type=Path, help="the lab's folder of certificates (~/.config/tether/lab)"
    )
    actions = parser.add_subparsers(
        dest="certs_command", metavar="{init,issue,list}", required=True
    )
    init = actions.add_parser("init", help="make the lab's certificate authority")
    init.add_argument("--organisation", default="tether lab", help="the CA's organisation name")
    init.set_defaults(run=run_init)
    issue = actions.add_parser("issue", help="a certificate for a daemon or a client")
    issue.add_argument("name", help="the identity (the certificate's common name)")
    issue.add_argument(
        "--host",
        action="append",
        default=[],
        help="a daemon's host name or address, as clients connect to it (repeatable)",
    )
    issue.add_argument(
        "--right",
        action="append",
        choices=["observe", "command"],
        default=[],
        help="what a client may do (repeatable); every listed identity may stop the robot",
    )
    issue.set_defaults(run=run_issue)
    listing = actions.add_parser("list", help="the identities and their rights")
    listing.set_defaults(run=run_list)


def _lab(args: argparse.Namespace) -> Path:
    from controller.security.certs import default_lab

    return Path(args.lab or default_lab())


def run_init(args: argparse.Namespace) -> int:
    from controller.security.certs import init_lab

    print(f"wrote {init_lab(_lab(args), args.organisation)} (keep ca.key private)")
    return 0


def run_issue(args: argparse.Namespace) -> int:
    from controller.security.access import grant
    from controller.security.certs import issue

    lab = _lab(args)
    found = issue(lab, args.name, args.host)
    if args.right:
        grant(lab, args.name, args.right)
    print(f"wrote {found.certificate} and {found.key}")
    if args.right:
        print(f"{args.name} may {' and '.join(sorted(set(args.right)))} (and stop)")
    print(f"copy them with {found.ca} to the host of {args.name}; use them with --tls {args.name}")
    return 0


def run_list(args: argparse.Namespace) -> int:
    from controller.security.access import load_access

    for name, rights in sorted(load_access(_lab(args)).items()):
        print(f"{name}: {', '.join(sorted(rights)) or 'stop only'}")
    return 0

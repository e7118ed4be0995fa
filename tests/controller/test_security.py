"""A lab's certificates and access list (``tether certs``), and the access-control rules the
daemon's zenoh session gets from them."""

from __future__ import annotations

from pathlib import Path

import pytest
from cryptography import x509

from controller.security.access import acl_config, load_access
from tether.cli import main


def test_a_lab_is_made_and_its_identities_listed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lab = ["--lab", str(tmp_path)]
    assert main(["certs", *lab, "init"]) == 0
    assert main(["certs", *lab, "init"]) == 2  # a lab has one CA
    assert "has its CA already" in capsys.readouterr().err
    assert main(["certs", *lab, "issue", "robot-pc", "--host", "192.168.1.10"]) == 0
    assert main(["certs", *lab, "issue", "alice", "--right", "command"]) == 0
    assert main(["certs", *lab, "issue", "bob", "--right", "observe"]) == 0
    capsys.readouterr()
    assert main(["certs", *lab, "list"]) == 0
    assert capsys.readouterr().out.splitlines() == ["alice: command", "bob: observe"]
    cert = x509.load_pem_x509_certificate((tmp_path / "robot-pc.pem").read_bytes())
    assert cert.subject.get_attributes_for_oid(x509.NameOID.COMMON_NAME)[0].value == "robot-pc"
    san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert "192.168.1.10" in [str(ip) for ip in san.get_values_for_type(x509.IPAddress)]
    assert (tmp_path / "alice.key").stat().st_mode & 0o077 == 0  # the owner's only
    assert main(["certs", *lab, "issue", "../evil"]) == 2


def test_rights_become_rules_that_deny_by_default(tmp_path: Path) -> None:
    (tmp_path / "access.toml").write_text('[identities]\nalice = ["command"]\nbob = []\n')
    rules = acl_config("tether/panda", load_access(tmp_path))
    assert rules["enabled"] and rules["default_permission"] == "deny"
    policies = {p["id"]: set(p["rules"]) for p in rules["policies"]}
    assert "command/alice" in policies["alice"] and "command/bob" not in policies["bob"]
    assert "stop/bob" in policies["bob"] and "read/bob" not in policies["bob"]  # may stop only
    # Each identity's rules name keys that end in its own name: the daemon reads who asks
    # from the key (docs/security.md, "Who is who").
    keys = {r["id"]: r["key_exprs"] for r in rules["rules"]}
    assert keys["command/alice"] == ["tether/panda/cmd/twist/alice", "tether/panda/srv/**/alice"]
    assert keys["stop/bob"] == ["tether/panda/cmd/stop", "tether/panda/srv/stop/bob"]
    assert "tether/panda/srv/info/alice" in keys["read/alice"]
    (tmp_path / "access.toml").write_text('[identities]\nalice = ["root"]\n')
    with pytest.raises(ValueError, match="rights are a list of observe, command"):
        load_access(tmp_path)

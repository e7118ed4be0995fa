"""The layering of docs/architecture.md: policies never see the simulator; drivers use nothing of ours."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OURS = {"drivers", "sim", "controller", "learning", "vision", "experiments", "tether"}
ALLOWED = {
    "drivers": {"drivers"},
    "sim": {"sim", "drivers"},
    "controller": {"controller", "drivers"},
    "learning": {"learning", "controller", "drivers"},
    "vision": {"vision", "controller", "drivers"},
}


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
        elif isinstance(node, ast.Call) and getattr(
            node.func, "attr", getattr(node.func, "id", "")
        ) in {"import_module", "__import__"}:
            for arg in node.args:
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                    found.add(arg.value.split(".")[0])
    return found & OURS


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_imports_only_its_allowed_layers(package: str) -> None:
    offenders = {
        str(path.relative_to(ROOT)): sorted(imported_packages(path) - ALLOWED[package])
        for path in (ROOT / package).rglob("*.py")
    }
    offenders = {k: v for k, v in offenders.items() if v}
    assert not offenders, f"{package}/ imports layers it must not: {offenders}"


def test_the_check_catches_a_sim_import(tmp_path: Path) -> None:
    bad = tmp_path / "policy.py"
    bad.write_text(
        "from sim.world import SimWorld\nimport importlib\nimportlib.import_module('sim.scenes')\n"
    )
    assert imported_packages(bad) == {"sim"}


SIM_ONLY = ("ground_truth", "sim_ground_truth", "srv/sim/")


@pytest.mark.parametrize("package", ["controller", "learning", "vision"])
def test_policies_never_read_sim_ground_truth(package: str) -> None:
    """Only experiments (and the daemon's service that serves them) may ask the simulator for
    ground truth: a policy sees what a real robot sees."""
    allowed = {"controller/client.py", "controller/daemon/services.py"}
    offenders = []
    for path in (ROOT / package).rglob("*.py"):
        rel = str(path.relative_to(ROOT))
        if rel in allowed:
            continue
        text = path.read_text()
        offenders += [f"{rel}: {word}" for word in SIM_ONLY if word in text]
    assert not offenders, offenders

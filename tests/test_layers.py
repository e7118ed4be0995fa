"""The layering of docs/architecture.md: policies never see the simulator; drivers use nothing
of ours."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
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


#: The sim's plug-ins are the glue between the sim and the daemon and client: the one part of
#: sim/ that may import controller/.
GLUE = {"sim/plugin": {"sim", "drivers", "controller"}}


def allowed_for(path: Path, package: str) -> set[str]:
    rel = path.relative_to(ROOT).as_posix()
    for prefix, allowed in GLUE.items():
        if rel.startswith(prefix + "/"):
            return allowed
    return ALLOWED[package]


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_imports_only_its_allowed_layers(package: str) -> None:
    offenders = {
        str(path.relative_to(ROOT)): sorted(imported_packages(path) - allowed_for(path, package))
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


#: Words of the sim that the core and the policies never say in code (names, and strings that
#: are not docstrings): its keys and services, its client extension and plug-in, ground truth.
SIM_WORDS = re.compile(r"sim/|\bsim\b|\bsim_|_sim\b|Sim[A-Z]|(?i:simulat|ground_truth)")
#: And the sim's own options, which the daemon's core leaves to the sim's plug-in. Foxglove's
#: 3-D scene-graph messages (SceneUpdate, SceneEntity: the robot description) are no sim scene.
SIM_OPTIONS = re.compile(r"(?i:scene)(?!Update|Entity)|(?i:demonstrator)|\bpace\b")
VOCABULARY = {
    "controller": re.compile(f"{SIM_WORDS.pattern}|{SIM_OPTIONS.pattern}"),
    "learning": SIM_WORDS,
    "vision": SIM_WORDS,
}


def code_words(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every name and every string in ``path`` that is not a docstring."""
    tree = ast.parse(path.read_text(), filename=str(path))
    docstrings = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    words: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            if id(node) not in docstrings:
                words.append((node.lineno, node.value))
        elif isinstance(node, ast.Name):
            words.append((node.lineno, node.id))
        elif isinstance(node, ast.Attribute):
            words.append((node.lineno, node.attr))
        elif isinstance(node, ast.FunctionDef | ast.ClassDef | ast.AsyncFunctionDef):
            words.append((node.lineno, node.name))
        elif isinstance(node, ast.arg):
            words.append((node.lineno, node.arg))
        elif isinstance(node, ast.keyword) and node.arg:
            words.append((node.value.lineno, node.arg))
        elif isinstance(node, ast.alias):
            words.append((getattr(node, "lineno", 0), node.asname or node.name))
    return words


@pytest.mark.parametrize("package", sorted(VOCABULARY))
def test_the_core_and_the_policies_know_no_sim_words(package: str) -> None:
    """The sim is a plug-in: the daemon, its services, the loop, the generic client and the
    policies never name a sim key, service or client method in their code (and so never ask
    the simulator for ground truth: a policy sees what a real robot sees); the core does not
    even name the sim's options."""
    offenders = [
        f"{path.relative_to(ROOT)}:{line}: {text!r}"
        for path in (ROOT / package).rglob("*.py")
        if not path.name.endswith("_pb2.py")
        for line, text in code_words(path)
        if VOCABULARY[package].search(text)
    ]
    assert not offenders, "\n".join(offenders)


def test_the_vocabulary_check_catches_a_sim_word(tmp_path: Path) -> None:
    bad = tmp_path / "policy.py"
    bad.write_text(
        '"""A docstring may say sim/reset."""\n'
        'client.call("sim/reset", r, t)\ntruth = ext.ground_truth()\nopen_world(pace="fast")\n'
    )
    found = [text for _, text in code_words(bad) if VOCABULARY["controller"].search(text)]
    assert found == ["sim/reset", "ground_truth", "pace"]


def test_the_cli_starts_without_the_vision_extra() -> None:
    """torch, torchvision and OpenCV come with the vision extra only (the main job's set-up
    installs it; a robot PC running only the daemon need not), so nothing but a vision
    command's own run may import them."""
    blocked = "import sys\nfor m in ('torch', 'torchvision', 'cv2'):\n    sys.modules[m] = None\n"
    run = blocked + "from tether.cli import main\nraise SystemExit(main(['--help']))\n"
    done = subprocess.run([sys.executable, "-c", run], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr[-2000:]

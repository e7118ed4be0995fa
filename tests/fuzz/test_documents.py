"""Every document reader, fuzzed: policies, skill descriptions, mechanism specs, robot.toml
and the daemon's config file. Documents derived from valid ones (keys dropped, values of the
wrong type, out of range, NaN, unknown keys) and files cut or with bytes flipped either load
or raise the one error type of documents, ``SpecError`` (``ConfigError`` and the others are
subclasses), with the field path and the file (docs/architecture.md, "Untrusted input");
never another exception."""

from __future__ import annotations

import copy
import json
import math
import tempfile
import tomllib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from controller.daemon.config_file import load_daemon_file
from controller.daemon.skills import build_skill
from drivers.config import load_hardware_config
from drivers.spec_error import SpecError
from learning.ece import Ece
from learning.policy import Policy, load_policy, policy_from_json
from sim.mechanisms.spec import SPECS_DIR, load_spec
from tests.fuzz.strategies import mutated

FUZZ = settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
ROOT = Path(__file__).resolve().parents[2]
Q = [0.0, 0.0, 0.0, 1.0]


def _policy() -> dict[str, Any]:
    eces = [
        Ece(np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, -1.0])),
        Ece(np.array([1.0, 0.0, 0.0]), np.zeros(3)),
    ]
    return Policy(eces, source={"scene": "latch_lock_1"}).to_json()


#: One valid description of each built-in skill, with most of its keys given.
SKILLS: dict[str, dict[str, Any]] = {
    "hold_at_pose": {
        "type": "hold_at_pose",
        "id": "hold",
        "timeout_s": 3.0,
        "max_force_n": 12.0,
        "params": {
            "offset_m": [0.0, 0.0, 0.01],
            "rpy_rad": [math.pi, 0.0, 0.0],
            "stiffness_n_per_m": 400.0,
            "duration_s": 1.0,
            "max_deviation_m": 0.1,
        },
    },
    "move_to_pose": {
        "type": "move_to_pose",
        "params": {
            "position_m": [0.5, 0.0, 0.3],
            "quaternion_xyzw": [1.0, 0.0, 0.0, 0.0],
            "max_speed_m_per_s": 0.1,
            "position_tolerance_m": 0.002,
            "damping_ratio": 1.0,
        },
    },
    "track_trajectory": {
        "type": "track_trajectory",
        "params": {
            "times_s": [0.0, 0.5, 1.0],
            "positions": [[0.4, 0.0, 0.4], [0.41, 0.0, 0.4], [0.42, 0.0, 0.4]],
            "quaternions": [Q, Q, Q],
            "wrenches": [[0.0] * 6, [0.0, 0.0, -1.0, 0.0, 0.0, 0.0], [0.0] * 6],
            "hold_s": 0.5,
        },
    },
    "ece": {"type": "ece", "params": {"motion": [1.0, 0.0, 0.0], "seed": 1}},
    "hybrid_automaton": {
        "type": "hybrid_automaton",
        "timeout_s": 20.0,
        "params": {**_policy(), "seed": 2},
    },
}


def _refused(error: SpecError, source: Path | None = None) -> None:
    """The one error of documents: a field path (empty: the document as a whole), a reason,
    and the file it came from."""
    assert isinstance(error.field, str) and error.reason, repr(error)
    if source is not None:
        assert Path(str(error.source)) == source and str(source) in str(error)


@pytest.fixture(scope="module")
def folder() -> Iterator[Path]:
    with tempfile.TemporaryDirectory() as tmp:
        yield Path(tmp)


def _toml(doc: Any) -> str:
    """``doc`` as TOML; documents TOML cannot hold (a None) are not drawn."""
    try:
        return tomli_w.dumps(doc)
    except (TypeError, ValueError):
        assume(False)
        raise


@st.composite
def damaged_bytes(draw: st.DrawFn, text: str) -> bytes:
    """``text`` as a file cut short, with bytes flipped, or with junk inserted."""
    data = text.encode()
    how = draw(st.sampled_from(["cut", "flip", "insert"]))
    if how == "cut":
        return data[: draw(st.integers(0, len(data)))]
    raw = bytearray(data)
    at = draw(st.integers(0, len(raw) - 1))
    if how == "flip":
        for _ in range(draw(st.integers(1, 4))):
            raw[draw(st.integers(0, len(raw) - 1))] ^= draw(st.integers(1, 255))
        return bytes(raw)
    junk = draw(st.sampled_from([b"\xff\xfe", b"[[[[", b"= =", b"\x00", b'"', b"{" * 3000]))
    return bytes(raw[:at] + junk + raw[at:])


# -- policies -----------------------------------------------------------------------------------


@FUZZ
@given(mutated(_policy()))
def test_a_mutated_policy_loads_or_names_its_field(doc: Any) -> None:
    try:
        policy = policy_from_json(doc)
    except SpecError as error:
        _refused(error)
        return
    assert policy.eces


@FUZZ
@given(
    st.one_of(
        mutated(_policy()).map(lambda d: json.dumps(d).encode()),
        damaged_bytes(json.dumps(_policy(), indent=1)),
        st.sampled_from([b"[" * 100_000, b'{"eces": ' * 5000, b"", b"null", b"1e999"]),
    )
)
def test_a_damaged_policy_file_names_the_file(folder: Path, data: bytes) -> None:
    path = folder / "policy.json"
    path.write_bytes(data)
    try:
        load_policy(path)
    except SpecError as error:
        _refused(error, path)


# -- skill descriptions -------------------------------------------------------------------------


@pytest.mark.parametrize("skill", sorted(SKILLS))
@settings(FUZZ, max_examples=100)
@given(data=st.data())
def test_a_mutated_skill_builds_or_names_its_field(skill: str, data: st.DataObject) -> None:
    doc = data.draw(mutated(SKILLS[skill]))
    try:
        build_skill(doc)
    except SpecError as error:
        _refused(error)


def test_the_valid_skills_build() -> None:
    for doc in SKILLS.values():
        build_skill(doc)


# -- mechanism specs ----------------------------------------------------------------------------

SPECS = {path.stem: tomllib.loads(path.read_text()) for path in sorted(SPECS_DIR.glob("*.toml"))}


def _load_and_build(path: Path) -> None:
    spec = load_spec(path)
    spec.build()


@pytest.mark.parametrize("name", ["latch_lock_1", "drawer_handle_1", "chain_lock_1", "cabinet"])
@settings(FUZZ, max_examples=80)
@given(data=st.data())
def test_a_mutated_mechanism_spec_loads_or_names_its_field(
    folder: Path, name: str, data: st.DataObject
) -> None:
    text = _toml(data.draw(mutated(SPECS[name])))
    path = folder / f"{name}.toml"
    path.write_text(text)
    try:
        _load_and_build(path)
    except SpecError as error:
        _refused(error, path)


@FUZZ
@given(st.sampled_from(sorted(SPECS)).flatmap(lambda n: damaged_bytes(tomli_w.dumps(SPECS[n]))))
def test_a_damaged_mechanism_spec_file_names_the_file(folder: Path, data: bytes) -> None:
    path = folder / "damaged.toml"
    path.write_bytes(data)
    try:
        _load_and_build(path)
    except SpecError as error:
        _refused(error, path)


# -- robot.toml and the daemon's config file ----------------------------------------------------

EXAMPLE = (ROOT / "config" / "robot.example.toml").read_text()
SIM_ROBOT = {"robot": "panda", "arm": {"backend": "sim", "scene": "empty"}}
DAEMON_FILE = {
    "backend": {"name": "sim", "camera": False, "options": {"scene": "latch_lock_1"}},
    "safety": {"max_force_n": 55.0, "workspace_upper_m": [0.8, 0.5, 0.7]},
    "loop": {"state_decimation": 10, "default_deadline_ms": 50.0, "realtime_priority": 0},
    "recording": {"dir": "recordings"},
    "transport": {"listen": ["tcp/127.0.0.1:17447"], "multicast_scouting": False},
}


def _check_file(folder: Path, name: str, data: bytes, load: Callable[[Path], object]) -> None:
    path = folder / name
    path.write_bytes(data)
    try:
        load(path)
    except SpecError as error:
        _refused(error, path)


#: robot.toml builds its devices (without touching hardware): slower, so fewer examples.
ROBOT_FUZZ = settings(FUZZ, max_examples=60)


@ROBOT_FUZZ
@given(st.one_of(mutated(tomllib.loads(EXAMPLE)), mutated(SIM_ROBOT)).map(_toml))
def test_a_mutated_robot_toml_loads_or_names_its_field(folder: Path, text: str) -> None:
    _check_file(folder, "robot.toml", text.encode(), load_hardware_config)


@ROBOT_FUZZ
@given(damaged_bytes(EXAMPLE))
def test_a_damaged_robot_toml_names_the_file(folder: Path, data: bytes) -> None:
    _check_file(folder, "robot.toml", data, load_hardware_config)


@FUZZ
@given(mutated(DAEMON_FILE).map(_toml))
def test_a_mutated_daemon_file_loads_or_names_its_field(folder: Path, text: str) -> None:
    _check_file(folder, "daemon.toml", text.encode(), load_daemon_file)


@FUZZ
@given(damaged_bytes(_toml(DAEMON_FILE)))
def test_a_damaged_daemon_file_names_the_file(folder: Path, data: bytes) -> None:
    _check_file(folder, "daemon.toml", data, load_daemon_file)


# -- what the fuzzing found, kept as plain cases ------------------------------------------------


def test_a_trajectory_of_absurd_length_is_refused_before_it_is_resampled() -> None:
    """times_s [0, 1e6] asked the daemon for 7.45 GiB of samples (a MemoryError, or worse)."""
    doc = copy.deepcopy(SKILLS["track_trajectory"])
    doc["params"]["times_s"] = [0.0, 0.5, 1e6]
    with pytest.raises(SpecError) as refused:
        build_skill(doc)
    assert refused.value.field == "params.times_s" and "at most 300 s" in refused.value.reason


def test_a_policy_nested_too_deeply_names_the_file(folder: Path) -> None:
    """It raised RecursionError."""
    path = folder / "nested.json"
    path.write_text("[" * 100_000)
    with pytest.raises(SpecError) as refused:
        load_policy(path)
    _refused(refused.value, path)


def test_a_mechanism_spec_that_is_not_utf8_names_the_file(folder: Path) -> None:
    """It raised UnicodeDecodeError."""
    path = folder / "latin1.toml"
    path.write_bytes('type = "latch_lock"\ndescription = "Schlo\xdf"\n'.encode("latin-1"))
    with pytest.raises(SpecError) as refused:
        load_spec(path)
    _refused(refused.value, path)
    assert "UTF-8" in refused.value.reason

"""The daemon's config file: one TOML for devices, safety, loop, recording and transport; the
command line over the file over the defaults; every bad value named with its file."""

from __future__ import annotations

from pathlib import Path

import pytest

from controller.daemon.config_file import Overrides, build_daemon_config, load_daemon_file
from controller.daemon.devices import open_devices
from drivers.config import ConfigError

ROOT = Path(__file__).resolve().parents[2]

SIM_FILE = """
[backend]
name = "sim"
camera = false
[backend.options]
scene = "latch_lock_1"
pace = "fast"

[safety]
max_force_n = 55.0
workspace_upper_m = [0.8, 0.5, 0.7]

[loop]
state_decimation = 10
default_deadline_ms = 50.0

[recording]
dir = "recordings"

[transport]
listen = ["tcp/127.0.0.1:17447"]
multicast_scouting = false
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "daemon.toml"
    path.write_text(text)
    return path


def test_a_file_configures_the_daemon_and_flags_win(tmp_path: Path) -> None:
    file = load_daemon_file(_write(tmp_path, SIM_FILE))
    config = build_daemon_config(file, Overrides(), default_backend="mock")
    assert config.devices.backend == "sim" and not config.devices.camera
    assert config.devices.options == {"scene": "latch_lock_1", "pace": "fast"}
    assert config.safety.max_force_n == 55.0
    assert config.safety.workspace.upper_m == (0.8, 0.5, 0.7)
    assert config.state_decimation == 10 and config.default_deadline_s == pytest.approx(0.05)
    assert config.record_dir == (tmp_path / "recordings").resolve()  # relative to the file
    assert config.transport.listen == ("tcp/127.0.0.1:17447",)
    flags = Overrides(
        max_force_n=30.0,
        state_decimation=1,
        options={"pace": "realtime"},
        record_dir=tmp_path / "elsewhere",
    )
    overridden = build_daemon_config(file, flags, default_backend="mock")
    assert overridden.safety.max_force_n == 30.0 and overridden.state_decimation == 1
    assert overridden.devices.options == {"scene": "latch_lock_1", "pace": "realtime"}
    assert overridden.record_dir == (tmp_path / "elsewhere").resolve()
    assert overridden.safety.workspace.upper_m == (0.8, 0.5, 0.7)  # not overridden: the file's


def test_without_a_file_the_defaults_hold() -> None:
    config = build_daemon_config(None, Overrides(), default_backend="mock")
    assert config.devices.backend == "mock" and config.safety.max_force_n == 40.0
    assert config.state_decimation == 1 and config.default_deadline_s == pytest.approx(0.1)


def test_the_example_robot_toml_is_a_daemon_file() -> None:
    file = load_daemon_file(ROOT / "config" / "robot.example.toml")
    config = build_daemon_config(file, Overrides(), default_backend="mock")
    assert file.has_devices and config.devices.hardware_config == file.path


def test_a_mock_daemon_opens_from_a_file(tmp_path: Path) -> None:
    path = _write(tmp_path, '[backend]\nname = "mock"\n')
    config = build_daemon_config(load_daemon_file(path), Overrides(), default_backend="sim")
    devices = open_devices(config.devices, config.robot)
    try:
        assert devices.backends["arm"] == "mock"
    finally:
        devices.close()


@pytest.mark.parametrize(
    ("text", "field", "reason"),
    [
        ("[loop]\ntypo = 1\n[backend]\nname = 'mock'\n", "loop.typo", "unknown"),
        ("[loop]\nstate_decimation = 0\n[backend]\nname = 'mock'\n", "loop.state_decimation", ""),
        ("[safety]\nmax_force_n = 1e9\n[backend]\nname = 'mock'\n", "safety.max_force_n", ""),
        ("[safety]\nworkspace_lower_m = [0, 0]\n[backend]\nname = 'mock'\n", "safety.", ""),
        ("[transport]\nlisten = 'x'\n[backend]\nname = 'mock'\n", "transport.listen", ""),
        ("[loop]\nstate_decimation = 1\n", "backend", "no devices"),
        ("[backend]\nname = 'mock'\n[arm]\nbackend = 'mock'\n", "backend", "not both"),
        ("[backend\n", "", "not valid TOML"),
    ],
)
def test_a_bad_file_is_named_with_its_field(
    tmp_path: Path, text: str, field: str, reason: str
) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as error:
        load_daemon_file(path)
    assert error.value.field.startswith(field), error.value
    assert reason in str(error.value) and str(path) in str(error.value)


def test_the_command_lease_lapse_is_configured_and_checked(tmp_path: Path) -> None:
    default = build_daemon_config(None, Overrides(), default_backend="mock")
    assert default.lease_lapse_s == pytest.approx(0.5)
    text = '[backend]\nname = "mock"\n[control]\nlease_lapse_ms = 1500.0\n'
    file = load_daemon_file(_write(tmp_path, text))
    assert build_daemon_config(file, Overrides(), "mock").lease_lapse_s == pytest.approx(1.5)
    with pytest.raises(ConfigError, match=r"control\.lease_lapse_ms"):
        load_daemon_file(_write(tmp_path, text.replace("1500.0", "10.0")))

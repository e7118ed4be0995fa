"""robot.toml: loading, the example for the papers' rig, and errors that name the bad field."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drivers.ati.netft import NetFtSensor
from drivers.config import (
    ConfigError,
    check_transform,
    load_hardware_config,
    parse_hardware_config,
    transform_from,
)
from drivers.franka.arm import FrankaArm
from drivers.realsense.camera import RealSenseCamera

EXAMPLE = Path(__file__).resolve().parents[2] / "config" / "robot.example.toml"


def test_the_example_for_the_papers_rig_loads_and_builds_every_device() -> None:
    config = load_hardware_config(EXAMPLE)
    assert config.robot == "panda"
    assert {k: d.backend for k, d in config.devices.items()} == {
        "arm": "franka",
        "gripper": "franka",
        "force_torque": "netft",
        "camera": "realsense",
    }
    arm = config.create("arm")
    assert isinstance(arm, FrankaArm) and arm.robot_ip == "172.16.0.2" and not arm.is_connected
    sensor = config.create("force_torque")
    assert isinstance(sensor, NetFtSensor) and sensor.rate_hz == 1000.0
    assert sensor.flange_to_sensor[2, 3] == pytest.approx(0.018)
    assert isinstance(config.create("camera"), RealSenseCamera)


def test_a_sim_configuration_needs_no_hardware_packages() -> None:
    config = parse_hardware_config({"arm": {"backend": "mock"}, "camera": {"backend": "mock"}})
    assert set(config.devices) == {"arm", "camera"}
    with pytest.raises(ConfigError, match="gripper: not configured"):
        config.device("gripper")


@pytest.mark.parametrize(
    ("data", "field", "says"),
    [
        ({"robots": "x"}, "robots", "unknown section"),
        ({"robot": "my robot"}, "robot", "letters, digits"),
        ({"arm": "franka"}, "arm", "expected a table"),
        ({"arm": {"robot_ip": "1.2.3.4"}}, "arm.backend", "missing"),
        ({"arm": {"backend": "frank"}}, "arm.backend", "available: franka"),
        (
            {"force_torque": {"backend": "netft", "cuonts_per_force": 1}},
            "force_torque.cuonts_per_force",
            "valid: ",
        ),
        (
            {"force_torque": {"backend": "netft", "port": 70000}},
            "force_torque.port",
            "outside [1, 65535]",
        ),
        (
            {"force_torque": {"backend": "ati_can", "base_id": 200}},
            "force_torque.base_id",
            "outside",
        ),
        ({"arm": {"backend": "franka", "robot_ip": 172}}, "arm.robot_ip", "IP address"),
        ({"camera": {"backend": "realsense", "fps": 31}}, "camera.fps", "not a D435i rate"),
        (
            {"force_torque": {"backend": "netft", "flange_to_sensor": {"translation_m": [0, 0]}}},
            "force_torque.flange_to_sensor.translation_m",
            "shape (3,)",
        ),
        (
            {"force_torque": {"backend": "netft", "flange_to_sensor": {"xyz": [0, 0, 0]}}},
            "force_torque.flange_to_sensor.xyz",
            "unknown key; valid: matrix, rpy_rad, translation_m",
        ),
    ],
)
def test_errors_name_the_bad_field(data: dict[str, object], field: str, says: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_hardware_config(data)
    assert info.value.field == field
    assert says in info.value.reason


def test_a_file_that_is_not_toml_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text("[arm\nbackend = 'franka'\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_hardware_config(path)
    with pytest.raises(ConfigError, match="cannot read"):
        load_hardware_config(tmp_path / "missing.toml")


def test_transforms_from_rpy_are_rotations_in_zyx_order() -> None:
    t = transform_from([0.1, 0.2, 0.3], [0.0, 0.0, math.pi / 2])
    assert np.allclose(t[:3, :3] @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    assert np.allclose(t[:3, 3], [0.1, 0.2, 0.3])
    r = transform_from([0, 0, 0], [0.3, -0.4, 1.1])[:3, :3]
    rx = transform_from([0, 0, 0], [0.3, 0, 0])[:3, :3]
    ry = transform_from([0, 0, 0], [0, -0.4, 0])[:3, :3]
    rz = transform_from([0, 0, 0], [0, 0, 1.1])[:3, :3]
    assert np.allclose(r, rz @ ry @ rx)


def test_a_matrix_must_be_rigid() -> None:
    good = transform_from([0, 0, 0.1], [0.1, 0.2, 0.3])
    assert np.array_equal(check_transform("t", {"matrix": good.tolist()}), good)
    scaled = good.copy()
    scaled[:3, :3] *= 2.0
    with pytest.raises(ConfigError, match="not a rotation"):
        check_transform("t", scaled)
    bottom = good.copy()
    bottom[3, 0] = 1.0
    with pytest.raises(ConfigError, match="last row"):
        check_transform("t", bottom)

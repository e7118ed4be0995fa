"""Daemon set-up without running it: zenoh configs, device choice (by name or robot.toml)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from controller.daemon.config import DaemonConfig, DeviceChoice
from controller.daemon.devices import open_devices
from controller.daemon.plugins import DaemonPlugin, load_plugin
from controller.transport import DEFAULT_ENDPOINT, ENDPOINT_ENV, TransportConfig


def _get(config: object, key: str) -> object:
    return json.loads(config.get_json(key))  # type: ignore[attr-defined]


def test_by_default_the_daemon_listens_and_clients_connect_on_loopback(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv(ENDPOINT_ENV, raising=False)
    daemon = TransportConfig().zenoh_config("daemon")
    client = TransportConfig().zenoh_config("client")
    assert _get(daemon, "mode") == "peer"
    assert _get(daemon, "listen/endpoints") == [DEFAULT_ENDPOINT]
    assert _get(client, "connect/endpoints") == [DEFAULT_ENDPOINT]
    assert _get(client, "listen/endpoints") == []  # a client listened on every interface
    for config in (daemon, client):
        assert _get(config, "scouting/multicast/enabled") is False
        assert _get(config, "scouting/gossip/enabled") is False


def test_flags_and_files_move_the_endpoints(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(ENDPOINT_ENV, "tcp/127.0.0.1:17999")
    assert _get(TransportConfig().zenoh_config("daemon"), "listen/endpoints") == [
        "tcp/127.0.0.1:17999"
    ]
    remote = TransportConfig(connect=("tcp/192.168.1.10:7447",), multicast_scouting=True)
    config = remote.zenoh_config("client")
    assert _get(config, "connect/endpoints") == ["tcp/192.168.1.10:7447"]
    assert _get(config, "scouting/multicast/enabled") is True
    path = tmp_path / "zenoh.json5"
    path.write_text('{mode: "client", connect: {endpoints: ["tcp/10.0.0.1:7447"]}}')
    from_file = TransportConfig.from_args(path).zenoh_config("client")
    assert _get(from_file, "mode") == "client"
    assert _get(from_file, "connect/endpoints") == ["tcp/10.0.0.1:7447"]
    with pytest.raises(ValueError, match=r"cannot read .*missing\.json5"):
        TransportConfig.from_args(tmp_path / "missing.json5")
    broken = tmp_path / "broken.json5"
    broken.write_text("{mode: ")
    with pytest.raises(ValueError, match=r"broken\.json5 is not JSON5"):
        TransportConfig.from_args(broken)


@pytest.mark.parametrize("role", ["daemon", "client"])
def test_a_config_file_keeps_the_safe_defaults_where_it_is_silent(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, role: str
) -> None:
    """A file that only sets, say, the connect endpoints used to bring zenoh's own defaults
    for everything else: multicast scouting on and listening on every interface."""
    monkeypatch.delenv(ENDPOINT_ENV, raising=False)
    path = tmp_path / "zenoh.json5"
    path.write_text('{connect: {endpoints: ["tcp/10.0.0.1:7447"]}}')
    config = TransportConfig.from_args(path).zenoh_config(role)
    assert _get(config, "mode") == "peer"
    assert _get(config, "scouting/multicast/enabled") is False
    assert _get(config, "scouting/gossip/enabled") is False
    assert _get(config, "listen/endpoints") == ([DEFAULT_ENDPOINT] if role == "daemon" else [])
    assert _get(config, "connect/endpoints") == ["tcp/10.0.0.1:7447"]
    # What the file says holds; the flag, when given, wins over the file.
    path.write_text("{scouting: {multicast: {enabled: true}}, listen: {endpoints: []}}")
    said = TransportConfig.from_args(path).zenoh_config(role)
    assert _get(said, "scouting/multicast/enabled") is True
    assert _get(said, "listen/endpoints") == []
    overridden = TransportConfig.from_args(path, multicast_scouting=False).zenoh_config(role)
    assert _get(overridden, "scouting/multicast/enabled") is False


def test_daemon_configs_are_validated() -> None:
    with pytest.raises(ValueError, match="robot"):
        DaemonConfig(robot="two words")
    with pytest.raises(ValueError, match="state_decimation"):
        DaemonConfig(state_decimation=0)


def test_a_backend_plug_in_checks_its_options() -> None:
    sim = load_plugin("sim")
    assert type(sim).__module__ == "sim.plugin.daemon" and sim.can_reset_world
    assert sim.check_options({"scene": "latch_lock_1", "seed": "3"})["seed"] == 3
    with pytest.raises(ValueError, match="pace"):
        sim.check_options({"pace": "slow"})
    with pytest.raises(ValueError, match=r"not flavour"):
        sim.check_options({"flavour": "x"})
    bare = load_plugin("mock")  # no plug-in: it adds nothing and takes no options
    assert type(bare) is DaemonPlugin and not bare.can_reset_world
    with pytest.raises(ValueError, match="takes none"):
        open_devices(DeviceChoice(backend="mock", options={"scene": "x"}), "panda", bare)


def test_a_backend_name_opens_every_kind_it_provides() -> None:
    devices = open_devices(DeviceChoice(backend="mock"), "panda")
    try:
        assert devices.backends == {
            "arm": "mock",
            "gripper": "mock",
            "force_torque": "mock",
            "camera": "mock",
        }
        assert devices.arm.is_connected and devices.arm.paced_by_caller
        assert devices.camera is not None and not devices.camera.is_connected  # its thread's job
    finally:
        devices.close()
    with pytest.raises(ValueError, match="no arm backend"):
        open_devices(DeviceChoice(backend="nonesuch"), "panda")


def test_a_robot_toml_names_a_backend_per_device(tmp_path: Path) -> None:
    pytest.importorskip("drivers.config")
    path = tmp_path / "robot.toml"
    path.write_text(
        'robot = "lab"\n\n[arm]\nbackend = "mock"\n\n[force_torque]\nbackend = "mock"\n'
    )
    devices = open_devices(DeviceChoice(hardware_config=path), "panda")
    try:
        assert devices.backends == {"arm": "mock", "force_torque": "mock"}
        assert devices.gripper is None and devices.robot == "lab"
    finally:
        devices.close()

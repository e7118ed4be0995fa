"""A scene reloaded while the sim camera's renderer is still starting: the camera renders the
model now loaded, not the one its renderer was started with."""

from __future__ import annotations

import numpy as np

from drivers.arm import ControlMode, TorqueCommand
from sim.appearance.look import AppearanceOptions
from sim.backends.arm import SimArm
from sim.backends.camera import SimCamera


def test_a_look_applied_while_the_renderer_starts_reaches_the_camera(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    with SimArm(world="camera-reload", scene="latch_lock_1", pace="fast", seed=0) as arm:
        camera = SimCamera(world="camera-reload", rate_hz=15)
        start = SimCamera._start_worker
        calls: list[int] = []

        def start_then_reload(self: SimCamera) -> None:
            start(self)
            if not calls:  # the daemon's first client asks for a look meanwhile
                arm.apply_appearance(AppearanceOptions(seed=3, distractors=2))
            calls.append(1)

        monkeypatch.setattr(SimCamera, "_start_worker", start_then_reload)
        with camera:
            assert camera._worker_model is arm.world.model  # restarted on the new model
            arm.start_control(ControlMode.TORQUE)
            for _ in range(200):  # steps post captures of the new model's qpos
                arm.read_once()
                arm.write_once(TorqueCommand(np.zeros(7)))
            arm.stop_control()
        assert len(calls) == 2

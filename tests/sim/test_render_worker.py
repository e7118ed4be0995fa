"""The render worker's death is the camera's to report: a worker killed in the middle of a
frame makes ``poll`` find nothing and ``alive`` false; it never raises into the physics step
(where it used to end the loop after a burst of internal errors)."""

from __future__ import annotations

import os
import signal
import time

from sim.render import RenderConfig, RenderWorker
from sim.rig.names import RigNames
from sim.world import SimWorld


def test_a_worker_killed_mid_frame_is_seen_dead_not_raised() -> None:
    world = SimWorld("empty", "fast", seed=0)
    worker = RenderWorker(world.model, RenderConfig(RigNames.CAMERA, 64, 48))
    try:
        d = world.data
        assert worker.request(0.0, d.qpos, d.mocap_pos, d.mocap_quat)  # busy from here
        pid = worker._process.pid
        assert pid is not None
        os.kill(pid, signal.SIGKILL)
        worker._process.join(5.0)
        assert worker.poll() is None
        assert not worker.alive
        assert not worker.request(0.001, d.qpos, d.mocap_pos, d.mocap_quat)
    finally:
        worker.close()


def test_the_renderer_and_its_threads_run_as_batch_tasks_that_do_not_preempt_the_loop() -> None:
    world = SimWorld("empty", "fast", seed=0)
    worker = RenderWorker(world.model, RenderConfig(RigNames.CAMERA, 64, 48))
    try:
        d = world.data
        assert worker.request(0.0, d.qpos, d.mocap_pos, d.mocap_quat)
        deadline = time.monotonic() + 10.0
        while worker.poll() is None:  # a frame rendered: llvmpipe's threads are up
            assert time.monotonic() < deadline, "no frame within 10 s"
        pid = worker._process.pid
        assert pid is not None
        threads = [int(tid) for tid in os.listdir(f"/proc/{pid}/task")]
        assert len(threads) > 1
        assert {os.sched_getscheduler(tid) for tid in threads} == {os.SCHED_BATCH}
        assert os.sched_getscheduler(0) == os.SCHED_OTHER  # this process is left as it was
    finally:
        worker.close()

"""The compiled kernels that a control tick meets first are compiled at import, for the
argument types a tick hands them: compiling on a robot's first tick (some 0.3 s on a fresh
checkout) would cost it a reflex. Checked in a process of its own with an empty numba cache,
as a fresh checkout has."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SCRIPT = """
import json
import numpy as np
from controller.ipc import state_record
from drivers import validation
from drivers.arm import TorqueCommand, validate_arm_command
from drivers.force_torque import WrenchSample
from drivers.panda.limits import PANDA_LIMITS

kernels = {"all_within": validation._all_within, "all_finite": validation.all_finite,
           "fill": state_record._fill}
at_import = {name: len(k.signatures) for name, k in kernels.items()}
tau = np.zeros(7)
validate_arm_command(TorqueCommand(tau), PANDA_LIMITS)  # a tick's command
validation.all_finite(tau)
pose = np.asfortranarray(np.eye(4))  # libfranka's O_T_EE is column-major
wrench = np.zeros(6)
sample = WrenchSample(0.1, 7, wrench[:3], wrench[3:])  # as the F/T backends hand it out
state_record.StateRecord().fill(0.1, tau, tau, tau, tau, pose, np.zeros(6), np.zeros(6),
                                0.04, sample, 3)
print(json.dumps({"at_import": at_import,
                  "after_a_tick": {name: len(k.signatures) for name, k in kernels.items()}}))
"""


def test_a_ticks_kernels_are_compiled_at_import_and_not_again_on_the_tick(tmp_path: Path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}  # nothing cached: compiled here
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, check=True
    )
    counts = json.loads(done.stdout)
    assert all(n >= 1 for n in counts["at_import"].values()), counts
    assert counts["after_a_tick"] == counts["at_import"]  # the tick compiled nothing new

"""The loop's ports: the loop loads no wire library, and its event kinds are the protocol's."""

from __future__ import annotations

import subprocess
import sys

from controller.daemon.ports import Kind
from controller.protocol import tether_pb2 as pb

WIRE_LIBRARIES = ("zenoh", "google", "mcap", "mcap_protobuf", "foxglove_schemas_protobuf")


def test_the_loop_process_imports_no_zenoh_protobuf_or_mcap() -> None:
    """The loop, its process, its requests and the sim's devices' plug-in must be able to
    run in a process that never loads them."""
    probe = (
        "import sys, controller.daemon.loop_process, controller.daemon.loop_requests\n"
        "import sim.plugin.daemon, sim.plugin.sim_requests\n"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({WIRE_LIBRARIES!r})))"
    )
    loaded = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert loaded == "[]"


def test_event_kinds_are_the_protocols() -> None:
    proto = {v.name: v.number for v in pb.Event.Kind.DESCRIPTOR.values}
    assert {k.name: k.value for k in Kind} == proto

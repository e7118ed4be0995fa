"""A client written from the .proto files alone calls every service of a daemon: the test
compiles ``tether.proto`` and ``sim.proto`` with protoc into a temporary folder, and a process
that imports nothing but zenoh and that generated code calls each service and decodes each
answer by the encoding it came with."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from controller.protocol.services import SERVICES
from sim.plugin.services import SIM_SERVICES
from tether.daemon_process import DaemonProcess

ROOT = Path(__file__).resolve().parents[2]
PROTOS = [ROOT / "controller/protocol/tether.proto", ROOT / "sim/plugin/sim.proto"]

#: The outside client: zenoh and the generated modules, nothing of the project.
CLIENT = textwrap.dedent(
    """
    import json, sys, time
    sys.path.insert(0, sys.argv[1])
    import zenoh
    import tether_pb2 as pb, sim_pb2 as spb

    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("connect/endpoints", json.dumps([sys.argv[2]]))
    session = zenoh.open(config)
    time.sleep(0.5)
    ENC = "application/protobuf;"
    # Each service with a request whose fields a reader of the .proto would fill in.
    calls = [
        ("info", pb.InfoRequest(), pb.InfoReply),
        ("time", pb.TimeRequest(), pb.TimeReply),
        ("stats", pb.StatsRequest(), pb.StatsReply),
        ("mode", pb.ModeRequest(mode="hold"), pb.ModeReply),
        ("skill/start", pb.SkillStartRequest(skill_json='{"type": "hold_at_pose", "id": "h"}'),
         pb.SkillStartReply),
        ("skill/status", pb.SkillStatusRequest(id="h"), pb.SkillRecord),
        ("skill/abort", pb.SkillAbortRequest(id="h"), pb.SkillRecord),
        ("stop", pb.StopRequest(reason="from the .proto"), pb.StopReply),
        ("gripper", pb.GripperRequest(action="move", width_m=0.05), pb.GripperReply),
        ("ft/bias", pb.FtBiasRequest(samples=5), pb.FtBiasReply),
        ("record/start", pb.RecordStartRequest(name="proto.mcap", topics=["events"]),
         pb.RecordStartReply),
        ("record/status", pb.RecordStatusRequest(), pb.RecordStatusReply),
        ("record/stop", pb.RecordStopRequest(name="proto.mcap"), pb.RecordingSummary),
        ("record/fetch", pb.RecordFetchRequest(name="proto.mcap"), pb.RecordFetchReply),
        ("world/reset", pb.WorldResetRequest(reason="from the .proto"), pb.WorldResetReply),
        ("operator/done", pb.OperatorDoneRequest(), pb.OperatorDoneReply),
        ("control/acquire", pb.ControlAcquireRequest(), pb.ControlAcquireReply),
        ("control/release", pb.ControlReleaseRequest(), pb.ControlReleaseReply),
        ("sim/reset", spb.ResetRequest(seed=2), spb.SceneReply),
        ("sim/scene", spb.SceneRequest(), spb.SceneReply),
        ("sim/demonstrator", spb.DemonstratorRequest(), spb.DemonstratorReply),
        ("sim/ground_truth", spb.GroundTruthRequest(), spb.GroundTruthReply),
        ("sim/appearance", spb.AppearanceRequest(), spb.AppearanceReply),
        ("sim/snapshot", spb.SnapshotRequest(width=64, height=48), spb.SnapshotReply),
        # The empty scene has no mechanism to demonstrate on: the answer is an Error.
        ("sim/demonstrate", spb.DemonstrateRequest(style="expert", name="demo.mcap"),
         spb.DemonstrateReply),
        # Nor one to move.
        ("sim/move", spb.MoveRequest(dx_m=0.02), spb.MoveReply),
    ]
    results = {}
    for service, request, reply_type in calls:
        request.client = "from-the-proto"
        replies = list(session.get(
            "tether/panda/srv/" + service,
            payload=request.SerializeToString(),
            encoding=zenoh.Encoding(ENC + request.DESCRIPTOR.full_name),
            timeout=20.0,
        ))
        answer = replies[0].ok if replies[0].ok is not None else replies[0].err
        kind = str(answer.encoding).removeprefix(ENC)
        if kind == reply_type.DESCRIPTOR.full_name:
            message = reply_type.FromString(answer.payload.to_bytes())
            results[service] = ["ok", kind, str(message)[:200]]
        else:
            error = pb.Error.FromString(answer.payload.to_bytes())
            results[service] = ["error", kind, error.field, error.reason]
    ours = sorted({"controller", "drivers", "sim", "tether", "learning"} & set(sys.modules))
    print(json.dumps({"results": results, "imported": ours}))
    session.close()
    """
)


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    grpc_tools = pytest.importorskip("grpc_tools")
    out = tmp_path_factory.mktemp("generated")
    include = Path(grpc_tools.__file__).parent / "_proto"
    for proto in PROTOS:
        subprocess.run(
            [
                sys.executable,
                "-m",
                "grpc_tools.protoc",
                f"-I{proto.parent}",
                f"-I{include}",
                f"--python_out={out}",
                proto.name,
            ],
            check=True,
        )
    return out


def test_a_client_from_the_proto_alone_calls_every_service(generated: Path, tmp_path: Path) -> None:
    args = ["--scene", "empty", "--no-camera", "--record-dir", str(tmp_path)]
    with DaemonProcess(args) as daemon:
        done = subprocess.run(
            [sys.executable, "-I", "-c", CLIENT, str(generated), daemon.endpoint],
            check=False,
            capture_output=True,
            text=True,
            timeout=120,
            cwd=tmp_path,
        )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["imported"] == []  # nothing of the project, only zenoh and the generated code
    results = report["results"]
    assert set(results) == set(SERVICES) | set(SIM_SERVICES)
    errors = {name: r for name, r in results.items() if r[0] != "ok"}
    assert errors.keys() == {"sim/demonstrate", "sim/move"}, errors
    for refused in ("sim/demonstrate", "sim/move"):
        assert errors[refused][1] == "tether.v1.Error"
        assert "mechanism" in errors[refused][3]
    assert 'protocol: "tether.v1"' in results["info"][2]

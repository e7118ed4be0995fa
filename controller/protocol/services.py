"""Every service of the daemon's core: its name under ``srv/``, its request and its reply.

The one table the daemon serves from and the client calls by (docs/protocol.md shows it).
A refused request is answered with ``Error`` instead of the reply. Backend plug-ins keep
tables of their own (the sim's: ``sim.plugin.daemon``).
"""

from __future__ import annotations

from google.protobuf.message import Message

from controller.protocol import tether_pb2 as pb

SERVICES: dict[str, tuple[type[Message], type[Message]]] = {
    "info": (pb.InfoRequest, pb.InfoReply),
    "time": (pb.TimeRequest, pb.TimeReply),
    "stats": (pb.StatsRequest, pb.StatsReply),
    "mode": (pb.ModeRequest, pb.ModeReply),
    "stop": (pb.StopRequest, pb.StopReply),
    "skill/start": (pb.SkillStartRequest, pb.SkillStartReply),
    "skill/abort": (pb.SkillAbortRequest, pb.SkillRecord),
    "skill/status": (pb.SkillStatusRequest, pb.SkillRecord),
    "gripper": (pb.GripperRequest, pb.GripperReply),
    "ft/bias": (pb.FtBiasRequest, pb.FtBiasReply),
    "world/reset": (pb.WorldResetRequest, pb.WorldResetReply),
    "operator/done": (pb.OperatorDoneRequest, pb.OperatorDoneReply),
    "record/start": (pb.RecordStartRequest, pb.RecordStartReply),
    "record/stop": (pb.RecordStopRequest, pb.RecordingSummary),
    "record/status": (pb.RecordStatusRequest, pb.RecordStatusReply),
    "record/fetch": (pb.RecordFetchRequest, pb.RecordFetchReply),
    "control/acquire": (pb.ControlAcquireRequest, pb.ControlAcquireReply),
    "control/release": (pb.ControlReleaseRequest, pb.ControlReleaseReply),
}

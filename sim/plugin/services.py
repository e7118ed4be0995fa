"""The sim's services under ``srv/``: name, request and reply (``sim.proto``)."""

from __future__ import annotations

from google.protobuf.message import Message

from sim.plugin import sim_pb2 as spb

SIM_SERVICES: dict[str, tuple[type[Message], type[Message]]] = {
    "sim/reset": (spb.ResetRequest, spb.SceneReply),
    "sim/scene": (spb.SceneRequest, spb.SceneReply),
    "sim/demonstrate": (spb.DemonstrateRequest, spb.DemonstrateReply),
    "sim/demonstrator": (spb.DemonstratorRequest, spb.DemonstratorReply),
    "sim/ground_truth": (spb.GroundTruthRequest, spb.GroundTruthReply),
    "sim/appearance": (spb.AppearanceRequest, spb.AppearanceReply),
    "sim/move": (spb.MoveRequest, spb.MoveReply),
    "sim/snapshot": (spb.SnapshotRequest, spb.SnapshotReply),
}

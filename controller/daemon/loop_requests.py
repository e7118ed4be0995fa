"""What the daemon's services ask of the loop, as data: each request is a small frozen
dataclass of plain values, run on the loop thread by ``ControlLoop.call``.

Being data, a request can cross from the I/O process to the loop process with one pickle
(``controller.daemon.split``); in one process it is called where it is. A request with work
too slow for a tick (building a skill validates its whole spec) does that work in
``prepare``, on the caller's thread (or the loop process' request thread), and hands the
loop only what is left. The lease checks run on the loop thread with the action, so no
``control/acquire`` slips in between. Nothing here imports zenoh, protobuf or MCAP.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from controller.daemon.lease import LeaseHeldError
from controller.daemon.modes import Mode
from controller.daemon.skills.base import SkillSpecError
from controller.daemon.skills.registry import SkillPlan, build_skill

if TYPE_CHECKING:
    from controller.daemon.loop import ControlLoop


@dataclass(frozen=True)
class SwitchMode:
    client: str
    mode: str

    def __call__(self, loop: ControlLoop) -> dict[str, Any]:
        loop.lease.command(self.client)
        return loop.request_mode(Mode(self.mode))


@dataclass(frozen=True)
class StopMotion:
    """End any skill or twist and hold; returns the mode after."""

    reason: str

    def __call__(self, loop: ControlLoop) -> str:
        loop.stop_motion(self.reason)
        return loop.mode.value


@dataclass(frozen=True)
class StartSkill:
    """Start the skill of ``spec`` (a JSON object) for ``client``. ``prepare`` builds and
    checks it (raises SkillSpecError naming ``skill.<field>``)."""

    spec: dict[str, Any]
    client: str

    def prepare(self) -> Callable[[ControlLoop], dict[str, Any]]:
        try:
            plan = build_skill(self.spec)
        except SkillSpecError as exc:
            raise SkillSpecError(f"skill.{exc.field}", exc.reason) from None
        return _StartPlan(plan, self.client)


@dataclass(frozen=True)
class _StartPlan:
    plan: SkillPlan
    client: str

    def __call__(self, loop: ControlLoop) -> dict[str, Any]:
        loop.lease.command(self.client)
        answer: dict[str, Any] = loop.start_skill(self.plan)
        skill_id = answer["id"]
        loop.skill_owner = (skill_id, self.client)
        loop.lease.hold_while(self.client, lambda: loop.runner.active_id == skill_id)
        return answer


@dataclass(frozen=True)
class AbortSkill:
    skill_id: str | None

    def __call__(self, loop: ControlLoop) -> dict[str, Any]:
        return loop.abort_skill(self.skill_id)


@dataclass(frozen=True)
class SkillRecordOf:
    """The record of skill ``skill_id`` (the last one: None), or None if none ran."""

    skill_id: str | None

    def __call__(self, loop: ControlLoop) -> dict[str, Any] | None:
        return loop.runner.status(self.skill_id)


@dataclass(frozen=True)
class AcquireControl:
    """Take the command lease (or renew it). Refused while another client holds it, and
    while another client's motion is under way without it: its live twist stream, or a
    skill it started. Returns (holder, lapse [s], renewed)."""

    client: str

    def __call__(self, loop: ControlLoop) -> tuple[str, float, bool]:
        client, watchdog = self.client, loop.watchdog
        if watchdog.live(loop.now_s) and watchdog.owner and watchdog.owner != client:
            raise LeaseHeldError(watchdog.owner, 0.0, "its twist stream is live")
        skill_id, owner = loop.skill_owner
        running = loop.runner.active_id
        if running and running == skill_id and owner != client:
            raise LeaseHeldError(owner, 0.0, f"its skill {skill_id} runs")
        grant = loop.lease.acquire(client)
        if running and running == skill_id:
            loop.lease.hold_while(client, lambda: loop.runner.active_id == skill_id)
        return grant.holder, grant.lapse_s, grant.renewed


@dataclass(frozen=True)
class ReleaseControl:
    """Give the lease back; returns (released, holder now)."""

    client: str

    def __call__(self, loop: ControlLoop) -> tuple[bool, str]:
        released = loop.lease.release(self.client)
        return released, loop.lease.holder


@dataclass(frozen=True)
class TimingReport:
    """The loop's timing statistics (``LoopTiming.report``), reset after if ``reset``."""

    reset: bool = False

    def __call__(self, loop: ControlLoop) -> dict[str, object]:
        report = loop.timing.report()
        if self.reset:
            loop.timing.reset()
        return report


@dataclass(frozen=True)
class Describe:
    """The loop's mode, skill and lease, for ``info``."""

    def __call__(self, loop: ControlLoop) -> dict[str, Any]:
        return loop.describe()


@dataclass(frozen=True)
class Resync:
    """The devices' state changed under the loop (an operator put a mechanism back): the
    loop forgets the old state. Returns its mark (``published_by`` turns it into a state
    ``seq``)."""

    reason: str

    def __call__(self, loop: ControlLoop) -> int:
        return loop.resync(self.reason)

"""Trials on a Ray cluster: ``tether experiment NAME --cluster ADDRESS``.

Ray places the workers, restarts the lost ones, retries their trials and moves the data;
nothing here schedules. A trial worker (``experiments.ral_worker.RalWorker``: a fast-pace
sim daemon on a loopback endpoint of its host, and a client) is a Ray actor, one per CPU of
the cluster, and each trial is a task of one of them, handed out by Ray's ``ActorPool``. So
a worker keeps its daemon from trial to trial, as a local pool process does, and a trial's
row is the same wherever it ran: it depends on its spec and seed alone.

Why actors, not plain tasks that cache a worker per process: Ray started a third worker
process for the tasks on a 2-CPU instance, and that worker's idle fast-pace daemon went on
stepping its sim on a core the others needed; 30 trials took 1.64 times the local pool's
wall time (``tether bench cluster``).

The files a worker reads (demonstrations, policy files, a user's mechanism specs) travel as
one Ray object (``Shipment``), not as paths that another host does not have.

A worker whose process dies (killed, out of memory, its host gone) is restarted by Ray
(``max_restarts``), and the trial it was running runs again there (``max_task_retries``).
Every attempt is written into a ledger actor, so the retries are counted in the result's
notes, and a trial lost more often than Ray retries it is returned as a failed trial with
its error, never dropped.

``ray`` is an optional extra (``pip install 'tether[cluster]'``); this module is imported
only for ``--cluster``.
"""

from __future__ import annotations

import atexit
import logging
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import ray
from ray.util import ActorPool

from experiments.runner import TrialResult, TrialSpec, WorkerFactory, progress
from experiments.runner import run_one as _run_one
from experiments.scratch import release, scratch_dir

#: How often Ray restarts a lost worker, and runs its trial again.
MAX_RETRIES = 3
#: ``--cluster local``: a Ray instance of this host's own, started for the run.
LOCAL = "local"
#: How long the workers get to close their daemons at the end of a run [s].
CLOSE_TIMEOUT_S = 60.0
#: The folders a trial actor unpacks its shipped files into (``experiments.scratch``).
SHIPPED_PREFIX = "tether-shipped-"

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Shipment:
    """Files a trial worker reads, by the path the driver named them with."""

    files: dict[str, bytes]

    @classmethod
    def read(cls, paths: Iterable[str]) -> Shipment:
        return cls({path: Path(path).read_bytes() for path in sorted(set(paths))})

    def unpack(self, into: Path) -> dict[str, str]:
        """Write every file under ``into`` (keeping its name); driver path -> path here."""
        local: dict[str, str] = {}
        for n, (path, data) in enumerate(self.files.items()):
            folder = into / str(n)  # two files of one name from two folders stay apart
            folder.mkdir(parents=True)
            (folder / Path(path).name).write_bytes(data)
            local[path] = str(folder / Path(path).name)
        return local


@ray.remote(num_cpus=0)
class _Ledger:
    """Every attempt at a trial: the process that ran it, and whether it finished."""

    def __init__(self) -> None:
        self.attempts: dict[int, list[int]] = {}
        self.finished: set[int] = set()

    def started(self, index: int, pid: int) -> None:
        self.attempts.setdefault(index, []).append(pid)

    def done(self, index: int) -> None:
        self.finished.add(index)

    def running(self) -> dict[int, int]:
        """Trial index -> the PID of the worker process running it now."""
        return {i: pids[-1] for i, pids in self.attempts.items() if i not in self.finished}

    def all_attempts(self) -> dict[int, list[int]]:
        return self.attempts


@ray.remote(num_cpus=1)
class _TrialActor:
    """One trial worker (its daemon and client) on one CPU of the cluster, for every trial
    it is handed."""

    def __init__(self, box: list[Any], factory: WorkerFactory) -> None:
        shipment: Shipment = ray.get(box[0])
        self._shipped = scratch_dir(SHIPPED_PREFIX)
        paths = shipment.unpack(self._shipped)
        self.worker = factory(os.getpid(), paths=paths)
        self._closed = False
        atexit.register(self.close)  # should the driver not get to it

    def run(self, spec: TrialSpec, ledger: Any) -> TrialResult:
        ray.get(ledger.started.remote(spec.index, os.getpid()))
        result = _run_one(self.worker, spec)
        ledger.done.remote(spec.index)
        return result

    def close(self) -> None:
        """Close the worker (its daemon) and drop the files shipped to it."""
        if not self._closed:
            self._closed = True
            self.worker.close()
            release(self._shipped)


@dataclass
class ClusterRun:
    """Rows in spec order, and what the cluster did on the way (for the result's notes)."""

    results: list[TrialResult]
    retried: dict[int, int]  # trial index -> attempts, for those run more than once
    lost: list[int]  # trial indices Ray gave up on
    workers: int  # Ray worker processes that ran trials

    def notes(self) -> list[str]:
        notes = [f"ran on a Ray cluster, {self.workers} worker processes"]
        if self.retried:
            runs = ", ".join(f"trial {i} ({n} attempts)" for i, n in sorted(self.retried.items()))
            notes.append(f"{len(self.retried)} trials retried after losing their worker: {runs}")
        if self.lost:
            notes.append(
                f"{len(self.lost)} trials lost their worker more than {MAX_RETRIES} times and "
                f"count as failures: {', '.join(map(str, self.lost))}"
            )
        return notes


def connect(address: str, cpus: int) -> bool:
    """Join the Ray cluster at ``address`` (``auto``, ``HOST:PORT``; a ``ray://`` address is
    passed on untested) or, for ``local``, start one of this host with ``cpus`` CPUs.
    Returns whether this call connected (and so should disconnect); a process already
    connected stays so."""
    if ray.is_initialized():
        return False
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if address == LOCAL:
        ray.init(
            address="local",
            num_cpus=cpus,
            include_dashboard=False,
            _node_ip_address="127.0.0.1",
            log_to_driver=False,
        )
    else:
        ray.init(address=address, log_to_driver=False)
    return True


def cluster_cpus() -> int:
    """The CPUs of the cluster this process is connected to."""
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def run_on_cluster(
    specs: Sequence[TrialSpec],
    factory: WorkerFactory,
    files: Iterable[str],
    address: str,
    cpus: int = 2,
    label: str = "",
    on_ledger: Any = None,
) -> ClusterRun:
    """Every trial on the cluster at ``address``; results in spec order.

    Args:
        files: The files the workers read, by the paths ``factory`` names them with.
        cpus: Only for ``address == "local"``: the local instance's CPUs.
        on_ledger: Called with the ledger actor once the trials are submitted (tests use it
            to find the process running a trial).
    """
    joined = connect(address, cpus)
    actors: list[Any] = []
    try:
        box = [ray.put(Shipment.read(files))]
        ledger = _Ledger.remote()  # type: ignore[attr-defined]
        began = time.perf_counter()
        restarts = {"max_restarts": MAX_RETRIES, "max_task_retries": MAX_RETRIES}
        actors += [
            _TrialActor.options(**restarts).remote(box, factory)  # type: ignore[attr-defined]
            for _ in range(min(len(specs), cluster_cpus()))
        ]
        pool = ActorPool(actors)
        for spec in specs:
            pool.submit(lambda actor, s: actor.run.remote(s, ledger), spec)
        if on_ledger is not None:
            on_ledger(ledger)
        results: dict[int, TrialResult] = {}
        errors: list[str] = []
        while pool.has_next():
            try:
                result: TrialResult = pool.get_next_unordered()
            except ray.exceptions.RayError as exc:  # its actor lost more often than retried
                errors.append(f"{type(exc).__name__}: {exc}")
                continue
            results[result.spec.index] = result
            progress(label, len(results), len(specs), began, result)
        lost = [spec.index for spec in specs if spec.index not in results]
        for n, index in enumerate(lost):
            error = errors[min(n, len(errors) - 1)] if errors else "no result came back"
            results[index] = TrialResult(specs[index], False, 0.0, error=error)
        attempts: Mapping[int, list[int]] = ray.get(ledger.all_attempts.remote())
        return ClusterRun(
            [results[spec.index] for spec in specs],
            {i: len(p) for i, p in attempts.items() if len(p) > 1},
            lost,
            len({pid for p in attempts.values() for pid in p}),
        )
    finally:
        _close(actors)
        if joined:
            ray.shutdown()


def _close(actors: Sequence[Any]) -> None:
    """Close each actor's worker and drop its files, on whichever host it runs: left to
    Ray's own end of the actors, the files stayed behind."""
    try:
        ray.get([actor.close.remote() for actor in actors], timeout=CLOSE_TIMEOUT_S)
    except (ray.exceptions.RayError, TimeoutError) as exc:  # a worker lost for good
        log.warning("closing the trial workers: %s", exc)

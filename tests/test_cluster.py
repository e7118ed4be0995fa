"""Trials on a Ray cluster (``--cluster``): a head of this host with two worker processes,
started as a user starts one (``ray start --head``). Ray binds it to the host's own address
rather than loopback, by design (``ray._private.services.resolve_ip_for_localhost``); no
other host is involved. The rows are the local pool's, trial for trial, and a worker killed
mid-trial costs a retry, not a row."""

from __future__ import annotations

import json
import os
import secrets
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

ray = pytest.importorskip("ray")

from experiments.cluster import SHIPPED_PREFIX, ClusterRun, Shipment, run_on_cluster  # noqa: E402
from experiments.ral import LOCKS, Cell, ExperimentConfig, run_cells  # noqa: E402
from experiments.ral_worker import TRIALS_PREFIX, RalWorker  # noqa: E402
from experiments.runner import TrialResult, TrialSpec  # noqa: E402
from tether.daemon_process import free_endpoint  # noqa: E402
from tether.demos.record import record_demo  # noqa: E402

POLICY = Path(__file__).parent / "real" / "data" / "latch_lock_1_policy.json"
RAY = str(Path(sys.executable).parent / "ray")


@pytest.fixture(scope="module")
def head(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A Ray head of this host, 2 CPUs; its address. Ray 2.61 starts a head only with an
    authentication token, which its clients then need too: one of the test's own, in a
    file that RAY_AUTH_TOKEN_PATH names to both (as the README's set-up has every host
    share one)."""
    port = free_endpoint().rsplit(":", 1)[1]
    token = tmp_path_factory.mktemp("ray") / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    monkeypatch = pytest.MonkeyPatch()
    monkeypatch.setenv("RAY_AUTH_TOKEN_PATH", str(token))
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    started = subprocess.run(
        [
            *(RAY, "start", "--head", "--port", port, "--num-cpus", "2"),
            "--include-dashboard=false",
            "--disable-usage-stats",
        ],
        check=False,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    if started.returncode != 0:
        monkeypatch.undo()
        pytest.fail(f"ray start --head: exit {started.returncode}: {started.stderr[-2000:]}")
    address = f"127.0.0.1:{port}"  # Ray finds the head through the host's own address
    try:
        yield address
    finally:
        if ray.is_initialized():
            ray.shutdown()
        subprocess.run(
            [RAY, "stop", "--force"], check=False, capture_output=True, env=env, timeout=120
        )
        monkeypatch.undo()


def test_a_shipment_unpacks_files_of_one_name_from_two_folders_apart(tmp_path: Path) -> None:
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "spec.toml").write_text(folder)
    names = [str(tmp_path / f / "spec.toml") for f in ("a", "b")]
    local = Shipment.read(names).unpack(tmp_path / "here")
    assert [Path(local[n]).read_text() for n in names] == ["a", "b"]
    assert all(Path(p).is_relative_to(tmp_path / "here") for p in local.values())


class _QuickWorker:
    """A trial worker without a daemon: it opens every trial at once."""

    def __init__(self, index: int, paths: Any = None) -> None:
        self.paths = dict(paths or {})

    def run(self, spec: TrialSpec) -> TrialResult:
        assert Path(self.paths[str(POLICY)]).read_bytes() == POLICY.read_bytes()
        return TrialResult(spec, True, 0.0)

    def close(self) -> None:
        pass


def test_a_cluster_run_leaves_no_shipped_files_behind(head: str) -> None:
    before = _scratch()
    specs = [TrialSpec(i, "policy", "latch_lock_1", "quick", i) for i in range(4)]
    run = run_on_cluster(specs, _QuickWorker, [str(POLICY)], head)
    assert [r.success for r in run.results] == [True] * 4
    assert _scratch() - before == set()  # each worker's copy of the files, dropped


def _trials(result: Any) -> list[tuple[Any, ...]]:
    return [
        (t["method"], t["instance"], t["seed"], json.dumps(t["scene"]), t["success"])
        for t in result.trials
    ]


@pytest.mark.slow
def test_ral_transfer_trials_on_the_cluster_are_the_local_pool_s_trial_for_trial(
    head: str, tmp_path: Path
) -> None:
    demo = tmp_path / "demo.mcap"
    assert record_demo("latch_lock_1", "forceful", demo, seed=0).opened
    # Ten of ral-transfer's trials: ours and the DMP, one on each lock.
    cells: list[Cell] = [(m, lock, "demo lock 1", {}) for m in ("ours", "dmp") for lock in LOCKS]
    results = {}
    for where in ("pool", "cluster"):
        config = ExperimentConfig(
            1, 2, 0, tmp_path / where, cluster=head if where == "cluster" else None
        )
        results[where] = run_cells(
            "ral-transfer", config, {"default": str(demo)}, cells, lambda *_: (None, None)
        )
    pool, cluster = results["pool"], results["cluster"]
    assert len(cluster.trials) == 10
    assert [r.__dict__ for r in cluster.rows] == [r.__dict__ for r in pool.rows]
    assert _trials(cluster) == _trials(pool)
    assert "ran on a Ray cluster, 2 worker processes" in cluster.notes  # one per CPU
    assert not any("retried" in n or "lost" in n for n in cluster.notes)
    assert sum(r.successes for r in cluster.rows if r.method == "ours") == 5


@pytest.mark.slow
def test_a_worker_killed_mid_trial_is_retried_and_every_row_comes_back(
    head: str, tmp_path: Path
) -> None:
    ray.init(address=head, log_to_driver=False)
    before = _scratch()
    specs = [
        TrialSpec(i, "policy", "latch_lock_1", "kill", 1000 + i, {"method": "augmented"})
        for i in range(4)
    ]

    def factory(index: int, paths: Any = None) -> RalWorker:
        return RalWorker(index, {}, {"default": str(POLICY)}, paths=paths)

    ledgers: list[Any] = []
    runs: list[ClusterRun] = []
    driver = threading.Thread(
        target=lambda: runs.append(
            run_on_cluster(specs, factory, [str(POLICY)], head, on_ledger=ledgers.append)
        )
    )
    driver.start()
    killed: int | None = None
    seen: dict[tuple[int, int], float] = {}
    deadline = time.monotonic() + 300
    while killed is None and driver.is_alive() and time.monotonic() < deadline:
        time.sleep(0.2)
        if not ledgers:
            continue
        running: dict[int, int] = ray.get(ledgers[0].running.remote())
        now = time.monotonic()
        for index, pid in running.items():
            began = seen.setdefault((index, pid), now)
            # Into a trial that is not its worker's first (its daemon is up). On a quiet
            # host a trial takes some 2.5 s, so a later point would miss every one.
            if index >= 2 and now - began > 1.0:
                os.kill(pid, signal.SIGKILL)
                killed = index
                break
    driver.join(timeout=400)
    assert killed is not None, "no trial ran long enough to be killed"
    assert not driver.is_alive()
    run = runs[0]
    assert [r.spec.index for r in run.results] == [0, 1, 2, 3]
    assert run.retried.get(killed) == 2 and run.lost == []
    assert all(not r.error for r in run.results), [r.error for r in run.results]
    assert any(f"trial {killed} (2 attempts)" in n for n in run.notes())
    # The killed worker never dropped its folders; the one Ray started in its place did.
    assert _scratch() - before == set()


def _scratch() -> set[Path]:
    """The trial workers' scratch folders now in the temporary folder."""
    where = Path(tempfile.gettempdir())
    return {*where.glob(f"{SHIPPED_PREFIX}*"), *where.glob(f"{TRIALS_PREFIX}*")}

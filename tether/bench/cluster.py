"""``tether bench cluster``: what a Ray cluster costs beside the local pool, in one run.

The same trials (ours on latch locks 1-5, from one forceful demonstration on lock 1, under
the trial conditions) run first on the local pool and then on Ray actors, each with ``jobs``
workers. The Ray instance (``--cluster local``, or the cluster at ``--cluster``) is joined
before the clock starts, as a user's cluster is up before their sweep; the time to start a
local one is reported on its own. Both timings include the workers' start (their sim
daemons), the trials and collecting the rows.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

from experiments.ral import LOCKS, Cell, ExperimentConfig, run_cells
from tether.demos.record import record_demo


def run_cluster_bench(trials: int = 30, jobs: int = 2, cluster: str = "local") -> dict[str, Any]:
    """``trials`` trials (as many on each of the five locks) on the pool, then on
    ``cluster``."""
    if trials < len(LOCKS) or trials % len(LOCKS):
        raise ValueError(f"--trials: {trials} is not a positive multiple of {len(LOCKS)}")
    with tempfile.TemporaryDirectory(prefix="tether-bench-cluster-") as folder:
        return _pool_against_cluster(Path(folder), trials, jobs, cluster)


def _pool_against_cluster(out: Path, trials: int, jobs: int, cluster: str) -> dict[str, Any]:
    """The bench in ``out``, which holds the demonstration and both runs' results."""
    import ray

    from experiments.cluster import connect

    demo = out / "demo-latch_lock_1-forceful-0.mcap"
    if not record_demo("latch_lock_1", "forceful", demo, seed=0).opened:
        raise RuntimeError("the teacher did not open latch_lock_1; no demonstration")
    cells: list[Cell] = [("ours", lock, "demo lock 1", {}) for lock in LOCKS]
    demos = {"default": str(demo)}
    began = time.perf_counter()
    connect(cluster, jobs)
    start_s = time.perf_counter() - began
    try:
        timings: dict[str, float] = {}
        rows: dict[str, list[Any]] = {}
        notes: list[str] = []
        for where, address in (("pool", None), ("cluster", cluster)):
            config = ExperimentConfig(trials // len(LOCKS), jobs, 0, out / where, cluster=address)
            t0 = time.perf_counter()
            result = run_cells("bench-cluster", config, demos, cells, lambda *_: (None, None))
            timings[where] = time.perf_counter() - t0
            rows[where] = [(t["instance"], t["seed"], t["success"]) for t in result.trials]
            if address is not None:
                notes = [n for n in result.notes if "Ray" in n or "retried" in n]
    finally:
        ray.shutdown()
    return {
        "trials": len(rows["pool"]),
        "jobs": jobs,
        "host_cpus": os.cpu_count(),
        "cluster": cluster,
        "cluster_start_s": round(start_s, 2),
        "pool_wall_s": round(timings["pool"], 2),
        "cluster_wall_s": round(timings["cluster"], 2),
        "ratio": round(timings["cluster"] / timings["pool"], 3),
        "same_trials": rows["pool"] == rows["cluster"],
        "opened": sum(ok for *_, ok in rows["cluster"]),
        "notes": notes,
    }

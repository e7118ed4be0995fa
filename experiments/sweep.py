"""``tether experiment sweep``: one policy on every mechanism spec in a folder, under the
trial conditions, a row per spec.

The specs are a user's own TOML files (``sim/mechanisms/README.md`` has the format); each is
checked before any trial runs, and a broken one is named. The policy is a policy file
(``tether learn`` or ``tether augment`` wrote it) run as it is, or, with ``--demo`` and
``--method``, one of the RA-L baselines learned from a demonstration (``experiments.
ral_methods``). Every trial is a fresh draw of the trial conditions, as in the papers'
tables, and the sim's ground truth judges it.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from experiments.ral import Cell, ExperimentConfig, run_cells
from experiments.ral_methods import METHODS
from experiments.results import ExperimentResult
from learning.demonstration import load_demonstration
from learning.policy import load_policy
from sim.mechanisms import load_spec

#: Methods a sweep may run from a demonstration (``augmented`` is a policy file's).
DEMO_METHODS = tuple(m for m in METHODS if m != "augmented")


def spec_files(folder: Path) -> list[Path]:
    """The ``*.toml`` specs in ``folder``, sorted, each checked. Raises ValueError naming the
    folder if it holds none, or MechanismSpecError naming the broken file and field."""
    if not folder.is_dir():
        raise ValueError(f"--specs: {folder} is not a folder")
    files = sorted(folder.glob("*.toml"))
    if not files:
        raise ValueError(f"--specs: {folder} holds no .toml mechanism spec")
    for path in files:
        load_spec(path)
    return files


def run_sweep(
    specs: Path,
    config: ExperimentConfig,
    policy: Path | None = None,
    demo: Path | None = None,
    method: str = "ours",
) -> ExperimentResult:
    """``config.trials`` trials of the policy (or ``method`` learned from ``demo``) on every
    spec in ``specs``. Raises ValueError (naming the file) before any trial runs if a spec,
    the policy or the demonstration is broken."""
    files = spec_files(specs)
    if (policy is None) == (demo is None):
        raise ValueError("sweep: give either --policy or --demo (with --method)")
    if policy is not None:
        checked = config.out_dir / "sweep-policy.json"
        config.out_dir.mkdir(parents=True, exist_ok=True)
        checked.write_text(json.dumps(load_policy(policy).to_json()))
        label, params = "policy", {"method": "augmented"}
        demos: dict[str, str] = {}
        augmented = {"default": str(checked)}
    else:
        assert demo is not None
        if method not in DEMO_METHODS:
            raise ValueError(f"--method: {method!r}; valid: {', '.join(DEMO_METHODS)}")
        load_demonstration(demo)  # names a broken or cut-off file now
        label, params, demos, augmented = method, {}, {"default": str(demo)}, {}
    cells: list[Cell] = [(label, str(path), "sweep", dict(params)) for path in files]
    result = run_cells("sweep", config, demos, cells, lambda *_: (None, None), augmented=augmented)
    result.rows = [replace(row, instance=Path(row.instance).stem) for row in result.rows]
    for trial in result.trials:
        trial["instance"] = Path(trial["instance"]).stem
    source = f"policy {policy}" if policy is not None else f"{method} from {demo}"
    result.notes.insert(0, f"{source}, on the {len(files)} specs in {specs}")
    return result

"""``tether experiment sweep``: a policy file on every mechanism spec of a folder, a row
per spec, with the table and figure; broken input is named before any trial runs."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments.ral import ExperimentConfig
from experiments.ral_methods import LearnedMethods
from experiments.sweep import run_sweep, spec_files
from sim.mechanisms.spec import SPECS_DIR

POLICY = Path(__file__).parent / "real" / "data" / "latch_lock_1_policy.json"


def _specs(folder: Path, names: list[str]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        shutil.copy(SPECS_DIR / f"{name}.toml", folder / f"my_{name}.toml")
    return folder


def test_a_policy_file_alone_runs_as_it_is_and_nothing_learned_from_a_demo() -> None:
    policy = json.loads(POLICY.read_text())
    methods = LearnedMethods.from_policy(policy)
    skill = methods.skill("augmented", np.eye(4), 3)
    assert skill["type"] == "hybrid_automaton" and skill["params"]["seed"] == 3
    assert skill["params"]["eces"] == policy["eces"]
    with pytest.raises(ValueError, match="learns from a demonstration"):
        methods.skill("dmp", np.eye(4), 3)


def test_a_broken_spec_or_an_empty_folder_is_named_before_any_trial(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"holds no \.toml"):
        spec_files(tmp_path)
    folder = _specs(tmp_path / "specs", ["latch_lock_1"])
    (folder / "bad.toml").write_text('type = "latch_lock"\n[lock]\nknob_radius_m = -1\n')
    with pytest.raises(ValueError, match=r"bad\.toml|knob_radius_m"):
        spec_files(folder)
    config = ExperimentConfig(1, 1, 0, tmp_path / "out")
    with pytest.raises(ValueError, match="either --policy or --demo"):
        run_sweep(_specs(tmp_path / "good", ["latch_lock_1"]), config)
    broken = tmp_path / "broken.json"
    broken.write_text('{"eces": 3}')
    with pytest.raises(ValueError, match=r"broken\.json"):
        run_sweep(tmp_path / "good", config, policy=broken)


@pytest.mark.slow
def test_a_sweep_over_three_specs_gives_a_row_each_with_a_table_and_a_figure(
    tmp_path: Path,
) -> None:
    folder = _specs(tmp_path / "specs", ["latch_lock_1", "latch_lock_2", "latch_lock_3"])
    out = tmp_path / "out"
    done = subprocess.run(
        [
            *(sys.executable, "-m", "tether", "experiment", "sweep"),
            *("--specs", str(folder), "--policy", str(POLICY), "--trials", "1"),
            *("--jobs", "1", "--out-dir", str(out), "--json"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout)
    rows = {r["instance"]: r for r in result["rows"]}
    assert set(rows) == {"my_latch_lock_1", "my_latch_lock_2", "my_latch_lock_3"}
    assert all(r["trials"] == 1 and r["method"] == "policy" for r in rows.values())
    assert (out / "sweep.png").stat().st_size > 0
    trials = json.loads((out / "sweep.json").read_text())["trials"]
    assert {t["instance"] for t in trials} == set(rows)
    assert all(t["error"] == "" and "opened" in t for t in trials)

"""The experiments' plumbing, unit-level (the tables themselves are measured by
``tether experiment``): the trial conditions each trial draws, the methods a trial can run,
how the skills' other endings are reported, the augmentation experiments' demonstration
and the papers' cells."""

from __future__ import annotations

import tomllib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from experiments import aug, aug_full, paper
from experiments.ral import ended_otherwise
from experiments.ral_methods import LearnedMethods
from experiments.ral_worker import RalWorker
from experiments.results import ExperimentResult, Row
from experiments.runner import TrialResult, TrialSpec
from experiments.scenes import trial_scene
from tether.commands.experiment import NAMES


@pytest.mark.parametrize("instance", ["latch_lock_1", "chain_lock_3", "cabinet_door"])
def test_each_trial_places_the_mechanism_and_the_grasp_anew(instance: str, tmp_path: Path) -> None:
    """±1 cm and ±3° of placement, ±3 mm along the knob and ±5° about it, from the seed."""
    draws = [trial_scene(instance, seed, tmp_path) for seed in range(40)]
    for d in draws:
        assert abs(d.dx_m) <= 0.01 and abs(d.dy_m) <= 0.01 and abs(d.yaw_deg) <= 3.0
        assert abs(d.grasp_along_m) <= 0.003 and abs(d.grasp_about_deg) <= 5.0
        written = tomllib.loads(d.path.read_text())["grasp"]
        assert written == {"along_m": d.grasp_along_m, "about_deg": d.grasp_about_deg}
    # They spread over the ranges, and a seed draws the same trial again.
    assert max(d.yaw_deg for d in draws) > 2.0 and min(d.yaw_deg for d in draws) < -2.0
    assert np.ptp([d.grasp_along_m for d in draws]) > 0.004
    assert np.ptp([d.grasp_about_deg for d in draws]) > 7.0
    again = trial_scene(instance, 3, tmp_path / "again")
    assert again.describe() == draws[3].describe()


def _methods(augmented: dict[str, object] | None) -> LearnedMethods:
    times = np.linspace(0.0, 1.0, 11)
    positions = np.column_stack([np.linspace(0.5, 0.55, 11), np.zeros(11), np.full(11, 0.2)])
    return LearnedMethods(
        {"eces": ["ral"]},
        times,
        positions,
        np.tile(np.eye(3), (11, 1, 1)),
        np.zeros((11, 3)),
        augmented,
    )


def test_ours_and_ral_run_the_ral_policy_and_augmented_the_augmented_one() -> None:
    methods = _methods({"eces": ["augmented"]})
    pose = np.eye(4)
    for method in ("ours", "ral"):
        skill = methods.skill(method, pose, 7)
        assert skill["type"] == "hybrid_automaton"
        assert skill["params"] == {"eces": ["ral"], "seed": 7}
    assert methods.skill("augmented", pose, 7)["params"] == {"eces": ["augmented"], "seed": 7}
    with pytest.raises(ValueError, match="no augmented policy"):
        _methods(None).skill("augmented", pose, 7)


def _result(method: str, status: str, message: str, error: str = "") -> TrialResult:
    spec = TrialSpec(0, method, "latch_lock_2", "demo lock 1", 0)
    details = {"skill_status": status, "skill_message": message} if not error else {}
    return TrialResult(spec, False, 1.0, details, error)


def test_skills_that_did_not_end_done_are_counted_by_how_they_ended() -> None:
    notes = ended_otherwise(
        [
            _result("ours", "done", "all ECEs ended by contact events"),
            _result("dmp", "failed", "safety stop: contact force 61.2 N exceeds 60 N"),
            _result("dmp", "failed", "safety stop: contact force 75.0 N exceeds 60 N"),
            _result("dmp", "", "", error="TimeoutError: no reply"),
        ]
    )
    assert notes == [
        "dmp on latch_lock_2 ended otherwise than done: "
        "1x error: TimeoutError, 2x failed: safety stop: contact force … N exceeds 60 N"
    ]


def test_the_augmentation_experiments_take_the_first_demonstration_that_opened(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    recorded: list[int] = []

    def record(scene: str, teacher: str, path: Path, seed: int) -> None:
        assert (scene, teacher) == ("chain_lock_1", "expert")
        recorded.append(seed)
        path.write_bytes(b"")

    opened = {4: "false", 5: "false", 6: "true"}
    monkeypatch.setattr(aug, "record_demo", record)
    monkeypatch.setattr(
        aug,
        "load_demonstration",
        lambda path: SimpleNamespace(metadata={"opened": opened[int(Path(path).stem[-1])]}),
    )
    demo = aug.expert_demo(tmp_path, "chain_lock_1", 4)
    assert (demo.seed, recorded) == (6, [4, 5, 6])
    assert demo.skipped == {4: "opened=false", 5: "opened=false"}
    assert demo.path == tmp_path / "demo-chain_lock_1-expert-6.mcap"
    with pytest.raises(RuntimeError, match="did not open chain_lock_1 with seeds 4 to 5"):
        aug.expert_demo(tmp_path, "chain_lock_1", 4, tries=2)


def test_the_augmentation_experiments_are_the_paper_s_and_print_beside_it() -> None:
    assert (
        {"aug-open", "aug-drawer", "aug-chain", "aug-grasp", "aug-full", "aug-drawer-full"}
        <= set(NAMES)
        <= {
            *aug.EXPERIMENTS,
            *aug_full.EXPERIMENTS,
            "aug-grasp",
            "ral-transfer",
            "ral-orientation",
            "ral-cabinet",
            "sweep",
            "ral-geometric",
        }
    )
    by_name = {e.name: e for e in aug.AUG_EXPERIMENTS}
    assert by_name["aug-open"].instances == ("latch_lock_1", "latch_lock_2", "latch_lock_3")
    assert by_name["aug-chain"].scene == "chain_lock_1"
    # Table II: w/o augmentation 0/10, 3/10, 2/10; ours 10/10 on every lock.
    assert [paper.AUG_OPEN[("ral", f"latch_lock_{i}")] for i in (1, 2, 3)] == [
        (0, 10),
        (3, 10),
        (2, 10),
    ]
    assert [paper.AUG_CHAIN[("ours", f"chain_lock_{i}")][0] for i in (1, 2, 3)] == [10, 9, 9]
    # Table I: ours 10/10 on every lock; SIFT 3/10 and w/o augmentation 0/10 on lock 1.
    assert [paper.AUG_GRASP[("ours", f"latch_lock_{i}")] for i in (1, 2, 3)] == [(10, 10)] * 3
    assert paper.AUG_GRASP[("sift", "latch_lock_1")] == (3, 10)
    assert paper.AUG_GRASP[("wo_aug", "latch_lock_1")] == (0, 10)
    # Table III: 10/10, 10/10, 7/10; the drawers 100 %, the drawers moved but not turned.
    assert [paper.AUG_FULL[("ours", f"latch_lock_{i}")][0] for i in (1, 2, 3)] == [10, 10, 7]
    full = {t.name: t for t in aug_full.FULL_TASKS}
    assert full["aug-drawer-full"].instances == ("drawer_handle_1", "drawer_handle_2")
    assert full["aug-drawer-full"].turn_deg == (0.0, 0.0)
    assert full["aug-full"].scene == "latch_lock_1"
    result = ExperimentResult(
        "aug-open",
        1.0,
        [Row("ral", "latch_lock_2", "demo lock 1", 4, 10, 3, 10)],
        extra={"augmentation": {"latch_lock_1": {"hypotheses_tried": 4}}},
    )
    assert "ral         latch_lock_2           demo lock 1        4/10     3/10" in result.table()
    assert result.to_json()["augmentation"] == {"latch_lock_1": {"hypotheses_tried": 4}}


def test_a_trial_worker_drops_its_scene_files_when_closed() -> None:
    policy = Path(__file__).parent / "real" / "data" / "latch_lock_1_policy.json"
    worker = RalWorker(1, {}, {"default": str(policy)})
    scenes = worker.scenes
    (scenes / "a_trial.toml").write_text("")
    worker.close()
    assert not scenes.exists()

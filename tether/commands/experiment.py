"""``tether experiment NAME``: reproduce one of the papers' tables in sim, print ours beside
the paper's, and save JSON (with every trial) and a PNG.

``ral-*`` are the RA-L paper's tables (``experiments/ral.py``); ``aug-*`` the augmentation
paper's opening experiments (``experiments/aug.py``), its grasping one (``aug-grasp
--model ours.pt [--wo-model wo.pt] [--grasp-demo grasp.mcap]``,
``experiments/aug_grasp.py``) and its full tasks, the grasp then the opening (``aug-full``
and ``aug-drawer-full --model ours.pt [--grasp-demo grasp.mcap]``,
``experiments/aug_full.py``). ``sweep --specs DIR (--policy FILE |
--demo DEMO --method M)`` runs one policy on every mechanism spec in a folder, a row per spec
(``experiments/sweep.py``). ``--cluster ADDRESS`` runs the trials on a Ray cluster
(``experiments/cluster.py``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from experiments.ral import ExperimentConfig
    from experiments.results import ExperimentResult

#: The papers' trials per table cell. The cabinet's 15 trials per compartment are spread over
#: three grasp locations (RA-L Sec. VII-E), so 5 per cell.
PAPER_TRIALS = {
    "ral-transfer": 10,
    "ral-orientation": 10,
    "ral-cabinet": 5,
    "ral-geometric": 10,
    "aug-open": 10,
    "aug-drawer": 10,
    "aug-chain": 10,
    "aug-grasp": 10,
    "aug-full": 10,
    "aug-drawer-full": 10,
}
NAMES = (*PAPER_TRIALS, "sweep")
SWEEP_TRIALS = 10


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("experiment", help="reproduce a paper's table in sim")
    parser.add_argument("name", choices=NAMES)
    parser.add_argument(
        "--trials", type=int, help="trials per table cell (default: the paper's; cabinet 5)"
    )
    parser.add_argument(
        "--jobs", type=int, default=2, help="worker processes (with --cluster local: its CPUs)"
    )
    parser.add_argument(
        "--cluster",
        metavar="ADDRESS",
        help="run the trials on a Ray cluster: auto, HOST:PORT, or local (a Ray instance of "
        "this host); needs tether[cluster]",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="seeds the demonstration and the trials"
    )
    parser.add_argument(
        "--out-dir", type=Path, default=Path("out/experiments"), help="for JSON, PNG, demos"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--view",
        action="store_true",
        help="watch the first worker's trials in the browser (tether view, needs tether[view])",
    )
    sweep = parser.add_argument_group("sweep")
    sweep.add_argument("--specs", type=Path, help="a folder of mechanism spec .toml files")
    sweep.add_argument("--policy", type=Path, help="the policy file to run on each")
    sweep.add_argument("--demo", type=Path, help="a demonstration to learn --method from")
    sweep.add_argument("--method", default="ours", help="with --demo: ours, dmp, ... (ours)")
    grasp = parser.add_argument_group("aug-grasp, aug-full, aug-drawer-full")
    grasp.add_argument("--model", type=Path, help="our detector (tether vision train)")
    grasp.add_argument(
        "--wo-model", type=Path, help="the same network trained on the demonstration alone"
    )
    grasp.add_argument(
        "--grasp-demo", type=Path, help="the grasp demonstration (default: recorded anew)"
    )
    grasp.add_argument(
        "--save-frames", type=Path, metavar="DIR", help="a strip of wrist frames per trial"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    result = _run(args, _config(args))
    json_path, png_path = result.save(args.out_dir)
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print(result.table())
        print(f"wrote {json_path} and {png_path}")
    return 0


def _config(args: argparse.Namespace) -> ExperimentConfig:
    from experiments.ral import ExperimentConfig

    default = SWEEP_TRIALS if args.name == "sweep" else PAPER_TRIALS.get(args.name, 10)
    trials = default if args.trials is None else args.trials
    if not 1 <= trials <= 1000:
        raise ValueError(f"--trials: {trials} outside [1, 1000]")
    if not 1 <= args.jobs <= 64:
        raise ValueError(f"--jobs: {args.jobs} outside [1, 64]")
    if args.cluster is not None and not args.cluster.strip():
        raise ValueError("--cluster: an empty address (try auto, HOST:PORT or local)")
    if args.view and args.cluster is not None:
        raise ValueError("--view: watches a local worker; leave it out with --cluster")
    return ExperimentConfig(trials, args.jobs, args.seed, args.out_dir, args.cluster, args.view)


def _run(args: argparse.Namespace, config: ExperimentConfig) -> ExperimentResult:
    from experiments.aug import EXPERIMENTS as AUG
    from experiments.ral import EXPERIMENTS

    if args.name == "aug-grasp":
        return _aug_grasp(args, config)
    if args.name in ("aug-full", "aug-drawer-full"):
        from experiments.aug_full import EXPERIMENTS as FULL

        if args.model is None:
            raise ValueError(f"{args.name}: --model (our trained detector) is required")
        return FULL[args.name](config, args.model, args.grasp_demo, args.save_frames)
    if args.name == "sweep":
        from experiments.sweep import run_sweep

        if args.specs is None:
            raise ValueError("sweep: --specs DIR is required")
        return run_sweep(args.specs, config, args.policy, args.demo, args.method)
    if args.specs or args.policy or args.demo:
        raise ValueError(f"{args.name}: --specs, --policy and --demo are for sweep")
    return {**EXPERIMENTS, **AUG}[args.name](config)


def _aug_grasp(args: argparse.Namespace, config: ExperimentConfig) -> ExperimentResult:
    from experiments.aug_grasp import run_aug_grasp

    if args.model is None:
        raise ValueError("aug-grasp: --model (our trained detector) is required")
    models = {"ours": args.model}
    if args.wo_model is not None:
        models["wo_aug"] = args.wo_model
    return run_aug_grasp(config, models, args.grasp_demo, args.save_frames)

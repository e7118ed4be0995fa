"""``tether experiment NAME``: reproduce one of the papers' tables in sim, print ours beside
the paper's, and save JSON (with every trial) and a PNG.

``ral-*`` are the RA-L paper's tables (``experiments/ral.py``); ``aug-*`` the augmentation
paper's opening experiments (``experiments/aug.py``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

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
}
NAMES = tuple(PAPER_TRIALS)


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("experiment", help="reproduce a paper's table in sim")
    parser.add_argument("name", choices=NAMES)
    parser.add_argument(
        "--trials", type=int, help="trials per table cell (default: the paper's; cabinet 5)"
    )
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument(
        "--seed", type=int, default=0, help="seeds the demonstration and the trials"
    )
    parser.add_argument(
        "--out-dir", type=Path, default=Path("out/experiments"), help="for JSON, PNG, demos"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from experiments.aug import EXPERIMENTS as AUG
    from experiments.ral import EXPERIMENTS, ExperimentConfig

    trials = PAPER_TRIALS[args.name] if args.trials is None else args.trials
    if not 1 <= trials <= 1000:
        raise ValueError(f"--trials: {trials} outside [1, 1000]")
    if not 1 <= args.jobs <= 64:
        raise ValueError(f"--jobs: {args.jobs} outside [1, 64]")
    config = ExperimentConfig(trials, args.jobs, args.seed, args.out_dir)
    result = {**EXPERIMENTS, **AUG}[args.name](config)
    json_path, png_path = result.save(args.out_dir)
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print(result.table())
        print(f"wrote {json_path} and {png_path}")
    return 0

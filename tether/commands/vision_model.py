"""``tether vision train`` and ``tether vision eval``: the grasp detector of the augmentation
paper (``vision.detector``), trained on dataset folders and scored on one.

``tether vision train --data DIR [--data DIR2 ...] --out model.pt [--device cpu|cuda]
[--epochs N] [--batch-size N] [--inputs rgbd|rgb]`` trains a fresh detector (progress on
stderr) and writes the model with its detector and training configs, the datasets' manifests
and the loss history.

``tether vision eval --model model.pt --data DIR [--json]`` prints AP50 and the median and
90th percentile of the yaw error of the grasps it found.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

#: One thread by default: on a 2-core host that other processes share, two were 5-6x slower
#: than one (``tether bench vision`` measures both; vision/detector.py has the numbers).
THREADS_HELP = "torch CPU threads (1; more pays only on an otherwise idle host)"


def add_model_commands(commands: argparse._SubParsersAction) -> None:
    """Add ``train`` and ``eval`` to ``tether vision``'s commands."""
    train = commands.add_parser("train", help="train the grasp detector on dataset folders")
    train.add_argument(
        "--data",
        type=Path,
        action="append",
        required=True,
        metavar="DIR",
        help="a dataset folder (repeat for more)",
    )
    train.add_argument("--out", type=Path, required=True, help="the model file to write")
    train.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N (cpu)")
    train.add_argument("--epochs", type=int, help="passes over the data (default: the config's)")
    train.add_argument("--batch-size", type=int, help="images per step (default: the config's)")
    train.add_argument("--seed", type=int, default=0, help="seed of the weights and the data")
    train.add_argument(
        "--inputs",
        choices=("rgbd", "rgb"),
        default="rgbd",
        help="colour and inverse depth (rgbd), or colour alone as in the paper (rgb)",
    )
    train.add_argument("--threads", type=int, default=1, help=THREADS_HELP)
    train.add_argument("--json", action="store_true", help="print the summary as JSON")
    train.set_defaults(run=run_train)

    evaluate = commands.add_parser("eval", help="AP50 and yaw error of a model on a dataset")
    evaluate.add_argument("--model", type=Path, required=True, help="a model file (train's)")
    evaluate.add_argument("--data", type=Path, required=True, metavar="DIR")
    evaluate.add_argument("--iou", type=float, default=0.5, help="IoU of a match (0.5)")
    evaluate.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N (cpu)")
    evaluate.add_argument("--threads", type=int, default=1, help=THREADS_HELP)
    evaluate.add_argument("--json", action="store_true", help="print one JSON object")
    evaluate.set_defaults(run=run_eval)


def _positive(name: str, value: int | None) -> None:
    if value is not None and value < 1:
        raise ValueError(f"{name}: {value} is not a positive number")


def run_train(args: argparse.Namespace) -> int:
    from vision.detector import DetectorConfig
    from vision.training import TrainConfig, train

    _positive("--epochs", args.epochs)
    _positive("--batch-size", args.batch_size)
    _positive("--threads", args.threads)
    overrides = {
        "epochs": args.epochs,
        "batch_size": args.batch_size,
        "threads": args.threads,
        "device": args.device,
        "seed": args.seed,
    }
    config = TrainConfig.model_validate({k: v for k, v in overrides.items() if v is not None})
    detector = DetectorConfig(inputs=args.inputs)
    summary = train(args.data, args.out, config, progress=True, detector_config=detector)
    if args.json:
        print(json.dumps(summary.to_json()))
    else:
        print(
            f"{summary.images} images ({summary.negatives} without a grasp), "
            f"{summary.epochs} epochs in {summary.seconds / 60:.1f} min, "
            f"final loss {summary.final_loss:.4f}; wrote {summary.out_path}"
        )
    return 0


def run_eval(args: argparse.Namespace) -> int:
    import torch

    from vision.dataset import read_dataset
    from vision.evaluation import evaluate
    from vision.training import load_model

    _positive("--threads", args.threads)
    if not 0.0 < args.iou <= 1.0:
        raise ValueError(f"--iou: {args.iou} outside (0, 1]")
    if not args.model.is_file():
        raise ValueError(f"--model: {args.model} does not exist")
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"--device {args.device}: CUDA is not available here")
    torch.set_num_threads(args.threads)
    model, _ = load_model(args.model, args.device)
    result = evaluate(model, read_dataset(args.data), iou=args.iou, progress=not args.json)
    if args.json:
        print(json.dumps(result.to_json()))
        return 0

    def deg(value: float | None) -> str:
        return "-" if value is None else f"{value:.1f}°"

    ap = "-" if result.ap50 is None else f"{result.ap50:.3f}"
    print(f"AP{round(result.iou_threshold * 100)} {ap}")
    print(
        f"yaw error median {deg(result.yaw_error_median_deg)}, p90 {deg(result.yaw_error_p90_deg)}"
    )
    print(
        f"{result.images} images, {result.grasps} grasps: {result.true_positives} found, "
        f"{result.missed} missed, {result.false_positives} false detections"
    )
    return 0

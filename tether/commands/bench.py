"""``tether bench <name>``: benchmarks that print numbers (``--json`` for one JSON object)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("bench", help="run a benchmark and print its numbers")
    names = parser.add_subparsers(dest="bench", required=True, metavar="BENCH")
    sim = names.add_parser("sim", help="rig steps per second under the impedance controller")
    sim.add_argument("--seconds", type=float, default=10.0, help="sim time to run [s]")
    sim.add_argument("--scene", default="empty", help="scene name or spec file")
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.set_defaults(run=_run_sim)
    loop = names.add_parser("loop", help="the daemon's 1 kHz loop: period, jitter, memory")
    loop.add_argument("--seconds", type=float, default=10.0, help="measured wall time [s]")
    loop.add_argument("--camera", action="store_true", help="render and publish the camera too")
    loop.add_argument("--no-record", action="store_true", help="without a recording")
    loop.add_argument("--no-slow-subscriber", action="store_true", help="without the slow one")
    _add_realtime_priority(loop)
    loop.add_argument("--switch-interval-us", type=float, default=200.0)
    loop.add_argument(
        "--processes",
        choices=("one", "split"),
        help="the daemon's layout (tether controller --processes; default split). With "
        "--backend franka: hold through the daemon, with a 1 kHz counter thread beside it",
    )
    loop.add_argument("--json", action="store_true", help="print one JSON object")
    loop.add_argument(
        "--backend", choices=["sim", "franka"], default="sim", help="the sim daemon, or libfranka"
    )
    loop.add_argument("--robot-ip", default="127.0.0.1", help="franka: the robot (or franky-sim)")
    loop.add_argument(
        "--franky-sim", action="store_true", help="franka: start franky-sim on --robot-ip first"
    )
    loop.set_defaults(run=_run_loop)
    _add_tick_parser(names)
    latency = names.add_parser("latency", help="state and command latency through zenoh")
    latency.add_argument("--seconds", type=float, default=5.0, help="measured wall time [s]")
    latency.add_argument("--json", action="store_true", help="print one JSON object")
    latency.add_argument(
        "--processes",
        choices=("one", "split"),
        default="split",
        help="the daemon's layout (tether controller --processes)",
    )
    _add_realtime_priority(latency)
    latency.set_defaults(run=_run_latency)
    fuzz = names.add_parser(
        "fuzz", help="fuzzed payloads on every key of a daemon: crashes, unanswered, misapplied"
    )
    fuzz.add_argument("--count", type=int, default=100_000, help="payloads to send")
    fuzz.add_argument("--rate-hz", type=float, default=250.0, help="payloads per second, at most")
    fuzz.add_argument("--seed", type=int, default=0, help="seed of the payload generator")
    fuzz.add_argument("--timeout-s", type=float, default=10.0, help="each query's timeout [s]")
    fuzz.add_argument(
        "--connect",
        metavar="ENDPOINT",
        help="fuzz the daemon here (default: a sim daemon of its own)",
    )
    fuzz.add_argument("--idle-s", type=float, default=5.0, help="idle window measured first [s]")
    fuzz.add_argument("--no-floor", action="store_true", help="skip the host floor measurement")
    fuzz.add_argument("--json", action="store_true", help="print one JSON object")
    fuzz.set_defaults(run=_run_fuzz)
    ipc = names.add_parser(
        "ipc", help="1 kHz state records between processes: shared-memory ring vs pickled pipe"
    )
    ipc.add_argument("--seconds", type=float, default=5.0, help="per channel [s]")
    ipc.add_argument("--json", action="store_true", help="print one JSON object")
    ipc.set_defaults(run=_run_ipc)
    cluster = names.add_parser(
        "cluster", help="the same trials on the local pool and on a Ray cluster: wall times"
    )
    cluster.add_argument("--trials", type=int, default=30, help="a multiple of 5 (30)")
    cluster.add_argument("--jobs", type=int, default=2, help="workers on each side (2)")
    cluster.add_argument(
        "--cluster", default="local", metavar="ADDRESS", help="a Ray address, or local (local)"
    )
    cluster.add_argument("--json", action="store_true", help="print one JSON object")
    cluster.set_defaults(run=_run_cluster)
    _add_vision(names)
    _add_servo(names)


def _add_vision(names: argparse._SubParsersAction) -> None:
    vision = names.add_parser(
        "vision", help="the grasp detector: inference per frame, training step, projections"
    )
    vision.add_argument("--frames", type=int, default=30, help="timed inferences (30)")
    vision.add_argument("--steps", type=int, default=6, help="timed training steps (6)")
    vision.add_argument("--threads", type=int, help="torch threads (default: the CPU count)")
    vision.add_argument(
        "--backbone", choices=["compact", "mobilenet_v3_small"], help="(default: the config's)"
    )
    vision.add_argument("--json", action="store_true", help="print one JSON object")
    vision.set_defaults(run=_run_vision)


def _add_servo(names: argparse._SubParsersAction) -> None:
    servo = names.add_parser(
        "servo", help="the grasp servo on a sim daemon: camera frame to twist sent"
    )
    servo.add_argument("--demo", type=Path, required=True, help="a grasp demonstration")
    servo.add_argument("--model", type=Path, help="a trained detector (default: an untrained one)")
    servo.add_argument("--runs", type=int, default=3, help="servo runs, each from a free start")
    servo.add_argument("--json", action="store_true", help="print one JSON object")
    servo.set_defaults(run=_run_servo)


def _print(result: dict[str, object], as_json: bool) -> None:
    if as_json:
        print(json.dumps(result))
        return
    for key, value in result.items():
        print(f"{key:>26}: {value}")


def _check_seconds(seconds: float) -> None:
    if not 0 < seconds <= 3600:
        raise ValueError(f"--seconds: {seconds} outside (0, 3600]")


def _run_loop(args: argparse.Namespace) -> int:
    from tether.bench.loop import run_loop_bench

    _check_seconds(args.seconds)
    if args.backend == "franka" and args.processes is not None:
        from tether.bench.franka import run_franka_daemon_bench

        result = run_franka_daemon_bench(
            args.seconds, args.robot_ip, args.franky_sim, args.processes
        )
        _print(result, args.json)
        return 0
    if args.backend == "franka":
        from tether.bench.franka import run_franka_loop_bench

        _print(run_franka_loop_bench(args.seconds, args.robot_ip, args.franky_sim), args.json)
        return 0
    result = run_loop_bench(
        args.seconds,
        camera=args.camera,
        record=not args.no_record,
        slow_subscriber=not args.no_slow_subscriber,
        realtime_priority=args.realtime_priority,
        processes=args.processes or "split",
        switch_interval_us=args.switch_interval_us,
    )
    _print(result, args.json)
    return 0


def _add_realtime_priority(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--realtime-priority",
        type=int,
        help="SCHED_FIFO of the loop (0: off; default: the daemon's, off for the sim)",
    )


def _run_latency(args: argparse.Namespace) -> int:
    from tether.bench.latency import run_latency_bench

    _check_seconds(args.seconds)
    result = run_latency_bench(
        args.seconds, processes=args.processes, realtime_priority=args.realtime_priority
    )
    _print(result, args.json)
    return 0


def _add_tick_parser(names: argparse._SubParsersAction) -> None:
    tick = names.add_parser(
        "tick", help="the loop's tick beside the bare rig tick, alternating in one process"
    )
    tick.add_argument("--blocks", type=int, default=20, help="blocks of 300 ticks of each")
    tick.add_argument("--json", action="store_true", help="print one JSON object")
    tick.set_defaults(run=_run_tick)


def _run_tick(args: argparse.Namespace) -> int:
    from tether.bench.loop_tick import measure_loop_tick

    if not 1 <= args.blocks <= 10_000:
        raise ValueError(f"--blocks: {args.blocks} outside [1, 10000]")
    _print(measure_loop_tick(args.blocks), args.json)
    return 0


def _run_sim(args: argparse.Namespace) -> int:
    from tether.bench.sim import run_sim_bench

    if not 0 < args.seconds <= 3600:
        raise ValueError(f"--seconds: {args.seconds} outside (0, 3600]")
    _print(run_sim_bench(args.seconds, args.scene), args.json)
    return 0


def _run_fuzz(args: argparse.Namespace) -> int:
    from tether.bench.fuzz import run_fuzz_bench, table

    if not 1 <= args.count <= 10_000_000:
        raise ValueError(f"--count: {args.count} outside [1, 10000000]")
    if not 0 < args.rate_hz <= 10_000:
        raise ValueError(f"--rate-hz: {args.rate_hz} outside (0, 10000]")
    if not 0 < args.timeout_s <= 60:
        raise ValueError(f"--timeout-s: {args.timeout_s} outside (0, 60]")
    if not 0 < args.idle_s <= 600:
        raise ValueError(f"--idle-s: {args.idle_s} outside (0, 600]")
    result = run_fuzz_bench(
        args.count,
        rate_hz=args.rate_hz,
        seed=args.seed,
        connect=args.connect,
        timeout_s=args.timeout_s,
        idle_s=args.idle_s,
        floor=not args.no_floor,
    )
    print(json.dumps(result) if args.json else table(result))
    clean = result["crashes"] == 0 and result["unanswered"] == 0 and result["misapplied"] == 0
    return 0 if clean else 1


def _run_ipc(args: argparse.Namespace) -> int:
    from tether.bench.ipc import run_ipc_bench

    _check_seconds(args.seconds)
    _print(run_ipc_bench(args.seconds), args.json)
    return 0


def _run_cluster(args: argparse.Namespace) -> int:
    from tether.bench.cluster import run_cluster_bench

    if not 1 <= args.jobs <= 64:
        raise ValueError(f"--jobs: {args.jobs} outside [1, 64]")
    if not 5 <= args.trials <= 1000:
        raise ValueError(f"--trials: {args.trials} outside [5, 1000]")
    _print(run_cluster_bench(args.trials, args.jobs, args.cluster), args.json)
    return 0


def _run_vision(args: argparse.Namespace) -> int:
    from tether.bench.vision import run_vision_bench

    if not 1 <= args.frames <= 10_000:
        raise ValueError(f"--frames: {args.frames} outside [1, 10000]")
    if not 1 <= args.steps <= 1000:
        raise ValueError(f"--steps: {args.steps} outside [1, 1000]")
    if args.threads is not None and not 1 <= args.threads <= 256:
        raise ValueError(f"--threads: {args.threads} outside [1, 256]")
    _print(run_vision_bench(args.frames, args.steps, args.threads, args.backbone), args.json)
    return 0


def _run_servo(args: argparse.Namespace) -> int:
    from tether.bench.servo import run_servo_bench

    if not 1 <= args.runs <= 100:
        raise ValueError(f"--runs: {args.runs} outside [1, 100]")
    _print(run_servo_bench(args.demo, args.model, args.runs), args.json)
    return 0

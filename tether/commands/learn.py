"""``tether learn --demo demo.mcap --out policy.json``: the RA-L pipeline on a recording.

Segments the demonstration at zero-velocity crossings, extracts one ECE per segment
(m̂ from its ends, f̂ by eq. 1) and writes the hybrid automaton as a policy file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("learn", help="learn a policy from a demonstration")
    parser.add_argument("--demo", type=Path, required=True, help="demonstration MCAP")
    parser.add_argument("--out", type=Path, required=True, help="policy JSON to write")
    parser.add_argument("--plot", type=Path, help="also draw the segmented demo (PNG)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from learning.demonstration import load_demonstration
    from learning.plots import plot_learned_demo
    from learning.ral import learn_policy

    if not args.demo.is_file():
        raise ValueError(f"--demo: {args.demo} does not exist")
    demo = load_demonstration(args.demo)
    warning = demo.not_opened_warning(args.demo)
    if warning is not None:
        print(f"tether learn: {warning}", file=sys.stderr)
    source: dict[str, object] = {"demo": str(args.demo)}
    source |= {k: demo.metadata[k] for k in ("scene", "teacher", "seed") if k in demo.metadata}
    policy = learn_policy(demo.times_s, demo.positions, demo.forces_base, source)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    policy.save(args.out)
    print(f"{len(policy.eces)} ECEs from {args.demo} ({len(demo)} samples):")
    for i, (ece, seg) in enumerate(zip(policy.eces, policy.source["segments"], strict=True), 1):
        m = ", ".join(f"{v:+.2f}" for v in ece.motion)
        f = ", ".join(f"{v:+.2f}" for v in ece.force)
        span = f"{seg['start_s']:.2f}-{seg['end_s']:.2f} s, {seg['travel_m'] * 1e3:.0f} mm"
        print(f"  ECE {i}: m̂ = [{m}]  f̂ = [{f}]  {span}")
    print(f"wrote {args.out}")
    if args.plot is not None:
        plot_learned_demo(demo, policy.eces, args.plot, str(args.demo))
        print(f"wrote {args.plot}")
    return 0

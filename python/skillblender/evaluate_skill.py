"""Measures a frozen policy with the evaluation protocol of `sb-eval`, through the binding: one
implementation of the protocols (Rust, `sb_blend::eval`), so Python and `sb-eval` report the same
numbers for the same seed.

    python -m skillblender.evaluate_skill h1_reaching [--policy DIR] [--rollouts 20] [--seed 0]
    python -m skillblender.evaluate_skill h1_walking --commands grid --plot grid.png
    python -m skillblender.evaluate_skill far_reach --policy scripted

    import skillblender as sb
    m = sb.evaluate("h1_walking", command_grid=True, rollouts=100)
    m["commands"]["yaw_rate_error"], m["falls"]

The protocol (official evaluation settings: no observation noise, no friction randomisation, no
pushes; action delay, action noise and base-mass randomisation on; deterministic actions) and the
metric of every env are described by `sb-eval --help` and docs/deviations.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .evaluation import evaluate, plot_command_grid


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("env", help="a skill (h1_walking, h1_reaching, …) or a task (far_reach, box_push)")
    p.add_argument("--policy", help="policy directory (default: the shipped one), or `scripted` for a task")
    p.add_argument("--skills-dir", help="the skills a scripted blender drives (default: the shipped ones)")
    p.add_argument("--rollouts", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, help="worker threads (default: all cores)")
    p.add_argument("--command", type=float, nargs=2, metavar=("VX", "VY"), help="walking: one fixed command (m/s)")
    p.add_argument("--commands", choices=["grid"], help="walking: the command-grid protocol")
    p.add_argument("--json", type=Path, help="also write the metrics here")
    p.add_argument(
        "--plot",
        type=Path,
        metavar="PNG",
        help="with --commands grid: heat maps of the per-command bias (mean v − cmd) and falls",
    )
    args = p.parse_args(argv)
    if args.plot and args.commands != "grid":
        p.error("--plot draws the command grid: add --commands grid")
    try:
        m = evaluate(
            args.env,
            args.policy,
            rollouts=args.rollouts,
            seed=args.seed,
            threads=args.threads,
            command=args.command,
            command_grid=args.commands == "grid",
            skills_dir=args.skills_dir,
        )
    except (ValueError, KeyError, OSError) as e:
        print(f"error: {e.args[0] if e.args else e}", file=sys.stderr)
        return 2
    text = json.dumps(m, indent=2)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    if args.plot:
        print(f"wrote {plot_command_grid(m, args.plot)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Where a walking policy's command-grid error comes from: achieved against commanded velocity.

    sb-eval --skill h1_walking --policy <dir> --commands grid --rollouts 100 --seed 1 --json grid.json
    python bench/walking_grid_plot.py grid.json [other.json …] [--label A --label B] [--plot grid.png]

`sb-eval`'s grid protocol holds each of 45 commands (vx × vy × ωz) for 2–4 s and reports one mean
per component; this splits it by the commanded value of each component (the other two averaged
over the grid): the settled mean velocity per cell (the **bias**: how far the robot's average
motion is from the command) and the mean |v − cmd| per step (bias plus the within-stride sway).
A policy that tracks on average but sways shows a small bias and a large error; one that
under-tracks the range's ends shows a bias that grows towards them. Several files draw side by
side (a change measured before and after). One policy's bias per grid cell, as heat maps:
`python -m skillblender.evaluate_skill h1_walking --commands grid --plot grid.png`.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

COMPONENTS = (("vx", "m/s"), ("vy", "m/s"), ("ωz", "rad/s"))
ERROR_KEYS = ("vx_error", "vy_error", "yaw_rate_error")


def load_cells(path: Path) -> list[dict]:
    try:
        data = json.loads(path.read_text())
        return data["commands"]["cells"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        sys.exit(f"error: {path} is not an `sb-eval --commands grid --json` file ({e})")


def by_command(cells: list[dict], k: int) -> list[tuple[float, float, float, float]]:
    """Per commanded value of component k: (command, mean velocity, mean bias, mean |error|)."""
    rows = []
    for c in sorted({cell["command"][k] for cell in cells}):
        sel = [cell for cell in cells if abs(cell["command"][k] - c) < 1e-6]
        v = float(np.mean([cell["velocity_mean"][k] for cell in sel]))
        err = float(np.mean([cell[ERROR_KEYS[k]] for cell in sel]))
        rows.append((c, v, v - c, err))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("grids", nargs="+", type=Path, help="sb-eval --commands grid --json files")
    ap.add_argument("--label", action="append", help="one name per file (default: the file names)")
    ap.add_argument("--plot", type=Path, help="write a PNG: achieved against commanded, per component")
    args = ap.parse_args()
    labels = args.label or [p.stem for p in args.grids]
    if len(labels) != len(args.grids):
        sys.exit(f"error: {len(labels)} --label for {len(args.grids)} files")
    runs = [(label, load_cells(p)) for label, p in zip(labels, args.grids)]

    for label, cells in runs:
        print(f"## {label}")
        for k, (name, unit) in enumerate(COMPONENTS):
            print(f"| {name} cmd ({unit}) | achieved | bias | mean \\|{name} − cmd\\| |")
            print("|---|---|---|---|")
            for c, v, bias, err in by_command(cells, k):
                print(f"| {c:+.2f} | {v:+.3f} | {bias:+.3f} | {err:.3f} |")
            print()

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex="col")
        for k, (name, unit) in enumerate(COMPONENTS):
            top, bottom = axes[0, k], axes[1, k]
            lo, hi = None, None
            for i, (label, cells) in enumerate(runs):
                color = f"C{i}"
                rows = by_command(cells, k)
                cmd = np.array([r[0] for r in rows])
                top.plot(cmd, [r[1] for r in rows], "o-", color=color, label=label)
                # Every cell, so the spread over the other two components shows.
                top.scatter([c["command"][k] for c in cells], [c["velocity_mean"][k] for c in cells], s=6,
                            alpha=0.3, color=color)
                bottom.plot(cmd, [r[3] for r in rows], "o-", color=color, label=f"{label}: mean |error|")
                bottom.plot(cmd, [abs(r[2]) for r in rows], "x--", color=color, label=f"{label}: |bias|")
                lo, hi = cmd.min() if lo is None else min(lo, cmd.min()), cmd.max() if hi is None else max(hi, cmd.max())
            top.plot([lo, hi], [lo, hi], "k:", lw=1, label="achieved = command")
            top.set_title(f"{name}: mean per command (dots: grid cells)", fontsize=10)
            top.set_ylabel(f"achieved {name} ({unit})")
            bottom.axhline(0.15 if k == 2 else 0.10, color="r", lw=0.8, ls=":", label="issue 10 target")
            bottom.set_xlabel(f"commanded {name} ({unit})")
            bottom.set_ylabel(f"({unit})")
            bottom.set_ylim(bottom=0)
            top.legend(fontsize=7)
            bottom.legend(fontsize=7)
        fig.suptitle("walking command grid: where the error comes from (sb-eval --commands grid)")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()

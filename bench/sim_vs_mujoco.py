#!/usr/bin/env python3
"""Physics throughput of sb-sim against MuJoCo on the same URDF, in one run, as ratios.

Builds and runs the Rust bench (`cargo run --release --example sim_bench`), then MuJoCo's
`rollout` on `assets/h1/h1.urdf` (bench/mujoco_h1.py) at the same dt, threads and world counts,
and prints a markdown table. MuJoCo is installed into the running interpreter if missing
(`pip install mujoco`): it is a benchmark-only dependency.

    python bench/sim_vs_mujoco.py [--repeats 5] [--out docs/sim-benchmark.md]
"""

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def ensure_mujoco():
    try:
        import mujoco  # noqa: F401
    except ImportError:
        subprocess.check_call([sys.executable, "-m", "pip", "install", "-q", "mujoco", "numpy"])


def rapier_records(repeats, seconds):
    cmd = [
        "cargo",
        "run",
        "-q",
        "--release",
        "-p",
        "sb-sim",
        "--example",
        "sim_bench",
        "--",
        "--repeats",
        str(repeats),
        "--seconds",
        str(seconds),
    ]
    out = subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def mujoco_records(dt, repeats):
    path = os.path.join(REPO, "target", "mujoco_bench.json")
    cmd = [
        sys.executable,
        os.path.join(REPO, "bench", "mujoco_h1.py"),
        "--dt",
        str(dt),
        "--repeats",
        str(repeats),
        "--json",
        path,
    ]
    subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, text=True)
    with open(path) as f:
        return json.load(f)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=5, help="timed repeats per cell (median, min, max)")
    p.add_argument("--seconds", type=float, default=1.5, help="seconds per rapier repeat")
    p.add_argument("--out", help="also write the markdown report to this file")
    args = p.parse_args()
    ensure_mujoco()
    import mujoco

    ours = rapier_records(args.repeats, args.seconds)
    dt = ours[0]["dt"]
    peer = {(r["threads"], r["worlds"]): r for r in mujoco_records(dt, args.repeats)}
    lines = [
        f"Measured {datetime.date.today()} on {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores; MuJoCo {mujoco.__version__}; dt {dt} s (sb-sim: 2 substeps, "
        "4 PGS sweeps, implicit PD motors; MuJoCo: implicitfast, position actuators, same boxes). "
        "Both hold the default pose and reset every simulated second. Median of "
        f"{args.repeats} runs (min–max).",
        "",
        "| worlds | threads | sb-sim physics steps/s | MuJoCo physics steps/s | sb-sim / MuJoCo | sb-sim policy steps/s (50 Hz) |",
        "|---|---|---|---|---|---|",
    ]
    single = {r["worlds"]: r["steps_per_s_median"] for r in ours if r["threads"] == 1}
    for r in ours:
        m = peer[(r["threads"], r["worlds"])]
        lines.append(
            f"| {r['worlds']} | {r['threads']} | {r['steps_per_s_median']:,.0f} ({r['min']:,.0f}–{r['max']:,.0f}) "
            f"| {m['steps_per_s_median']:,.0f} ({m['min']:,.0f}–{m['max']:,.0f}) "
            f"| {r['steps_per_s_median'] / m['steps_per_s_median']:.3f} "
            f"| {r['policy_steps_per_s_median']:,.0f} |"
        )
    scaling = [
        f"{w} worlds {r['steps_per_s_median'] / single[w]:.2f}×"
        for r in ours
        if r["threads"] == 2
        for w in [r["worlds"]]
    ]
    lines += ["", "sb-sim 2-thread scaling: " + ", ".join(scaling) + "."]
    report = "\n".join(lines)
    print(report)
    if args.out:
        with open(os.path.join(REPO, args.out) if not os.path.isabs(args.out) else args.out, "w") as f:
            f.write(report + "\n")


if __name__ == "__main__":
    main()

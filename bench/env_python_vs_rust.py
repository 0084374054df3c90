#!/usr/bin/env python3
"""Policy steps/s of a skill env through Python (zero-copy `skillblender.VecEnv.step`) against the
raw Rust loop (`cargo run --release --example env_bench`), same env, envs, threads and zero actions.

    python bench/env_python_vs_rust.py [--env h1_walking] [--num-envs 64] [--threads 2] [--seconds 5]
"""

import argparse
import os
import re
import subprocess
import time

import numpy as np
import skillblender as sb

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def python_run(env_name, n, threads, seconds):
    """(env steps/s through `VecEnv.step`, the share of that wall time spent outside the Rust step).
    The second figure is the binding's overhead measured inside one process, immune to the
    machine's speed drifting between runs."""
    env = sb.make(env_name, n, seed=0, threads=threads)
    env.reset()
    a = np.zeros((n, env.num_actions), np.float32)
    for _ in range(20):
        env.step(a)
    steps, inside0, t0 = 0, env._env.step_seconds, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step(a)
        steps += n
    wall = time.perf_counter() - t0
    return steps / wall, 1.0 - (env._env.step_seconds - inside0) / wall


def python_rate(env_name, n, threads, seconds):
    return python_run(env_name, n, threads, seconds)[0]


def rust_rate(env_name, n, threads, seconds):
    out = subprocess.run(
        [
            "cargo",
            "run",
            "-q",
            "--release",
            "-p",
            "sb-sim",
            "--example",
            "env_bench",
            "--",
            env_name,
            str(n),
            str(threads),
            str(seconds),
        ],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return float(re.search(r"([\d.]+) env steps/s", out).group(1))


def paired(env_name, n, threads, seconds, repeats):
    """Python and Rust runs alternated (the order flipping every repeat), so a drift in machine speed
    hits both paths alike; returns the Python rates, the Rust rates, the per-pair ratios and the
    in-process overhead of each Python run."""
    py, rs, overhead = [], [], []
    for i in range(repeats):
        for path in ("python", "rust") if i % 2 == 0 else ("rust", "python"):
            if path == "python":
                rate, over = python_run(env_name, n, threads, seconds)
                py.append(rate)
                overhead.append(over)
            else:
                rs.append(rust_rate(env_name, n, threads, seconds))
    return py, rs, [a / b for a, b in zip(py, rs)], overhead


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="h1_walking")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args()
    py, rs, ratios, over = (
        sorted(v) for v in paired(args.env, args.num_envs, args.threads, args.seconds, args.repeats)
    )
    m = args.repeats // 2
    print(
        f"{args.env}, {args.num_envs} envs, {args.threads} threads, zero actions, median of {args.repeats} alternated pairs:"
    )
    print(f"  raw Rust loop : {rs[m]:8.0f} env steps/s (min {rs[0]:.0f}, max {rs[-1]:.0f})")
    print(f"  through Python: {py[m]:8.0f} env steps/s (min {py[0]:.0f}, max {py[-1]:.0f})")
    print(f"  Python / Rust : {ratios[m]:.3f} (pairs: min {ratios[0]:.3f}, max {ratios[-1]:.3f})")
    print(
        f"  time outside the Rust step, same process: {100 * over[m]:.2f} % (min {100 * over[0]:.2f}, max {100 * over[-1]:.2f})"
    )


if __name__ == "__main__":
    main()

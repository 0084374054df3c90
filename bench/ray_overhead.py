#!/usr/bin/env python3
"""PPO iterations of `sb-train` at a skill's default config in one process and on Ray workers
(sb-train --workers N, a local Ray instance): collection and update time per iteration, env steps
per second, and the bytes that cross between learner and workers per iteration. Medians over
--iterations after one warm-up iteration.

    python bench/ray_overhead.py [--skill h1_walking] [--iterations 5]
"""

import argparse
import contextlib
import io
import json
import os
import statistics
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "python"))

# (label, workers, simulator threads per worker or of the one process)
SETUPS = [("1 process, 2 sim threads", 0, 2), ("Ray, 1 worker × 2 threads", 1, 2), ("Ray, 2 workers × 1 thread", 2, 1)]


def run(skill: str, workers: int, threads: int, iterations: int) -> dict:
    import torch
    from skillblender.build import build
    from skillblender.configs import train_config

    torch.set_num_threads(2)
    cfg = train_config(skill)
    _, rsl_env, runner = build(skill, cfg, 0, threads, workers=workers)
    from skillblender.ppo_loop import ppo_iterations

    times = []
    try:
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl's logger prints
            for done in ppo_iterations(runner, iterations + 1):
                times.append(
                    (done.collect_s, done.learn_s, getattr(rsl_env, "bytes_out", 0), getattr(rsl_env, "bytes_in", 0))
                )
        wall = time.perf_counter() - t0
    finally:
        if hasattr(rsl_env, "close"):
            rsl_env.close()
    times = times[1:]  # the first iteration warms up
    transitions = cfg["num_steps_per_env"] * cfg["num_envs"]
    collect = [c for c, _, _, _ in times]
    learn = [u for _, u, _, _ in times]
    return {
        "workers": workers,
        "threads": threads,
        "transitions": transitions,
        "collect_s": statistics.median(collect),
        "learn_s": statistics.median(learn),
        "iteration_s": statistics.median([c + u for c, u, _, _ in times]),
        "steps_per_s": transitions / statistics.median([c + u for c, u, _, _ in times]),
        "bytes_out": times[-1][2],
        "bytes_in": times[-1][3],
        "wall_s": wall,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--skill", default="h1_walking")
    p.add_argument("--iterations", type=int, default=5)
    a = p.parse_args()
    out = [{"setup": label, **run(a.skill, w, t, a.iterations)} for label, w, t in SETUPS]
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

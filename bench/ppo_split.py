#!/usr/bin/env python3
"""One PPO iteration of `sb-train` at a skill's or task's default config, split into simulation
(env step through Python), the skills' blend (tasks), policy forward (rsl-rl `act`, incl. the
critic and storage bookkeeping) and update (returns + gradient epochs). Median over --iterations
after one warm-up iteration.

    python bench/ppo_split.py [--skill h1_walking|far_reach] [--iterations 5] [--threads 2] [--set K=V]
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
# `--python-dir` picks the package (and so the extension build) before anything imports it.
_dir = sys.argv[sys.argv.index("--python-dir") + 1] if "--python-dir" in sys.argv[:-1] else os.path.join(REPO, "python")
sys.path.insert(0, _dir)


def run(skill="h1_walking", iterations=5, threads=2, overrides=()):
    """Per-iteration seconds of each part. `skill` may be a task (a blender): its env step is then
    split further into the skills' blend (Rust, `rsl.BlendingEnv.blended`) and the simulation.
    `overrides`: `--set`-style KEY=VALUE strings applied to the config."""
    import torch
    from skillblender.build import build
    from skillblender.configs import train_config
    from skillblender.settings import set_config

    torch.set_num_threads(threads)
    cfg = train_config(skill)
    cfg["eval"]["interval"] = 0
    for kv in overrides:
        set_config(cfg, kv)
    env, rsl_env, runner = build(skill, cfg, 0, threads)
    blend_s = [0.0]
    if hasattr(rsl_env, "blended"):
        inner = rsl_env.blended

        def timed(out):
            t = time.perf_counter()
            a = inner(out)
            blend_s[0] += time.perf_counter() - t
            return a

        rsl_env.blended = timed
    alg = runner.alg
    alg.train_mode()
    obs = rsl_env.get_observations()
    rows = []
    for it in range(iterations + 1):
        sim = fwd = 0.0
        blend_s[0] = 0.0
        with torch.inference_mode():
            for _ in range(cfg["num_steps_per_env"]):
                t0 = time.perf_counter()
                actions = alg.act(obs)
                t1 = time.perf_counter()
                obs, rewards, dones, extras = rsl_env.step(actions)
                t2 = time.perf_counter()
                alg.process_env_step(obs, rewards, dones, extras)
                t3 = time.perf_counter()
                fwd += (t1 - t0) + (t3 - t2)
                sim += t2 - t1
            t4 = time.perf_counter()
            alg.compute_returns(obs)
        with contextlib.redirect_stdout(io.StringIO()):
            alg.update()
        upd = time.perf_counter() - t4
        if it > 0:
            rows.append(
                {"simulation_s": sim - blend_s[0], "skills_s": blend_s[0], "policy_forward_s": fwd, "update_s": upd}
            )
    hold = cfg["actor"].get("hold", 1) if hasattr(rsl_env, "blended") else 1
    steps = cfg["num_steps_per_env"] * env.num_envs
    return {k: [r[k] for r in rows] for k in rows[0]} | {
        "transitions": steps,
        "env_steps": steps * hold,
        "skill": skill,
        "num_envs": env.num_envs,
        "threads": threads,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--skill", default="h1_walking")
    p.add_argument("--iterations", type=int, default=5)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override, as sb-train's")
    p.add_argument(
        "--python-dir",
        default=os.path.join(REPO, "python"),
        help="directory holding the skillblender package to measure (e.g. one built against stock rapier)",
    )
    p.add_argument("--json", action="store_true", help="print the per-iteration figures as one JSON line")
    a = p.parse_args()
    r = run(a.skill, a.iterations, a.threads, a.set)
    if a.json:
        print(json.dumps(r))
        return
    for k in ("simulation_s", "skills_s", "policy_forward_s", "update_s"):
        print(f"{k:18s} {statistics.median(r[k]):.3f} s (min {min(r[k]):.3f}, max {max(r[k]):.3f})")


if __name__ == "__main__":
    main()

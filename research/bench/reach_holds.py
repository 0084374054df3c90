#!/usr/bin/env python3
"""Falls of the reaching skill holding FarReach-like targets, from a standing start or from the
walking hand-over states reaching trains on (`init_walking_prob`). This measurement is why the
scripted walk-then-reach blenders stand still before reaching (docs/scripted-blenders.md).

    python bench/reach_holds.py [--policy assets/policies/h1_reaching] [--envs 64] [--seconds 6]

Both hands get the same offset from their rest wrist (x forward, y sideways with a random side per
env, z up) and hold it; no observation noise, pushes or friction randomisation, spawn heading 0.
"""
import argparse

import numpy as np
import skillblender as sb
from skillblender.export import load_policy
from skillblender.paths import policies_dir

CASES = {"x+0.15 z+0.5": (0.15, 0.0, 0.5), "x+0.15 y±0.2 z+0.5": (0.15, 0.2, 0.5), "x+0.35 z+0.5": (0.35, 0.0, 0.5),
         "x+0.10 z+0.7": (0.1, 0.0, 0.7), "x+0.15": (0.15, 0.0, 0.0)}


def run(policy, n, steps, walking_start):
    env = sb.make("h1_reaching", n, seed=11, threads=1, obs_noise=0, push_interval_s=0, friction_randomization=0,
                  init_walking_prob=walking_start, init_yaw_max=0)
    rng = np.random.default_rng(0)
    rows = []
    for name, (dx, dy, dz) in CASES.items():
        obs, _ = env.reset()
        # The goal block is wrist − target (heading frame = world frame at yaw 0): the wrists now.
        wrists = env.goals().reshape(n, 2, 3) + obs[:, :6].reshape(n, 2, 3)
        offset = np.stack([np.full(n, dx), rng.choice([-1.0, 1.0], size=n) * dy, np.full(n, dz)], -1)
        env.set_goals((wrists + offset[:, None, :]).reshape(n, 6))
        obs, _ = env.reset()
        fell = np.zeros(n, bool)
        for _ in range(steps):
            obs, _, _, done, info = env.step(policy(obs))
            fell |= done.astype(bool) & ~info["time_outs"].astype(bool)
        env.release_goals()
        err = np.abs(obs[:, :6]).mean(1)
        rows.append((name, int(fell.sum()), float(err[~fell].mean()) if (~fell).any() else float("nan")))
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default=str(policies_dir() / "h1_reaching"), help="reaching policy directory")
    p.add_argument("--envs", type=int, default=64, help="rollouts per case")
    p.add_argument("--seconds", type=float, default=6.0, help="how long each target is held")
    a = p.parse_args()
    policy = load_policy(a.policy)
    steps = round(a.seconds / 0.02)
    print("| targets (offset from the rest wrists, m) | falls, standing start | falls, walking start | "
          "final error standing / walking (m) |\n|---|---|---|---|")
    standing, walking = run(policy, a.envs, steps, 0.0), run(policy, a.envs, steps, 1.0)
    for (name, f0, e0), (_, f1, e1) in zip(standing, walking):
        print(f"| {name} | {f0} / {a.envs} | {f1} / {a.envs} | {e0:.3f} / {e1:.3f} |")


if __name__ == "__main__":
    main()

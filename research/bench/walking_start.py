#!/usr/bin/env python3
"""Where the walking skill goes when it starts: right after a reset (as every task episode starts,
with the gait clock at phase 0) or after standing still for a while (the clock anywhere).

    python bench/walking_start.py [--policy checkpoints/candidates/h1_walking] [--envs 32]

Each case commands (vx, vy, ωz) for 0.6 s and then zero, from a reset or from 1.0 / 1.16 / 1.32 /
1.48 s of standing (clock phases 0.56 / 0.81 / 0.06 / 0.31), and reports the base displacement 1.5 s
after the start in the robot's starting frame (mean ± std over the envs). Ideal: 0.6 s × the
command (0.30 m for 0.5 m/s, 0.18 m for 0.3 m/s), plus whatever the stop takes. No observation
noise, pushes or friction randomisation.
"""
import argparse

import numpy as np
import skillblender as sb
from skillblender.export import load_policy

COMMANDS = ((0.5, 0.0, 0.0), (0.0, 0.3, 0.0), (0.0, -0.3, 0.0))
STARTS = (0, 50, 58, 66, 74)  # policy steps of standing before the command
HOLD, AFTER = 30, 75
GAIT_CYCLE_S = 0.64  # the gait clock's period (crates/sb-sim/src/envs/context.rs, `CYCLE_S`)


def displacement(policy, n, cmd, start):
    env = sb.make("h1_walking", n, seed=5, threads=1, obs_noise=False, push_interval_s=0, friction_randomization=False)
    env.reset()
    env.set_goals(np.zeros((n, 3), np.float32))
    obs = env.obs.copy()
    for t in range(start + AFTER):
        if t == start:
            s = env.state()
            p0, yaw0 = s["base_pos"].copy(), s["rpy"][:, 2].copy()
            env.set_goals(np.tile(np.array(cmd, np.float32), (n, 1)))
        if t == start + HOLD:
            env.set_goals(np.zeros((n, 3), np.float32))
        obs = env.step(policy(obs))[0].copy()
    d = env.state()["base_pos"] - p0
    c, sn = np.cos(-yaw0), np.sin(-yaw0)
    return c * d[:, 0] - sn * d[:, 1], sn * d[:, 0] + c * d[:, 1]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="checkpoints/candidates/h1_walking", help="exported walking policy")
    p.add_argument("--envs", type=int, default=32)
    a = p.parse_args()
    policy = load_policy(a.policy)
    dt = policy.meta["policy_dt"]
    print(f"walking policy: {a.policy}\n\n| command (vx, vy, ωz) | start | dx (m) | dy (m) |\n|---|---|---|---|")
    for cmd in COMMANDS:
        for start in STARTS:
            dx, dy = displacement(policy, a.envs, cmd, start)
            when = "at the reset" if start == 0 else f"after {start * dt:.2f} s standing (phase {start * dt / GAIT_CYCLE_S % 1:.2f})"
            print(f"| {cmd} | {when} | {dx.mean():+.3f} ± {dx.std():.3f} | {dy.mean():+.3f} ± {dy.std():.3f} |", flush=True)


if __name__ == "__main__":
    main()

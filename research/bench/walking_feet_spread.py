#!/usr/bin/env python3
"""How far apart the walking policy puts its feet, and how fast it goes, per held command.

    python bench/walking_feet_spread.py [--policy checkpoints/candidates/h1_walking] [--robots 16]

Each command is held for 5 s from a standing reset (`set_goals`); over the last 3 s the planar
distance between the ankles (the `feet_distance` reward's measure) and the body-frame base
velocity are averaged over the robots. A side-step moves the pelvis by the change of the feet's
spread once per gait cycle, so a spread that stays under a reward's upper bound caps the lateral
speed (docs/deviations.md, walking `feet_distance`). No observation noise, pushes or friction
randomisation.
"""
import argparse

import numpy as np
import skillblender as sb
from skillblender.export import load_policy

QUIET = dict(obs_noise=False, push_interval_s=0, friction_randomization=False)
COMMANDS = ((0.0, 0.5, 0.0), (0.0, -0.5, 0.0), (1.0, 0.5, 0.0), (1.5, 0.0, 0.0), (0.0, 0.0, 0.0))
SETTLE_S, MEASURE_S = 2.0, 3.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", default="checkpoints/candidates/h1_walking", help="exported walking policy folder")
    ap.add_argument("--robots", type=int, default=16, help="robots per command")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--bound", type=float, default=0.5, help="report the share of steps with the feet farther apart")
    args = ap.parse_args()
    policy = load_policy(args.policy)
    print(f"| command (vx, vy, ωz) | feet apart: mean / p90 / max (m) | share > {args.bound} m | vx, vy (m/s) |")
    print("|---|---|---|---|")
    for cmd in COMMANDS:
        env = sb.make("h1_walking", args.robots, seed=args.seed, threads=1, **QUIET)
        env.reset()
        env.set_goals(np.tile(np.array(cmd, np.float32), (args.robots, 1)))
        names = list(env.state()["link_names"])
        left, right = names.index("left_ankle_link"), names.index("right_ankle_link")
        dt = env.dt
        obs = env.obs.copy()
        apart, vel = [], []
        for t in range(round((SETTLE_S + MEASURE_S) / dt)):
            obs = env.step(policy(obs))[0].copy()
            if t * dt >= SETTLE_S:
                s = env.state()
                apart.append(np.linalg.norm((s["link_pos"][:, left] - s["link_pos"][:, right])[:, :2], axis=1))
                vel.append(s["base_lin_vel_body"][:, :2])
        d, v = np.concatenate(apart), np.concatenate(vel).mean(axis=0)
        print(f"| {cmd[0]:+.1f}, {cmd[1]:+.1f}, {cmd[2]:+.1f} | {d.mean():.3f} / {np.percentile(d, 90):.3f} / "
              f"{d.max():.3f} | {np.mean(d > args.bound):.2f} | {v[0]:+.3f}, {v[1]:+.3f} |")


if __name__ == "__main__":
    main()

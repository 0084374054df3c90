#!/usr/bin/env python3
"""How well the reaching skill reaches where BoxPush needs a hand: beside the cube on the table.

    python bench/reach_cube_band.py [--policy checkpoints/candidates/h1_reaching] [--envs 16] [--hand right]

Two measurements, no observation noise, pushes or friction randomisation, standing start:
- **cube points**: the left wrist holds a point beside the cube (0.55 or 0.65 m ahead of the pelvis,
  the cube centre's range; z 1.07 m, 2 cm above the cube centre) for 1.5 s, from 0.45 m to the
  left to 0.10 m to the right of the pelvis; per point the mean |wrist − target| per axis and the
  signed x error (negative: short of the target). `--hand right`: the right wrist, at the mirrored
  points (y negated), the left one holding its place.
- **band**: targets drawn only from the sampler's cube band (`reach_table_prob=1`), a new pair every
  second; per-axis error of both hands just before each switch, as `sb-eval` measures reaching.
"""
import argparse

import numpy as np
import skillblender as sb
from skillblender.export import load_policy

QUIET = dict(obs_noise=False, push_interval_s=0, friction_randomization=False, init_walking_prob=0)
POINTS_X = (0.55, 0.65)
POINTS_Y = (0.45, 0.30, 0.15, 0.0, -0.10)


def cube_points(policy, n, hand="left"):
    moving = 0 if hand == "left" else 1
    mirror = 1.0 if hand == "left" else -1.0
    rows = []
    for x in POINTS_X:
        for y in POINTS_Y:
            env = sb.make("h1_reaching", n, seed=1, threads=1, **QUIET)
            env.reset()
            s = env.state()
            base, yaw = s["base_pos"], s["rpy"][:, 2]
            other = "right" if hand == "left" else "left"
            held = s["link_pos"][:, list(s["link_names"]).index(f"{other}_wrist_link")]
            c, sn, my = np.cos(yaw), np.sin(yaw), mirror * y
            goals = np.zeros((n, 6), np.float32)
            m = 3 * moving
            goals[:, m] = base[:, 0] + c * x - sn * my
            goals[:, m + 1] = base[:, 1] + sn * x + c * my
            goals[:, m + 2] = 1.07
            goals[:, 3 - m:6 - m] = held  # the other hand holds its place
            env.set_goals(goals)
            obs = env.obs.copy()
            for _ in range(75):
                obs = env.step(policy(obs))[0].copy()
            d = obs[:, m:m + 3]  # wrist − target, heading frame
            rows.append((x, y, np.abs(d).mean(0), d[:, 0].mean()))
    return rows


def band(policy, n, seconds=10):
    env = sb.make("h1_reaching", n, seed=1, threads=1, goal_period_s=1, goal_period_max_s=1, reach_table_prob=1.0,
                  episode_s=seconds + 1, **QUIET)
    env.reset()
    obs, last = env.obs.copy(), env.goals().copy()
    errors, falls = [], 0
    for t in range(int(seconds / env.dt)):
        before = obs[:, :6].copy()
        obs, _, _, done, info = env.step(policy(obs))
        obs, done = obs.copy(), done.astype(bool)
        falls += int((done & ~info["time_outs"].astype(bool)).sum())
        g = env.goals()
        switched = np.any(g != last, axis=1) & ~done
        if t > 10:
            errors.append(np.abs(before[switched]).reshape(-1, 3))
        last = g.copy()
    e = np.concatenate(errors)
    return e.mean(1).mean(), e.mean(0), len(e), falls


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="checkpoints/candidates/h1_reaching", help="exported reaching policy")
    p.add_argument("--envs", type=int, default=16, help="robots per cube point (the band uses 3×)")
    p.add_argument("--hand", choices=["left", "right"], default="left", help="which wrist goes to the cube points")
    a = p.parse_args()
    policy = load_policy(a.policy)
    print(f"reaching policy: {a.policy}, {a.hand} hand\n\n| x ahead (m) | y (m) | mean \\|err\\| x / y / z (m) | signed x (m) |\n|---|---|---|---|")
    rows = cube_points(policy, a.envs, a.hand)
    sign = 1.0 if a.hand == "left" else -1.0
    for x, y, e, sx in rows:
        print(f"| {x:.2f} | {sign * y:+.2f} | {e[0]:.3f} / {e[1]:.3f} / {e[2]:.3f} | {sx:+.3f} |")
    print(f"\ncube points, mean per-axis error: {np.mean([e.mean() for _, _, e, _ in rows]):.4f} m")
    err, axes, samples, falls = band(policy, 3 * a.envs)
    print(f"cube band: mean per-axis error at switches {err:.4f} m (x / y / z {axes[0]:.4f} / {axes[1]:.4f} / "
          f"{axes[2]:.4f}; {samples} hand targets), falls {falls}")


if __name__ == "__main__":
    main()

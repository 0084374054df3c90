#!/usr/bin/env python3
"""Can the walking skill keep its balance while something else moves its arms?

    python bench/walking_arm_motion.py [--policy checkpoints/candidates/h1_walking] [--envs 64] [--seconds 10]

In the tasks a blender hands the legs to walking and the arms to reaching (per-joint weights), so
walking must stand and walk while its arms are moved for it. This runs the walking skill on its own
training commands (standing included; no pushes, upper body starting at the default posture) twice,
with the same seed: once with the policy driving every joint, once with the env driving the torso
and arms between random reaching-like postures (`arm_motion_prob=1`, one move every 0.5–1.5 s), and
counts the episodes that end early (falls) in `--seconds`.
"""
import argparse

import skillblender as sb
from skillblender.export import load_policy


def falls(policy, envs, seconds, arm_motion_prob, seed):
    env = sb.make("h1_walking", envs, seed=seed, threads=None, arm_motion_prob=arm_motion_prob,
                  init_upper_body_prob=0, push_interval_s=0)
    env.reset()
    obs, n = env.obs.copy(), 0
    for _ in range(int(seconds / env.dt)):
        obs, _, _, done, info = env.step(policy(obs))
        obs = obs.copy()
        n += int((done.astype(bool) & ~info["time_outs"].astype(bool)).sum())
    return n


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="checkpoints/candidates/h1_walking", help="exported walking policy")
    p.add_argument("--envs", type=int, default=64, help="robots")
    p.add_argument("--seconds", type=float, default=10.0, help="simulated time per robot")
    p.add_argument("--seed", type=int, default=7)
    a = p.parse_args()
    policy = load_policy(a.policy)
    print(f"walking policy: {a.policy}; {a.envs} robots × {a.seconds:g} s, seed {a.seed}\n")
    print("| torso and arms | falls |\n|---|---|")
    for label, prob in (("the policy's", 0.0), ("moved by the env (arm_motion_prob 1)", 1.0)):
        print(f"| {label} | {falls(policy, a.envs, a.seconds, prob, a.seed)} |")


if __name__ == "__main__":
    main()

"""How much does a walking policy's pelvis sway sideways within a stride?

    python bench/walking_sway.py --policy checkpoints/candidates/h1_walking [--policy OTHER ...]

The grid's instantaneous |vy − cmd| (`sb-eval --skill h1_walking --commands grid`) mixes two
things: the gait-cycle mean missing the command (tracking) and the body-frame vy swinging about
that mean within each stride (sway). This isolates the sway: 48 robots hold commands with
vx ∈ {0, 0.5, 1.0} m/s, vy ∈ {0, 0.3} m/s, ωz = 0 for 6 s (set_goals, set up as `sb-eval` sets up
skills); after the first 2 s it reports the standard deviation and the mean magnitude of vy minus
its centred 0.64-s (one gait cycle) moving mean, and the plain mean |vy − cmd| over the same
samples. Deterministic per `--seed`.
"""
from __future__ import annotations

import argparse

import numpy as np
import skillblender as sb
from skillblender.export import load_policy

CYCLE_STEPS = 32  # one gait cycle (0.64 s) at the 50-Hz policy rate
SETTLE_STEPS, STEPS = 100, 300


def sway(policy_dir: str, seed: int) -> dict:
    policy = load_policy(policy_dir)
    commands = np.array([[vx, vy, 0.0] for vx in (0.0, 0.5, 1.0) for vy in (0.0, 0.3)] * 8, np.float32)
    # As `sb-eval` sets up skills: no observation noise, pushes, friction randomisation or
    # reaching-like starting arms.
    env = sb.make("h1_walking", len(commands), seed=seed, threads=1, obs_noise=False, push_interval_s=0,
                  friction_randomization=False, init_upper_body_prob=0.0)
    env.reset()
    env.set_goals(commands)
    vy, falls = [], 0
    for _ in range(STEPS):
        _, _, _, dones, info = env.step(np.asarray(policy(env.obs.copy())))
        falls += int((dones.astype(bool) & ~info["time_outs"].astype(bool)).sum())
        vy.append(env.state()["base_lin_vel_body"][:, 1])
    vy = np.array(vy)[SETTLE_STEPS:]
    kernel = np.ones(CYCLE_STEPS) / CYCLE_STEPS
    half = CYCLE_STEPS // 2
    about_mean = np.stack([vy[:, i] - np.convolve(vy[:, i], kernel, mode="same") for i in range(vy.shape[1])], 1)
    about_mean = about_mean[half:-half]  # where the moving mean spans a whole cycle
    return {"sway_std": float(about_mean.std()), "sway_mean_abs": float(np.abs(about_mean).mean()),
            "vy_error": float(np.abs(vy - commands[None, :, 1]).mean()), "falls": falls}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", action="append", required=True, help="exported walking policy folder (repeatable)")
    p.add_argument("--seed", type=int, default=3)
    a = p.parse_args()
    for d in a.policy:
        r = sway(d, a.seed)
        print(f"{d}: sway std {r['sway_std']:.4f} m/s, mean |sway| {r['sway_mean_abs']:.4f}, "
              f"mean |vy − cmd| {r['vy_error']:.4f}, falls {r['falls']}")


if __name__ == "__main__":
    main()

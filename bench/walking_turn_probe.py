#!/usr/bin/env python3
"""Can the physics turn the walking robot? The walking policy, commanded to stand in place, plus an
open-loop hip-yaw offset phased with its gait clock: A·f(φ + φ₀) on both hip yaws, at eight phase
offsets φ₀ and both signs of A. Prints the yaw rate each variant reaches (from 1 s to the end) and the
falls. This is the probe behind docs/deviations.md's "walking turning" row (run then on a walking
policy that could not turn; the differential pattern, left −A·cos and right +A·cos, is what the
turning gait reference `TURN_HIP_YAW` now asks for).

    python bench/walking_turn_probe.py [--policy DIR] [--amplitude 0.3] [--pattern differential|common]
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "python"))
import skillblender as sb  # noqa: E402
from skillblender.export import load_policy  # noqa: E402
from skillblender.paths import policies_dir  # noqa: E402

LEFT_HIP_YAW, RIGHT_HIP_YAW = 0, 5


def probe(policy, amplitude: float, pattern: str, seconds: float = 6.0) -> tuple[np.ndarray, int]:
    """Yaw rates (rad/s) of the 16 variants (8 phase offsets × ±A) and the number of falls."""
    phases = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    n = 16
    env = sb.make("h1_walking", n, seed=0, threads=1, obs_noise=False, push_interval_s=0, init_yaw_max=0,
                  episode_s=seconds + 1)
    env.set_goals(np.zeros((n, 3), np.float32))
    obs, _ = env.reset()
    amp = np.concatenate([np.full(8, amplitude), np.full(8, -amplitude)])
    offset = np.concatenate([phases, phases])
    clock = env.obs_layout["clock"].start
    yaws, falls = [], 0
    steps = round(seconds / env.dt)
    for _ in range(steps):
        a = policy(obs)
        phase = np.arctan2(obs[:, clock], obs[:, clock + 1])
        if pattern == "common":
            a[:, LEFT_HIP_YAW] += amp * np.sin(phase + offset)
            a[:, RIGHT_HIP_YAW] += amp * np.sin(phase + offset)
        else:
            a[:, LEFT_HIP_YAW] -= amp * np.cos(phase + offset)
            a[:, RIGHT_HIP_YAW] += amp * np.cos(phase + offset)
        obs, _, _, done, _ = env.step(a.astype(np.float32))
        falls += int(((done > 0) & (env.time_outs == 0)).sum())
        yaws.append(env.state()["rpy"][:, 2].copy())
    yaws = np.unwrap(np.array(yaws), axis=0)
    first = round(1.0 / env.dt)
    return (yaws[-1] - yaws[first]) / ((steps - 1 - first) * env.dt), falls


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default=str(policies_dir() / "h1_walking"), help="walking policy directory")
    p.add_argument("--amplitude", type=float, default=0.3, help="hip-yaw offset A (rad, in action units × 0.25)")
    p.add_argument("--pattern", choices=["differential", "common"], default="differential")
    a = p.parse_args()
    rate, falls = probe(load_policy(a.policy), a.amplitude / 0.25, a.pattern)
    print(f"{a.pattern}, A = {a.amplitude} rad; yaw rate (rad/s) per phase offset 0…7π/4")
    print("  +A:", np.round(rate[:8], 2))
    print("  −A:", np.round(rate[8:], 2))
    print(f"falls: {falls}")


if __name__ == "__main__":
    main()

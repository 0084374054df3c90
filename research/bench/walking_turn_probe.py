#!/usr/bin/env python3
"""Can the physics turn the walking robot, or carry it sideways? The walking policy, commanded to
stand in place (or to walk sideways, `--vy`), plus an open-loop hip offset phased with its gait clock:
A·f(φ + φ₀) on both hip yaws (`--joint hip_yaw`, prints the yaw rate) or both hip rolls
(`--joint hip_roll`, prints the mean lateral base velocity), at eight phase offsets φ₀ and both signs
of A, from 1 s to the end of a 6-s run; 16 more robots without the offset give the baseline.

This is the probe behind docs/deviations.md's "walking turning" row (run then on a walking policy
that could not turn; the differential pattern, left −A·cos and right +A·cos, is what the turning
gait reference `TURN_HIP_YAW` now asks for). With `--joint hip_roll` it asks the same of side-stepping
(docs/deviations.md's "walking side-stepping" row).

    python bench/walking_turn_probe.py [--policy DIR] [--joint hip_yaw|hip_roll] [--amplitude 0.3]
        [--pattern differential|common] [--vy 0.5]
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "python"))
import skillblender as sb  # noqa: E402
from skillblender.export import load_policy  # noqa: E402
from skillblender.paths import policies_dir  # noqa: E402

HIP = {"hip_yaw": (0, 5), "hip_roll": (1, 6)}  # (left, right) joint indices


def probe(policy, amplitude: float, pattern: str, joint: str = "hip_yaw", vy: float = 0.0,
          seconds: float = 6.0, robots: int = 1) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Per variant (8 phase offsets × ±A) the yaw rate (rad/s, hip_yaw) or mean lateral velocity
    (m/s, hip_roll), mean and spread over its `robots`; the mean of the 16 baseline robots; the falls."""
    phases = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    n = 16 * robots + 16
    env = sb.make("h1_walking", n, seed=0, threads=1, obs_noise=False, push_interval_s=0, init_yaw_max=0,
                  init_upper_body_prob=0, episode_s=seconds + 1)
    goals = np.zeros((n, 3), np.float32)
    goals[:, 1] = vy
    env.set_goals(goals)
    obs, _ = env.reset()
    amp = np.concatenate([np.repeat(np.concatenate([np.full(8, amplitude), np.full(8, -amplitude)]), robots),
                          np.zeros(16)])
    offset = np.concatenate([np.repeat(np.concatenate([phases, phases]), robots), np.zeros(16)])
    clock = env.obs_layout["clock"].start
    left, right = HIP[joint]
    yaws, lateral, falls = [], [], 0
    steps = round(seconds / env.dt)
    first = round(1.0 / env.dt)
    for t in range(steps):
        a = policy(obs)
        phase = np.arctan2(obs[:, clock], obs[:, clock + 1])
        if pattern == "common":
            a[:, left] += amp * np.sin(phase + offset)
            a[:, right] += amp * np.sin(phase + offset)
        else:
            a[:, left] -= amp * np.cos(phase + offset)
            a[:, right] += amp * np.cos(phase + offset)
        obs, _, _, done, _ = env.step(a.astype(np.float32))
        falls += int(((done > 0) & (env.time_outs == 0)).sum())
        s = env.state()
        yaws.append(s["rpy"][:, 2].copy())
        if t >= first:
            lateral.append(s["base_lin_vel_body"][:, 1].copy())
    if joint == "hip_yaw":
        yaws = np.unwrap(np.array(yaws), axis=0)
        out = (yaws[-1] - yaws[first]) / ((steps - 1 - first) * env.dt)
    else:
        out = np.array(lateral).mean(0)
    per = out[:16 * robots].reshape(16, robots)
    return per.mean(1), per.std(1), float(out[16 * robots:].mean()), falls


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default=str(policies_dir() / "h1_walking"), help="walking policy directory")
    p.add_argument("--joint", choices=sorted(HIP), default="hip_yaw", help="which hip joints get the offset")
    p.add_argument("--amplitude", type=float, default=0.3, help="offset A (rad; applied in action units, /0.25)")
    p.add_argument("--pattern", choices=["differential", "common"], default="differential")
    p.add_argument("--vy", type=float, default=0.0, help="commanded lateral velocity (m/s); 0: stand")
    p.add_argument("--robots", type=int, default=1, help="robots per variant (their mean is printed; one robot "
                   "can settle into another stepping rhythm and swing its variant's figure by ±0.2)")
    a = p.parse_args()
    rate, spread, base, falls = probe(load_policy(a.policy), a.amplitude / 0.25, a.pattern, a.joint, a.vy,
                                      robots=a.robots)
    what = "yaw rate (rad/s)" if a.joint == "hip_yaw" else "mean lateral velocity (m/s)"
    print(f"{a.joint}, {a.pattern}, A = {a.amplitude} rad, vy command {a.vy:+.2f} m/s; {what} per phase offset 0…7π/4")
    print("  +A:", np.round(rate[:8], 2))
    print("  −A:", np.round(rate[8:], 2))
    if a.robots > 1:
        print(f"  largest spread over a variant's {a.robots} robots: {spread.max():.2f}")
    print(f"  without the offset: {base:.2f}")
    print(f"falls: {falls}")


if __name__ == "__main__":
    main()

"""What the reaching skill inherits when walking hands over to it: the walking skill's leg angles
(offsets from the default pose) and base velocity while it walks at the hand-over speed of the
scripted tasks, as 5–95 % ranges. The reaching env's hand-over starts (`HANDOVER_LEG_RANGES`,
`HANDOVER_BASE_SPEED` in crates/sb-sim/src/envs/env.rs) come from this measurement.

    python bench/handover_stats.py --policy assets/policies/h1_walking --speed 0.3
"""
import argparse

import numpy as np
import skillblender as sb
from skillblender.export import load_policy

LEG_JOINTS = ["hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", default="assets/policies/h1_walking", help="walking policy directory")
    ap.add_argument("--speed", type=float, default=0.3, help="commanded planar speed, m/s (random directions)")
    ap.add_argument("--envs", type=int, default=32)
    ap.add_argument("--steps", type=int, default=400, help="policy steps (the first 100 are skipped)")
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args(argv)
    policy = load_policy(args.policy)
    n = args.envs
    off = dict(obs_noise=0, push_interval_s=0, friction_randomization=0, init_upper_body_prob=0)
    env = sb.make("h1_walking", num_envs=n, seed=args.seed, **off)
    obs, *_ = env.reset()
    heading = np.random.default_rng(args.seed).uniform(-np.pi, np.pi, n)
    env.set_goals(np.stack([args.speed * np.cos(heading), args.speed * np.sin(heading), np.zeros(n)], 1))
    default = np.asarray(sb.make("h1_walking", num_envs=1, init_q_noise=0, **off).state()["q"][0])
    q, v, w, z = [], [], [], []
    for t in range(args.steps):
        obs, *_ = env.step(policy(obs))
        if t >= 100 and t % 7 == 0:  # every 7th step: samples spread over the gait phase
            s = env.state()
            q.append(s["q"] - default)
            v.append(s["base_lin_vel_body"])
            w.append(s["base_ang_vel_body"])
            z.append(s["base_pos"][:, 2])
    q, v, w, z = (np.concatenate(a) for a in (q, v, w, z))
    print(f"{len(q)} samples, walking at {args.speed} m/s ({args.policy})")
    print("leg angle − default (rad), 5 % / 95 %:")
    for side, base in (("left", 0), ("right", 5)):
        for k, name in enumerate(LEG_JOINTS):
            lo, hi = np.percentile(q[:, base + k], [5, 95])
            print(f"  {side:5s} {name:9s} {lo:+.3f} {hi:+.3f}")
    pct = lambda a: " / ".join(f"{x:.3f}" for x in np.percentile(a, [5, 50, 95]))  # noqa: E731
    print(f"planar base speed (m/s), 5/50/95 %: {pct(np.linalg.norm(v[:, :2], axis=1))}")
    for k, axis in enumerate("xyz"):
        print(f"base angular velocity {axis} (rad/s), 5/50/95 %: {pct(w[:, k])}")
    print(f"pelvis height (m), 5/50/95 %: {pct(z)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Measures a trained skill's quality with the evaluation protocol of reference spec §5.1
(no observation noise, no friction randomisation, no pushes; the action delay, action noise and
base-mass randomisation stay on; deterministic actions).

    python -m skillblender.evaluate_skill h1_reaching [--policy DIR] [--episodes 20]
    python -m skillblender.evaluate_skill h1_walking  [--commands 0.5 1.0] [--episodes 20]

Reaching: mean over both wrists × 3 axes of |target − wrist| read at every target switch (1 s),
8-s episodes. Walking: mean |vx − cmd| (body frame) after the first second of each 10-s episode,
at fixed forward commands, heading held at 0. Falls = episodes ended by a termination.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from . import make
from .export import PolicyError, load_policy
from .paths import policies_dir

EVAL = dict(obs_noise=False, friction_randomization=False, push_interval_s=0)
GOAL_PERIOD = 50  # 1 s at 50 Hz


def _policy(skill, path):
    try:
        policy = load_policy(path or policies_dir() / skill)
    except PolicyError as e:
        sys.exit(f"error: {e}")
    if policy.meta["env"] != skill:
        sys.exit(f"error: policy {path} was trained on {policy.meta['env']}, not {skill}")
    return policy


def eval_reaching(policy, episodes: int, seed: int) -> dict:
    env = make("h1_reaching", episodes, seed=seed, episode_s=8.0, **EVAL)
    obs, _ = env.reset()
    errors, falls, active = [], 0, np.ones(episodes, bool)
    for _ in range(env.max_episode_length):
        goals = env.goals()
        obs, _, _, dones, info = env.step(policy(obs))
        if not active.any():
            break
        wrists = env.state()
        names = wrists["link_names"]
        p = np.concatenate([wrists["link_pos"][:, names.index("left_wrist_link")],
                            wrists["link_pos"][:, names.index("right_wrist_link")]], axis=1)
        lengths = env.episode_lengths
        switch = active & (lengths % GOAL_PERIOD == 0) & (dones == 0)
        errors.extend(np.abs(p - goals).mean(axis=1)[switch].tolist())
        ended = active & (dones > 0)
        falls += int((ended & (info["time_outs"] == 0)).sum())
        active &= dones == 0
    return {"metric": "mean per-axis wrist error at target switches (m)", "value": float(np.mean(errors)),
            "std": float(np.std(errors)), "switches": len(errors), "episodes": episodes, "falls": falls}


def eval_walking(policy, episodes: int, seed: int, commands) -> dict:
    out = {"metric": "mean |vx - cmd| after the first second (m/s)", "episodes": episodes, "commands": {}}
    for cmd in commands:
        env = make("h1_walking", episodes, seed=seed, episode_s=10.0, vx_min=cmd, vx_max=cmd, vy_max=0.0,
                   heading_max=0.0, stand_prob=0.0, **EVAL)
        obs, _ = env.reset()
        errs, vx_all, falls, active = [], [], 0, np.ones(episodes, bool)
        for t in range(env.max_episode_length):
            obs, _, _, dones, info = env.step(policy(obs))
            vx = env.state()["base_lin_vel_body"][:, 0]
            keep = active & (dones == 0) & (t >= GOAL_PERIOD)
            errs.extend(np.abs(vx - cmd)[keep].tolist())
            vx_all.extend(vx[keep].tolist())
            falls += int((active & (dones > 0) & (info["time_outs"] == 0)).sum())
            active &= dones == 0
        out["commands"][str(cmd)] = {"mean_abs_vx_error": float(np.mean(errs)) if errs else float("nan"),
                                     "mean_vx": float(np.mean(vx_all)) if vx_all else float("nan"),
                                     "falls": falls, "fall_rate": falls / episodes}
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("skill", choices=["h1_reaching", "h1_walking"])
    p.add_argument("--policy", type=Path, help="policy directory (default: assets/policies/<skill>)")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--commands", type=float, nargs="+", default=[0.5, 1.0])
    p.add_argument("--json", type=Path, help="also write the result here")
    p.add_argument("--results-md", type=Path, help="also write a short results file (training cost + quality)")
    args = p.parse_args(argv)
    policy = _policy(args.skill, args.policy)
    if args.skill == "h1_reaching":
        res = eval_reaching(policy, args.episodes, args.seed)
    else:
        res = eval_walking(policy, args.episodes, args.seed, args.commands)
    res["skill"] = args.skill
    res["policy"] = {k: policy.meta["training"][k] for k in ("iterations", "env_steps")}
    print(json.dumps(res, indent=2))
    if args.json:
        args.json.write_text(json.dumps(res, indent=2) + "\n")
    if args.results_md:
        args.results_md.write_text(results_markdown(res, policy.meta, args))


def results_markdown(res: dict, meta: dict, args) -> str:
    t = meta["training"]
    wall = meta.get("wall_s")
    lines = [f"# {res['skill']}: trained policy", "",
             f"- training: {t['iterations']} PPO iterations, {t['env_steps']:,} env steps"
             + (f", {wall / 3600:.2f} h wall time" if wall else "") + f" (commit {t.get('git_commit') or '?'})",
             f"- evaluation: `python -m skillblender.evaluate_skill {res['skill']} --episodes {args.episodes} "
             f"--seed {args.seed}" + (f" --commands {' '.join(map(str, args.commands))}" if res['skill'] == 'h1_walking' else "")
             + "`",
             ""]
    if res["skill"] == "h1_reaching":
        lines += ["| metric | value | target |", "|---|---|---|",
                  f"| {res['metric']} | {res['value']:.4f} ± {res['std']:.4f} ({res['switches']} switches) | ≤ 0.05 |",
                  f"| falls in {res['episodes']} episodes of 8 s | {res['falls']} | 0 |"]
    else:
        lines += ["| command vx (m/s) | mean vx (m/s) | mean \\|vx − cmd\\| (m/s) | falls / episodes | target |", "|---|---|---|---|---|"]
        for cmd, r in res["commands"].items():
            lines.append(f"| {cmd} | {r['mean_vx']:.3f} | {r['mean_abs_vx_error']:.3f} | {r['falls']} / {res['episodes']} "
                         f"| ≤ 0.15, ≤ 5 % falls |")
    return "\n".join(lines) + "\n"



if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Where FarReach's wrists end up against their targets: the signed wrist − target error at each
target switch (heading frame, x forward, y left, z up), from the scripted blender or a learned one,
what a constant offset on the reaching subgoal would change, and how far a learned blender's
reaching subgoal strays from the script's (which is the goal block itself) while reaching drives
the joints.

    python bench/far_reach_bias.py [--policy scripted | assets/policies/far_reach] [--offset dx,dy,dz,dx,dy,dz]

Reaching drives its subgoal (wrist − target) towards zero and settles at a steady-state error; a
subgoal shifted by that error moves the wrist onto the target. A mean signed error far from zero
is what a learned correction of the subgoal can remove; the part that is left ("about the mean") it cannot, unless it depends on
the state (`python -m skillblender.hindsight` fits that dependence on where the targets are, for
`distill --teacher-correction`). Rollouts as `sb-eval`'s (a new target every 5 s; no observation
noise, pushes or friction randomisation).
"""
import argparse

import numpy as np
import skillblender as sb
import torch
from skillblender import _native
from skillblender.blend import blend_torch, output_from
from skillblender.export import load_policy
from skillblender.hierarchical import frozen_skills
from skillblender.paths import policies_dir

NEW_TARGET = 0.2  # a goal-block jump larger than this (m) is a target switch (as the script's)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="scripted", help="`scripted` (over --skills-dir) or a blender folder")
    p.add_argument("--skills-dir", default=str(policies_dir()))
    p.add_argument("--offset", default="0,0,0,0,0,0", help="added to reaching's subgoal (left xyz, right xyz; m)")
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--seed", type=int, default=5)
    a = p.parse_args()
    offset = np.array([float(v) for v in a.offset.split(",")], np.float32)
    if offset.shape != (6,):
        raise SystemExit("--offset takes 6 numbers: left x,y,z then right x,y,z")
    env = sb.make("far_reach", a.envs, seed=a.seed, threads=1, obs_noise=False, push_interval_s=0,
                  friction_randomization=False, goal_period_s=5.0)  # sb-eval's 5-s targets
    if a.policy == "scripted":
        script = _native.ScriptedBlender("far_reach", a.skills_dir)
        dirs = [f"{a.skills_dir}/{s}" for s in script.skill_names]
    else:
        blender = load_policy(a.policy)
        dirs = [f"{a.policy}/{s['dir']}" for s in blender.meta["blend"]["skills"]]
    skills = [f.as_blend_skill() for f in frozen_skills(dirs)]
    at = skills[0].goal_dim  # walking's subgoal first, then reaching's
    goal_dim = env.obs_layout["goal"].stop
    obs, _ = env.reset()
    last = obs[:, :6].copy()
    errors, strays = [], []
    for _ in range(int(round(25.0 / env.dt))):
        if a.policy == "scripted":
            _, w, g = script.act(obs)
            out = output_from(g, w)
        else:
            out = blender(obs)
        out = out.astype(np.float32)
        out[:, at:at + 6] += offset
        with torch.no_grad():
            act, w, _ = blend_torch(torch.from_numpy(out), torch.from_numpy(obs), goal_dim, skills, env.num_actions)
        reaching = w[:, 1].mean(dim=1).numpy() > 0.9
        strays.extend(np.clip(out[reaching, at:at + 6], skills[1].low, skills[1].high) - obs[reaching, :6])
        obs, _, _, done, _ = env.step(np.ascontiguousarray(act.numpy()))
        switch = (np.abs(obs[:, :6] - last).max(axis=1) > NEW_TARGET) & ~done.astype(bool)
        errors.extend(last[switch])
        last = obs[:, :6].copy()
    e = np.array(errors)
    print(f"{a.policy}, offset {offset.tolist()}: {len(e)} switches in {a.envs} rollouts × 25 s (seed {a.seed})")
    print("mean signed error, left x y z | right x y z (m):", " ".join(f"{v:+.4f}" for v in e.mean(0)))
    print(f"mean per-axis |error|: {np.abs(e).mean():.4f} m; about the mean: {np.abs(e - e.mean(0)).mean():.4f} m")
    d = np.array(strays) - offset
    print(f"reaching subgoal − goal block while reaching drives the joints ({len(d)} steps): mean per-axis "
          f"|.| {' '.join(f'{v:.4f}' for v in np.abs(d).mean(0))} m, RMS {np.sqrt((d ** 2).mean()):.4f}")


if __name__ == "__main__":
    main()

"""Which of a BoxPush blender's outputs costs accuracy: drive the task with the learned blender's
weights and/or subgoals and the script's for the rest.

    python bench/box_push_outputs.py assets/policies/box_push [--seed 1] [--rollouts 60] \\
        [--modes script_rust,script,learned,learned_weights,learned_subgoals,learned_reach]

Rollouts as `sb-eval --task box_push` (2.5 s, no observation noise, pushes or friction
randomisation), in Python; the score is the mean per-axis |cube − goal| after the last step before
the episode ended, a fall an episode that ended early. The blender runs with its mirror (and its
memory and gate, if it has them); the script (`_native.ScriptedBlender` over the blender's own skills)
labels every state through `skillblender.mirror.script_labels`, in the frame the blender acts in.

Modes: `script_rust` drives with the script's own actions (composed in Rust); `script` composes
the script's weights and subgoals in Python (the same actions within 2e-6: the difference between
the two is the protocol's sensitivity to a microscopic change); `learned` the blender itself;
`learned_weights` its weights with the script's subgoals; `learned_subgoals` its subgoals with the
script's weights; `learned_reach` the script with the blender's reaching subgoal alone.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import skillblender as sb
import torch
from skillblender import _native
from skillblender.blend import Skill, apply_gate, blend, output_from
from skillblender.export import load_policy
from skillblender.memory import EpisodeMemory
from skillblender.mirror import MirroredEpisodes, script_labels


class FirstEpisodes:
    """sb-eval's BoxPush score of each row's first episode: the mean per-axis |cube − goal| after
    the last step before it ended (a reset has replaced the observation by then), and whether it
    ended early (a fall)."""

    def __init__(self, obs: np.ndarray):
        n = len(obs)
        self.running, self.final, self.fell = np.ones(n, bool), np.zeros(n), np.zeros(n, bool)
        self.last = np.abs(obs[:, :3]).mean(1)

    def step(self, obs: np.ndarray, dones: np.ndarray, time_outs: np.ndarray) -> None:
        dones = dones.astype(bool)
        ended = self.running & dones
        self.final[ended] = self.last[ended]
        self.fell[ended] = ~time_outs.astype(bool)[ended]
        self.running &= ~dones
        self.last = np.where(self.running, np.abs(obs[:, :3]).mean(1), self.last)


MODES = ("script_rust", "script", "learned", "learned_weights", "learned_subgoals", "learned_reach")


def run(policy: Path, mode: str, seed: int, n: int) -> tuple[float, int]:
    meta = json.loads((policy / "policy.json").read_text())
    blend_meta = meta["blend"]
    net = load_policy(policy)
    skills = [Skill(load_policy(policy / s["dir"]), s["goal_dim"], s["low"], s["high"]) for s in blend_meta["skills"]]
    for s in skills:
        s.obs_dim = s.policy.obs_dim
    unclamped = [Skill(s.policy, s.goal_dim, -np.inf, np.inf, s.obs_dim) for s in skills]  # as the script composes
    ng, j, k = sum(s.goal_dim for s in skills), blend_meta["num_joints"], len(skills)
    env = sb.make("box_push", n, seed=seed, threads=1, episode_s=2.5, obs_noise=False, push_interval_s=0,
                  friction_randomization=False)
    if blend_meta.get("mirror"):
        env = MirroredEpisodes(env, blend_meta["mirror"])
    if blend_meta.get("memory"):
        env = EpisodeMemory(env, **blend_meta["memory"])
    goal_dims = [(s["name"], s["goal_dim"]) for s in blend_meta["skills"]]
    script = _native.ScriptedBlender("box_push", str(policy / "skills"))
    obs, _ = env.reset()
    od = script.obs_dim
    score = FirstEpisodes(obs)
    while score.running.any():
        task = np.ascontiguousarray(obs[:, :od])
        a_script, w_script, g_script = script_labels(script, env)
        y, _ = apply_gate(torch.from_numpy(net(obs)), goal_dims, blend_meta.get("gate"))
        _, w_net, g_net = blend(y.numpy(), task, blend_meta["task_goal_dim"], skills, j)
        w = w_net if mode in ("learned", "learned_weights") else w_script
        g = g_net if mode in ("learned", "learned_subgoals") else g_script.copy()
        if mode == "learned_reach":
            g[:, 3:] = g_net[:, 3:]
        out = output_from(g, w)
        actions = a_script if mode == "script_rust" else blend(out, task, blend_meta["task_goal_dim"], unclamped, j)[0]
        obs, _, _, dones, info = env.step(np.ascontiguousarray(actions, np.float32))
        score.step(obs, dones, info["time_outs"])
    return float(score.final.mean()), int(score.fell.sum())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("policy", type=Path, help="a BoxPush blender policy directory (with its skills/)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--rollouts", type=int, default=60)
    p.add_argument("--modes", default=",".join(MODES), help=f"comma-separated, of {', '.join(MODES)}")
    a = p.parse_args()
    for mode in a.modes.split(","):
        if mode not in MODES:
            p.error(f"unknown mode {mode!r} (known: {', '.join(MODES)})")
        score, falls = run(a.policy, mode, a.seed, a.rollouts)
        print(f"{mode:17s} seed {a.seed}, {a.rollouts} rollouts: {score:.4f} m, {falls} falls", flush=True)


if __name__ == "__main__":
    main()

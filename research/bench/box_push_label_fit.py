"""How closely can a memoryless network fit BoxPush's script labels, and what keeps it from them?

    python -m skillblender.distill box_push --skills-dir checkpoints/box_push_skills \\
        --out runs/bc/box_push_fixp ... --save-data                  # the labelled states
    python bench/box_push_label_fit.py runs/bc/box_push_fixp/data.npz [--experts 6] [--privileged aim,time]

Fits the distilled blender's network (512-256-128 ELU, wrist − cube carried into reaching's
subgoal exactly, as `--goal-passthrough` starts it) to the labelled states of a `distill
--save-data` run, and scores it on states it was not fitted to: those of every eighth env row
(whole trajectories, so no neighbouring states leak across). Two questions:

- `--privileged aim,time`: the network also reads what the script remembers and the
  observation does not show: its aim (the goal's forward shift for a cube that started within
  5 cm of the table's edge, and the cube's distance to the edge now, from its start plus its
  displacement: `crates/sb-blend/src/scripted/box_push.rs`, `PushAim`) and the time into the episode
  (its phases: side-step, standstill, push). Both recomputed here from the trajectories, as the
  script computes them. How much of the fit's error is the script's memory? `start` gives
  instead what the aim is computed from, the goal block at the episode's first step: a memory
  that knows nothing of the script's rule.
- `--experts K`: the output layer gives K candidate outputs and a softmax gate over them (a
  mixture of experts), which can switch where the labels switch. How much is the labels' jumps?
- `--gate`: the reaching subgoal is a softmax-gated mix of one candidate per mode of the
  script's push (pushing hand × behind the cube / over it / approaching, or no push), and the gate
  learns the script's mode by cross-entropy (weight `--gate-weight`). The modes are recomputed
  from the states with the bench's copy of the push (`box_push_compose.push`, which a test pins to
  the Rust script) and the aim above.

`--closed-loop 1,2` then drives BoxPush with the fitted network (as `sb-eval --task box_push`:
2.5-s rollouts, `--rollouts` per seed, in the mirror, in Python), its privileged inputs computed
as the script computes them, from the episode's first step on.

It also reports where the error sits: the share of push states within 3 steps of a label jump
of more than 3 cm (the script's "behind the cube" test flipping), and their share of the error.
Results: docs/scripted-blenders.md, "Imitating the BoxPush script".
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn

sys.path.insert(0, str(Path(__file__).resolve().parent))
from box_push_compose import ALIGNED, APPROACH, BEHIND, EDGE_GAIN, EDGE_MARGIN, EDGE_SHIFT, REST_WRIST_X, TABLE_EDGE_X  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
GOAL, WRISTS, CLOCK = slice(0, 3), slice(3, 9), 9  # the task observation's blocks (the clock: sin, cos)
N_GOAL, N_JOINTS, N_SKILLS = 9, 19, 2  # walking (3) + reaching (6) subgoals, per-joint logits
EPISODE_STEPS = 125  # BoxPush's evaluation: 2.5 s
MODES = 7  # the push's modes: hand (left, right) × (behind, over, approach), then no push


def episode_start_aim(first_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At an episode's first step, as the script reads it: the cube's x (from the wrists, which
    rest REST_WRIST_X ahead of the pelvis), cube − goal in x, and the goal's forward shift."""
    cube_x = REST_WRIST_X - 0.5 * (first_obs[..., 3] + first_obs[..., 6])
    return cube_x, first_obs[..., 0].copy(), np.where(cube_x - TABLE_EDGE_X < EDGE_MARGIN, EDGE_SHIFT, 0.0)


def push_modes(obs: np.ndarray, priv: np.ndarray, reaching_weight: np.ndarray) -> np.ndarray:
    """The script's push mode per state (`box_push_compose.push`'s tests, vectorised): 3 × hand +
    (0 behind the cube, 1 over it, 2 approaching); MODES − 1 where reaching does not drive the
    arms (the side-step) or the cube sits on its goal."""
    shift = priv[:, 0] + EDGE_GAIN * np.maximum(0.0, EDGE_MARGIN - priv[:, 1])
    to_goal = np.stack([-obs[:, 0] + shift, -obs[:, 1]], axis=1)
    norm = np.linalg.norm(to_goal, axis=1)
    u = to_goal / np.maximum(norm, 1e-9)[:, None]
    hand = (u[:, 1] >= 0).astype(int)  # pushing left (+y) takes the right hand
    rel = np.where(hand[:, None] == 1, obs[:, 6:9], obs[:, 3:6])
    along = (rel[:, :2] * u).sum(1)
    across = np.linalg.norm(rel[:, :2] - u * along[:, None], axis=1)
    behind = (along < -BEHIND) & (across < ALIGNED) & (np.abs(rel[:, 2]) < ALIGNED)
    over = (along > -BEHIND) & (across < APPROACH)
    mode = 3 * hand + np.where(behind, 0, np.where(over, 1, 2))
    return np.where((reaching_weight > 0.99) & (norm > 1e-3), mode, MODES - 1)


def privileged(obs: np.ndarray, num_envs: int) -> np.ndarray:
    """Per state (goal shift, cube's distance to the table edge now, time into the episode / 2.5 s,
    the goal block at the episode's first step (9)), from the trajectories: data rows are
    step-major over `num_envs` envs."""
    steps = len(obs) // num_envs
    o = obs.reshape(steps, num_envs, -1)
    start = np.zeros((steps, num_envs), bool)
    start[0] = True
    jump = np.abs(np.diff(o[:, :, GOAL], axis=0)).max(-1) > 0.05
    clock_zero = (np.abs(o[1:, :, CLOCK]) < 1e-3) & (np.abs(np.abs(o[1:, :, CLOCK + 1]) - 1.0) < 1e-3)
    start[1:] = jump & clock_zero  # a reset: the goal block jumps and the clock reads its start
    out = np.zeros((steps, num_envs, 12), np.float32)
    for e in range(num_envs):
        cube_x = goal_x = shift = 0.0
        t0, first = 0, o[0, e, GOAL.start:WRISTS.stop]
        for t in range(steps):
            if start[t, e]:
                cube_x, goal_x, shift = episode_start_aim(o[t, e])
                t0, first = t, o[t, e, GOAL.start:WRISTS.stop]
            to_edge = cube_x + (o[t, e, 0] - goal_x) - TABLE_EDGE_X
            out[t, e, :3] = [shift, to_edge, min(t - t0, EPISODE_STEPS) / EPISODE_STEPS]
            out[t, e, 3:] = first
    return out.reshape(-1, 12)


class Net(nn.Module):
    """The blender's network (512-256-128 ELU) on normalised inputs, wrist − cube carried into
    reaching's subgoal. Output: the blender's (walking subgoal, reaching subgoal, per-joint
    logits) and the gate's logits (none without `gate`)."""

    def __init__(self, n_in: int, experts: int, gate: bool, mean: torch.Tensor, std: torch.Tensor):
        super().__init__()
        self.experts, self.gate = experts, gate
        self.register_buffer("mean", mean)
        self.register_buffer("std", std)
        self.out_dim = N_GOAL + N_SKILLS * N_JOINTS
        self.trunk = nn.Sequential(nn.Linear(n_in, 512), nn.ELU(), nn.Linear(512, 256), nn.ELU(),
                                   nn.Linear(256, 128), nn.ELU())
        n_head = experts * self.out_dim + (experts if experts > 1 else 0)
        self.head = nn.Linear(128, n_head + (MODES * 6 + MODES if gate else 0))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        y = self.head(self.trunk((x - self.mean) / self.std))
        n_out, gate_logits = self.experts * self.out_dim, None
        if self.experts > 1:
            mix = torch.softmax(y[:, n_out:n_out + self.experts], dim=1)
            out = (y[:, :n_out].reshape(-1, self.experts, self.out_dim) * mix[:, :, None]).sum(1)
            n_out += self.experts
        else:
            out = y[:, :n_out]
        reach = out[:, 3:9]
        if self.gate:
            candidates = y[:, n_out:n_out + MODES * 6].reshape(-1, MODES, 6)
            gate_logits = y[:, n_out + MODES * 6:]
            reach = (candidates * torch.softmax(gate_logits, dim=1)[:, :, None]).sum(1)
        return torch.cat([out[:, :3], reach + x[:, WRISTS], out[:, 9:]], dim=1), gate_logits  # the passthrough


def memory_columns(priv: np.ndarray, extra: list[str]) -> list[np.ndarray]:
    """The inputs `--privileged` names, from `privileged`'s columns."""
    return ([priv[:, :2]] * ("aim" in extra) + [priv[:, 2:3]] * ("time" in extra)
            + [priv[:, 3:12]] * ("start" in extra))


def closed_loop(net: Net, extra: list[str], policy: Path, seed: int, rollouts: int) -> tuple[float, int]:
    """BoxPush driven by `net` as `sb-eval` rolls out (2.5 s, no noise, pushes or friction
    randomisation; in the mirror, as the shipped blender): (mean score, falls)."""
    import skillblender as sb
    from box_push_outputs import FirstEpisodes
    from skillblender.blend import Skill, blend
    from skillblender.export import load_policy
    from skillblender.mirror import MirroredEpisodes

    meta = json.loads((policy / "policy.json").read_text())["blend"]
    skills = [Skill(load_policy(policy / s["dir"]), s["goal_dim"], s["low"], s["high"]) for s in meta["skills"]]
    for s in skills:
        s.obs_dim = s.policy.obs_dim
    env = MirroredEpisodes(sb.make("box_push", rollouts, seed=seed, threads=1, episode_s=2.5, obs_noise=False,
                                   push_interval_s=0, friction_randomization=False), meta["mirror"])
    obs, _ = env.reset()
    cube_x, goal_x, shift = episode_start_aim(obs)  # one episode per env: its first step is now
    first = obs[:, GOAL.start:WRISTS.stop].copy()
    score, t = FirstEpisodes(obs), 0
    while score.running.any():
        priv = np.stack([shift, cube_x + (obs[:, 0] - goal_x) - TABLE_EDGE_X,
                         np.full(rollouts, min(t, EPISODE_STEPS) / EPISODE_STEPS)], axis=1)
        cols = [obs] + memory_columns(np.concatenate([priv, first], axis=1), extra)
        with torch.no_grad():
            out, _ = net(torch.from_numpy(np.concatenate(cols, axis=1).astype(np.float32)))
        actions = blend(out.numpy(), obs, meta["task_goal_dim"], skills, meta["num_joints"])[0]
        obs, _, _, dones, info = env.step(np.ascontiguousarray(actions, np.float32))
        t += 1
        score.step(obs, dones, info["time_outs"])
    return float(score.final.mean()), int(score.fell.sum())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("data", help="OUT/data.npz of `python -m skillblender.distill box_push ... --save-data`")
    p.add_argument("--policy", default=str(ROOT / "assets" / "policies" / "box_push"),
                   help="a box_push blender whose policy.json gives the skills' subgoal ranges")
    p.add_argument("--num-envs", type=int, default=128, help="the run's --num-envs (rows per step)")
    p.add_argument("--experts", type=int, default=1, help="outputs mixed by a softmax gate (1: a plain layer)")
    p.add_argument("--privileged", default="", help="comma list of extra inputs: aim, time (default: none)")
    p.add_argument("--gate", action="store_true",
                   help="reaching's subgoal from a gate over the script's push modes, learnt by cross-entropy")
    p.add_argument("--gate-weight", type=float, default=1.0, help="weight of the gate's cross-entropy")
    p.add_argument("--closed-loop", default="", metavar="SEEDS",
                   help="comma list of seeds: drive BoxPush with the fitted network, --rollouts each")
    p.add_argument("--rollouts", type=int, default=60)
    p.add_argument("--save", help="write the fitted network here (torch state dict and its settings)")
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--subgoal-weight", type=float, default=300.0)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    extra = [f for f in a.privileged.split(",") if f]
    if unknown := set(extra) - {"aim", "time", "start"}:
        raise SystemExit(f"box_push_label_fit: unknown --privileged {sorted(unknown)} (known: aim, time, start)")
    if a.experts < 1 or a.epochs < 1:
        raise SystemExit("box_push_label_fit: --experts and --epochs must be ≥ 1")
    torch.manual_seed(a.seed)
    torch.set_num_threads(1)
    with np.load(a.data) as f:
        obs, weights, subgoals = f["obs"], f["weights"], f["subgoals"]
    if len(obs) % a.num_envs:
        raise SystemExit(f"box_push_label_fit: {len(obs)} states are not whole steps of {a.num_envs} envs")
    skills = json.loads((Path(a.policy) / "policy.json").read_text())["blend"]["skills"]
    low = np.concatenate([[s["low"]] * s["goal_dim"] for s in skills]).astype(np.float32)
    high = np.concatenate([[s["high"]] * s["goal_dim"] for s in skills]).astype(np.float32)
    subgoals = np.clip(subgoals, low, high)
    cols = [obs]
    priv = privileged(obs, a.num_envs) if extra or a.gate else None
    if extra:
        cols += memory_columns(priv, extra)
    modes = torch.from_numpy(push_modes(obs, priv, weights[:, 1].mean(1))) if a.gate else None
    X = torch.from_numpy(np.concatenate(cols, axis=1).astype(np.float32))
    W, G = torch.from_numpy(weights), torch.from_numpy(subgoals)
    env_row = np.arange(len(X)) % a.num_envs
    val = torch.from_numpy(np.flatnonzero(env_row % 8 == 0))
    train = torch.from_numpy(np.flatnonzero(env_row % 8 != 0))
    net = Net(X.shape[1], a.experts, a.gate, X[train].mean(0), X[train].std(0) + 1e-2)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)

    def losses(idx):
        y, gate_logits = net(X[idx])
        logp = torch.log_softmax(y[:, N_GOAL:].reshape(-1, N_SKILLS, N_JOINTS), dim=1)
        gate = nn.functional.cross_entropy(gate_logits, modes[idx]) if a.gate else torch.zeros(())
        hits = (gate_logits.argmax(1) == modes[idx]).float().mean() if a.gate else torch.zeros(())
        return -(W[idx] * logp).sum(1).mean(), (y[:, :N_GOAL] - G[idx]) ** 2, (gate, hits)

    batch, t0 = 2048, time.time()
    per_epoch = -(-len(train) // batch)
    for epoch in range(a.epochs):
        order = train[torch.randperm(len(train))]
        for b in range(per_epoch):
            lr = 0.5e-3 * (1 + np.cos(np.pi * (epoch * per_epoch + b) / (a.epochs * per_epoch)))  # cosine to 0
            for group in opt.param_groups:
                group["lr"] = lr
            ce, sq, (gate, _) = losses(order[b * batch:(b + 1) * batch])
            opt.zero_grad()
            (ce + a.subgoal_weight * sq.mean() + a.gate_weight * gate).backward()
            opt.step()
        with torch.no_grad():
            ce, sq, (gate, hits) = losses(val)
        print(f"epoch {epoch + 1}/{a.epochs} ({time.time() - t0:.0f} s): held-out weight cross-entropy {ce:.4f}, "
              f"reaching subgoal squared error {sq[:, 3:].mean():.6f} m²"
              + (f", gate cross-entropy {gate:.4f}, the script's mode in {hits:.1%}" if a.gate else ""), flush=True)
    reach = sq[:, 3:].mean(1).numpy()
    # Where the error sits: push states (reaching's mean weight ≥ 0.5) near a label jump > 3 cm.
    vi = val.numpy()
    push = weights[vi, 1].mean(1) >= 0.5
    steps = len(obs) // a.num_envs
    g = subgoals.reshape(steps, a.num_envs, -1)[:, :, 3:9]
    jumps = np.zeros((steps, a.num_envs), bool)
    jumps[1:] = np.abs(np.diff(g, axis=0)).max(-1) > 0.03
    near = np.zeros_like(jumps)
    for k in range(-3, 4):
        near |= np.roll(jumps, k, axis=0)
    near = near.reshape(-1)[vi]
    q = np.quantile(reach[push], [0.5, 0.9, 0.99])
    print(f"{Path(a.data).parent.name}, experts {a.experts}, gate {a.gate}, privileged {extra or 'none'}: held-out reaching "
          f"subgoal error {reach[push].mean():.6f} m² over push states (median {q[0]:.6f}, p90 {q[1]:.5f}, "
          f"p99 {q[2]:.5f}); {near[push].mean():.0%} of them within 3 steps of a label jump > 3 cm, "
          f"{reach[push & near].sum() / reach[push].sum():.0%} of the error")
    if a.save:
        torch.save({"state_dict": net.state_dict(), "args": vars(a), "n_in": X.shape[1]}, a.save)
    for seed in [int(s) for s in a.closed_loop.split(",") if s]:
        score, falls = closed_loop(net, extra, Path(a.policy), seed, a.rollouts)
        print(f"closed loop, seed {seed}, {a.rollouts} rollouts: {score:.4f} m, {falls} falls", flush=True)


if __name__ == "__main__":
    main()

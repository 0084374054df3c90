"""Distil a task's scripted blender into a learned one (DAgger): the starting point for PPO.

A blender trained from scratch with PPO has to discover walking up to a target, stopping and
handing the joints over to reaching. The scripted blender (`sb-eval --policy scripted`) already
does that; this trains the blender network of `sb-train task` (same architecture, per-joint
softmax weights) to output what the script outputs, on the states the network itself visits
(DAgger: the rollouts are driven by the script at first, by the network more and more).

    python -m skillblender.distill far_reach --skills-dir checkpoints/candidates --out runs/far_reach_bc
    sb-eval --task far_reach --policy runs/far_reach_bc/policy            # the distilled blender
    sb-train task far_reach --out runs/far_reach_ppo --init-from runs/far_reach_bc/policy \\
        --skills-dir checkpoints/candidates --critic-warmup 100           # PPO from there

Targets: the script's per-joint weights (cross-entropy against the network's softmax) and its
subgoals (squared error, both clamped to the skills' subgoal ranges). The network carries no
memory, so it has to read the script's phase (walking, standing, reaching) from the observation;
with `--memory` it also reads the task goal as it was at the episode's first step and the time
into the episode (skillblender/memory.py). With `--gate`
(BoxPush) its reaching subgoal is a gated mix of one candidate per mode of the script's push,
the gate learning the script's mode (`ScriptedBlender.push_modes`) by cross-entropy
(skillblender.blend.apply_gate). What each is worth for BoxPush: docs/scripted-blenders.md.

`--polish-epochs N` ends with N passes over all the data at a falling learning rate;
`--save-data` keeps the labelled states and `--from-data` fits a fresh network to them without
the simulator (`research/bench/box_push_label_fit.py` fits such data).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from .build import build
from .errors import CliError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m skillblender.distill", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("task", help="task env with a scripted blender (far_reach, button_press, box_push)")
    p.add_argument("--out", required=True, help="output folder (policy/ is the distilled blender)")
    p.add_argument("--skills-dir", help="frozen skills, one folder per skill (default: the shipped ones)")
    p.add_argument("--rounds", type=int, default=12, help="DAgger rounds (default 12)")
    p.add_argument("--steps", type=int, default=250, help="env steps per round and env (default 250 = 5 s)")
    p.add_argument("--num-envs", type=int, default=128)
    p.add_argument("--epochs", type=int, default=2, help="passes over all data gathered so far, per round")
    p.add_argument("--batch", type=int, default=2048)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument(
        "--polish-epochs",
        type=int,
        default=0,
        help="after the last round, this many more passes over all data gathered, the learning rate "
        "falling from --lr to 0 (cosine); the blender before them is kept in policy_rounds/ "
        "(default 0: none)",
    )
    p.add_argument(
        "--subgoal-weight",
        type=float,
        default=1.0,
        help="weight of the subgoal squared error against the weights' cross-entropy (default 1)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--goal-passthrough",
        action="store_true",
        help="give the network extra units that carry the task goal into a skill's subgoal from the "
        "start (configs.GOAL_PASSTHROUGH: FarReach's wrist − target into reaching's; "
        "skillblender.hierarchical.init_goal_passthrough)",
    )
    p.add_argument(
        "--mirror",
        metavar="RULE",
        help="run these episodes in the mirror (skillblender/mirror.py): left_pushes, or none; default: "
        "the task's config (BoxPush: left_pushes, as its script)",
    )
    p.add_argument(
        "--memory",
        action="store_true",
        help="the network also reads the task goal at the episode's first step and the time into the "
        "episode (skillblender/memory.py; tasks with a gait clock)",
    )
    p.add_argument(
        "--memory-horizon",
        type=float,
        default=None,
        metavar="S",
        help="with --memory: the time input saturates at 1 after S seconds (default 2.5, BoxPush's evaluation episode)",
    )
    p.add_argument(
        "--gate",
        action="store_true",
        help="one skill's subgoal is a gated mix of one candidate per mode of the script, the gate fitted "
        "to the script's mode (configs.GATED_SKILL: box_push's reaching)",
    )
    p.add_argument(
        "--gate-weight",
        type=float,
        default=1.0,
        help="weight of the gate's cross-entropy against the script's modes (default 1)",
    )
    p.add_argument("--threads", type=int, default=None, help="simulator threads (default: all cores)")
    p.add_argument(
        "--torch-threads",
        type=int,
        default=None,
        help="threads of the network's fitting (default: torch's, all cores; give 1 to each of two runs "
        "that share two cores)",
    )
    p.add_argument(
        "--save-data",
        action="store_true",
        help="also write every labelled state to OUT/data.npz (obs, weights, subgoals, and the "
        "script's modes with --gate): a later fit "
        "without the simulator (--from-data)",
    )
    p.add_argument(
        "--from-data",
        metavar="NPZ",
        help="no DAgger rounds: fit a fresh network to the labelled states of an earlier --save-data run "
        "for --polish-epochs passes (the same task, skills and flags it was gathered with)",
    )
    p.add_argument(
        "--teacher-correction",
        metavar="JSON",
        help="add a hindsight correction to the script's reaching subgoal (python -m "
        "skillblender.hindsight): the network learns the script plus it, from its observation",
    )
    p.add_argument(
        "--hidden-dims",
        metavar="N,N,N",
        help="the blender network's hidden layers (default: the task's training config)",
    )
    return p


def subgoal_bounds(skills):
    """The skills' subgoal clamps, one value per subgoal entry: (low, high)."""
    import torch

    return (
        torch.cat([torch.full((s.goal_dim,), s.low) for s in skills]),
        torch.cat([torch.full((s.goal_dim,), s.high) for s in skills]),
    )


def imitation_loss(actor, raw_obs, weights, subgoals, modes=None):
    """(cross entropy of the blender's per-joint softmax against the script's weights, squared error
    of its subgoals against the script's, clamped to the skills' subgoal ranges, cross entropy of
    its gate against the script's modes: zero without a gate or modes), as torch scalars."""
    import torch

    from .hierarchical import blender_output

    skills = actor.blend_skills
    n_goal = sum(s.goal_dim for s in skills)
    low, high = subgoal_bounds(skills)
    out, gate_logits = blender_output(actor, actor.mlp(actor.obs_normalizer(raw_obs)))
    logp = torch.log_softmax(out[:, n_goal:].reshape(-1, len(skills), weights.shape[-1]), dim=1)
    ce = -(weights * logp).sum(1).mean()
    mse = ((out[:, :n_goal] - subgoals.clamp(low, high)) ** 2).mean()
    gate = (
        torch.zeros(())
        if gate_logits is None or modes is None
        else torch.nn.functional.cross_entropy(gate_logits, modes.long())
    )
    return ce, mse, gate


def plot_rounds(rounds: list[dict], png: Path, title: str) -> None:
    """The distillation curve: the weight cross-entropy and subgoal error (and the gate's
    cross-entropy, for a gated blender) on all data gathered so far, and the falls of each round's
    rollouts, against env steps; the polish epochs' end (if any) as stars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    polish = [r for r in rounds if "polish_epoch" in r]
    rounds = [r for r in rounds if "round" in r]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    if not rounds:  # a fit to earlier data (--from-data): the losses per epoch
        ax.plot([r["weight_ce"] for r in polish], "o-", label="weight cross-entropy")
        ax.plot([r["subgoal_mse"] for r in polish], "s-", label="subgoal squared error")
        if "gate_ce" in polish[0]:
            ax.plot([r["gate_ce"] for r in polish], "^-", label="gate cross-entropy")
        ax.set_xlabel("epoch over the data")
    else:
        steps = np.array([r["env_steps"] for r in rounds]) / 1e6
        ax.plot(steps, [r["weight_ce"] for r in rounds], "o-", label="weight cross-entropy")
        ax.plot(steps, [r["subgoal_mse"] for r in rounds], "s-", label="subgoal squared error")
        losses = ["weight_ce", "subgoal_mse"]
        if "gate_ce" in rounds[0]:
            ax.plot(steps, [r["gate_ce"] for r in rounds], "^-", label="gate cross-entropy")
            losses.append("gate_ce")
        if polish:  # no new env steps: the polished losses stand at the last round's
            ax.plot(
                [steps[-1]] * len(losses),
                [polish[-1][k] for k in losses],
                "k*",
                markersize=10,
                label=f"after {len(polish)} polish epochs",
            )
        ax.set_xlabel("env steps (millions)")
        ax2 = ax.twinx()
        ax2.bar(
            steps,
            [r["falls"] for r in rounds],
            width=0.6 * (steps[1] - steps[0]) if len(steps) > 1 else 0.01,
            color="tab:red",
            alpha=0.25,
            label="falls in the round",
        )
        ax2.set_ylabel("falls per round", color="tab:red")
    ax.set_yscale("log")
    ax.set_ylabel("loss on all data so far")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    import torch
    from tqdm import tqdm

    from . import _native
    from .configs import TASKS, joint_noise, train_config
    from .export import export_actor
    from .paths import policies_dir

    a = _parser().parse_args(argv)
    if not a.subgoal_weight > 0:
        raise SystemExit(f"distill: --subgoal-weight must be > 0, got {a.subgoal_weight}")
    if a.polish_epochs < 0:
        raise SystemExit(f"distill: --polish-epochs must be ≥ 0, got {a.polish_epochs}")
    if a.torch_threads is not None and a.torch_threads < 1:
        raise SystemExit(f"distill: --torch-threads must be ≥ 1, got {a.torch_threads}")
    if not a.gate_weight >= 0:
        raise SystemExit(f"distill: --gate-weight must be ≥ 0, got {a.gate_weight}")
    if a.memory_horizon is not None and not a.memory:
        raise SystemExit("distill: --memory-horizon sets --memory's horizon: give --memory too")
    if a.from_data and not a.polish_epochs:
        raise SystemExit("distill: --from-data fits for --polish-epochs passes: give it more than 0")
    if a.task not in TASKS:
        raise SystemExit(f"distill: unknown task {a.task!r} (known: {', '.join(TASKS)})")
    skills_dir = Path(a.skills_dir) if a.skills_dir else policies_dir()
    out = Path(a.out)
    cfg = joint_noise(train_config(a.task))  # a student differentiates through its skills
    cfg["num_envs"] = a.num_envs
    if a.mirror is not None:
        cfg["mirror"] = a.mirror
    if a.memory:
        from .memory import DEFAULT_HORIZON_S

        cfg["memory"] = {"horizon_s": a.memory_horizon if a.memory_horizon is not None else DEFAULT_HORIZON_S}
    if a.gate:
        from .configs import GATED_SKILL

        if a.task not in GATED_SKILL:
            raise SystemExit(
                f"distill: no gated subgoal is set for {a.task} (configs.GATED_SKILL: {', '.join(GATED_SKILL)})"
            )
        cfg["actor"]["gate"] = {"skill": GATED_SKILL[a.task], "modes": int(_native.ScriptedBlender.push_mode_count)}
    if a.hidden_dims:
        try:
            cfg["actor"]["hidden_dims"] = [int(h) for h in a.hidden_dims.split(",")]
        except ValueError:
            raise SystemExit(
                f"distill: --hidden-dims takes comma-separated layer widths, got {a.hidden_dims!r}"
            ) from None
        if not all(h > 0 for h in cfg["actor"]["hidden_dims"]):
            raise SystemExit(f"distill: --hidden-dims must be positive, got {a.hidden_dims!r}")
    correction = None
    if a.teacher_correction:
        from .hindsight import SubgoalCorrection, target_features

        try:
            correction = SubgoalCorrection.load(a.teacher_correction)
        except ValueError as e:
            raise SystemExit(f"distill: {e}") from None
        if correction.task != a.task or cfg.get("mirror"):
            raise SystemExit(
                f"distill: {a.teacher_correction} corrects {correction.task}'s script, unmirrored; "
                f"this is {a.task}" + (" in the mirror" if correction.task == a.task else "")
            )
    data = None
    if a.from_data:
        try:
            with np.load(a.from_data) as f:
                data = {k: f[k] for k in ("obs", "weights", "subgoals") + ("modes",) * a.gate}
        except (OSError, KeyError, ValueError) as e:
            raise SystemExit(
                f"distill: cannot read the labelled states in {a.from_data}: {e}"
                + (" (--gate needs the script's modes: gather with --gate --save-data)" if a.gate else "")
            ) from None
    passthrough = None
    if a.goal_passthrough:
        from .configs import GOAL_PASSTHROUGH

        if a.task not in GOAL_PASSTHROUGH:
            raise SystemExit(
                f"distill: no goal passthrough is set for {a.task} (configs.GOAL_PASSTHROUGH: "
                f"{', '.join(GOAL_PASSTHROUGH)})"
            )
        passthrough = GOAL_PASSTHROUGH[a.task]
        k = passthrough["goal"][1] - passthrough["goal"][0]
        cfg["actor"]["hidden_dims"] = [h + k for h in cfg["actor"]["hidden_dims"]]
    if a.torch_threads:
        torch.set_num_threads(a.torch_threads)
    out.mkdir(parents=True, exist_ok=True)
    try:
        env, _, runner = build(a.task, cfg, a.seed, a.threads, skills_dir, run_dir=out)
    except CliError as e:
        raise SystemExit(f"distill: {e}") from None
    od = getattr(env, "task_obs_dim", env.num_obs)  # the task observation; any memory block after it
    actor = runner.alg.get_policy()
    teacher = _native.ScriptedBlender(a.task, str(skills_dir))
    if teacher.skill_names != [f.name for f in actor.frozen]:
        raise SystemExit(
            f"distill: the script blends {teacher.skill_names}, the blender {[f.name for f in actor.frozen]}"
        )
    from .blend import blend_torch
    from .hierarchical import blender_output
    from .mirror import script_labels

    if correction is not None:
        from .blend import output_from, subgoal_slice

        corrected = subgoal_slice([(f.name, f.goal_dim) for f in actor.frozen], correction.skill)

    def corrected_labels():
        """The script's (actions, weights, subgoals), its reaching subgoal shifted by the
        correction and its actions blended from that."""
        expert_actions, w_star, g_star = script_labels(teacher, env)
        if correction is None:
            return expert_actions, w_star, g_star
        g_star[:, corrected] += correction(target_features(env))
        with torch.no_grad():
            act, _, _ = blend_torch(
                torch.from_numpy(output_from(g_star, w_star)),
                torch.from_numpy(env.obs[:, :od]),
                actor.task_goal_dim,
                actor.blend_skills,
                actor.num_joints,
                actor.per_joint,
            )
        return act.numpy(), w_star, g_star

    n_goal = sum(s.goal_dim for s in actor.blend_skills)
    opt = torch.optim.Adam(actor.mlp.parameters(), lr=a.lr)

    def fit_epoch(X, W, G, M, schedule=None) -> list[tuple[float, float, float]]:
        """One pass over the data in random batches (M: the script's modes, or None); `schedule(i)`
        sets the learning rate of batch i."""
        out = []
        perm = torch.randperm(len(X))
        for n, i in enumerate(range(0, len(X), a.batch)):
            if schedule is not None:
                for group in opt.param_groups:
                    group["lr"] = schedule(n)
            idx = perm[i : i + a.batch]
            ce, mse, gate = imitation_loss(actor, X[idx], W[idx], G[idx], None if M is None else M[idx])
            opt.zero_grad()
            (ce + a.subgoal_weight * mse + a.gate_weight * gate).backward()
            opt.step()
            out.append((ce.item(), mse.item(), gate.item()))
        return out

    def start_network() -> None:
        """What the network needs once its observation normaliser holds its statistics."""
        actor.obs_normalizer.eval()
        if passthrough:
            from .hierarchical import init_goal_passthrough

            init_goal_passthrough(actor, passthrough["skill"], tuple(passthrough["goal"]))

    rng = np.random.default_rng(a.seed)
    data_obs, data_w, data_g, data_m = [], [], [], []
    log, t0, env_steps = [], time.time(), 0
    if data is not None:
        if data["obs"].shape[1] != env.num_obs or data["subgoals"].shape[1] != n_goal:
            raise SystemExit(
                f"distill: {a.from_data} holds {data['obs'].shape[1]} observation and "
                f"{data['subgoals'].shape[1]} subgoal columns, this blender takes {env.num_obs} and "
                f"{n_goal}: gathered with other flags (--memory?) or skills"
            )
        X, W, G = (torch.from_numpy(data[k]) for k in ("obs", "weights", "subgoals"))
        M = torch.from_numpy(data["modes"]) if a.gate else None
        env_steps = len(X)  # the data's cost (a state per env step): this fit steps no env
        actor.obs_normalizer.train()
        actor.obs_normalizer.update(X)
        start_network()
    obs, _ = env.reset()
    bar = tqdm(range(0 if data is not None else a.rounds), desc=f"distil {a.task}", unit="round")
    for r in bar:
        # DAgger: round r drives a shrinking share of the envs with the script, the rest with the
        # network; every visited state is labelled by the script.
        beta = max(0.0, 1.0 - r / max(1, a.rounds - 2))
        scripted_env = rng.random(a.num_envs) < beta
        fell = 0
        for _ in range(a.steps):
            x = torch.from_numpy(obs)
            expert_actions, w_star, g_star = corrected_labels()
            if a.gate:  # the script's mode per row, in the frame the labels are in
                data_m.append(teacher.push_modes())
            if r == 0:
                actor.obs_normalizer.train()
                actor.obs_normalizer.update(x)
            with torch.no_grad():
                out_net, _ = blender_output(actor, actor.mlp(actor.obs_normalizer(x)))
                student, _, _ = blend_torch(
                    out_net, x[:, :od], actor.task_goal_dim, actor.blend_skills, actor.num_joints, actor.per_joint
                )
            act = np.where(scripted_env[:, None], expert_actions, student.numpy())
            data_obs.append(obs.copy())
            data_w.append(w_star)
            data_g.append(g_star)
            obs, _, _, done, info = env.step(np.ascontiguousarray(act, dtype=np.float32))
            fell += int((done.astype(bool) & ~info["time_outs"].astype(bool)).sum())
            env_steps += a.num_envs
        if r == 0:
            start_network()
        X = torch.from_numpy(np.concatenate(data_obs))
        W = torch.from_numpy(np.concatenate(data_w))
        G = torch.from_numpy(np.concatenate(data_g))
        M = torch.from_numpy(np.concatenate(data_m)) if a.gate else None
        losses = []
        for _ in range(a.epochs):
            losses += fit_epoch(X, W, G, M)
        ce, mse, gate = np.mean(losses[-20:], axis=0)
        log.append(
            {
                "round": r,
                "script_share": round(beta, 3),
                "falls": fell,
                "samples": len(X),
                "weight_ce": round(float(ce), 5),
                "subgoal_mse": round(float(mse), 5),
                **({"gate_ce": round(float(gate), 5)} if a.gate else {}),
                "env_steps": env_steps,
                "wall_s": round(time.time() - t0, 1),
            }
        )
        bar.set_postfix(
            script=f"{beta:.2f}",
            falls=fell,
            ce=f"{ce:.4f}",
            mse=f"{mse:.4f}",
            **({"gate": f"{gate:.3f}"} if a.gate else {}),
        )
    if a.save_data:
        np.savez(
            out / "data.npz",
            obs=X.numpy(),
            weights=W.numpy(),
            subgoals=G.numpy(),
            **({"modes": M.numpy()} if a.gate else {}),
        )
    extra = {
        "seed": a.seed,
        "distilled_from": f"scripted {a.task} over {skills_dir}"
        + (f", its reaching subgoal corrected by {a.teacher_correction}" if a.teacher_correction else ""),
    }
    if a.from_data:
        extra["fitted_to"] = str(a.from_data)
    elif a.polish_epochs:
        # The data's last passes with a falling learning rate: the subgoals' precision, which the
        # push needs to within centimetres, is what the rounds' single pass at a fixed rate leaves
        # short (docs/scripted-blenders.md).
        export_actor(
            actor,
            out / "policy_rounds",
            env=env,
            iterations=a.rounds,
            env_steps=env_steps,
            extra={**extra, "wall_s": round(time.time() - t0, 1)},
        )
    if a.polish_epochs:
        per_epoch = -(-len(X) // a.batch)
        total = a.polish_epochs * per_epoch
        for e in tqdm(range(a.polish_epochs), desc="polish", unit="epoch"):
            losses = fit_epoch(
                X, W, G, M, lambda n, e=e: 0.5 * a.lr * (1 + np.cos(np.pi * (e * per_epoch + n) / total))
            )
            ce, mse, gate = np.mean(losses, axis=0)
            log.append(
                {
                    "polish_epoch": e,
                    "samples": len(X),
                    "weight_ce": round(float(ce), 5),
                    "subgoal_mse": round(float(mse), 5),
                    **({"gate_ce": round(float(gate), 5)} if a.gate else {}),
                    "env_steps": env_steps,
                    "wall_s": round(time.time() - t0, 1),
                }
            )
    export_actor(
        actor,
        out / "policy",
        env=env,
        iterations=0 if data is not None else a.rounds,
        env_steps=env_steps,
        extra={**extra, "wall_s": round(time.time() - t0, 1), "polish_epochs": a.polish_epochs},
    )
    (out / "distill.json").write_text(json.dumps({"args": vars(a), "rounds": log}, indent=1) + "\n")
    extras = [n for n, on in (("memory", a.memory), ("gate", a.gate)) if on]
    with_ = f" with {', '.join(extras)}" if extras else ""
    plot_rounds(
        log,
        out / "policy" / "training_curve.png",
        f"{a.task}: blender fitted to {Path(a.from_data).parent.name}'s labelled states"
        if data is not None
        else f"{a.task}: blender{with_} distilled from its script"
        f"{' + hindsight subgoal correction' if a.teacher_correction else ''} ({a.rounds} DAgger rounds)",
    )
    print(f"distilled blender written to {out / 'policy'} ({env_steps:,} env steps, {time.time() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The paper's Tables 1 and 2 from the shipped policies: `python -m skillblender.tables` evaluates
every row's policy with sb-eval's protocol (through the binding) on report seeds that no
checkpoint was selected on, and writes docs/results.md, docs/results.json and the figures in
docs/results/ (accuracy against env steps per task, from each row's learning curve; the per-joint
blend weights over one episode).

    python -m skillblender.tables [--rollouts 200] [--seeds 3,4] [--tasks far_reach,box_push]

A row's policy lives in `assets/policies/<task>-<variant>/` (`sb-train task <task> --variant
<variant>`, then `sb-train export RUN --to assets/policies/<task>-<variant>`), the RL blender in
`<task>-rl/`; further training seeds of a row in `<task>-<variant>-seed<N>/`. A cell is the mean
over a row's training seeds (SD and min–max beside it). Rows whose policy is not there are listed
as not trained, with the command that trains them. Reference rows, not RL: the shipped (distilled)
blender `assets/policies/<task>/` and the task's scripted blender.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import statistics
import sys
import textwrap
from pathlib import Path

from .configs import VARIANTS
from .evaluation import evaluate
from .paths import policies_dir

# (row, folder suffix, which table)
ROWS = [
    ("SkillBlender-RL", "rl", 1),
    ("PPO", "ppo", 1),
    ("ExBody-style", "exbody", 1),
    ("Scalar weights", "scalar", 2),
    ("w/o Locomotion", "no_locomotion", 2),
    ("w/o Manipulation", "no_manipulation", 2),
]
REFERENCE = [
    ("distilled blender (reference, not RL)", "distilled"),
    ("scripted blender (reference, not RL)", "scripted"),
]
# The paper's accuracy (m), Tables 1 and 2, and the official blender's configured samples
# (4,096 envs × 60 steps × its iterations, docs/reference.md §4.2).
PAPER = {
    "far_reach": {
        "PPO": 0.033,
        "ExBody-style": 0.109,
        "SkillBlender-RL": 0.029,
        "w/o Locomotion": 0.451,
        "w/o Manipulation": 0.232,
        "Scalar weights": 0.203,
    },
    "box_push": {
        "PPO": 0.093,
        "ExBody-style": 0.053,
        "SkillBlender-RL": 0.010,
        "w/o Locomotion": 0.039,
        "w/o Manipulation": 0.047,
        "Scalar weights": 0.025,
    },
}
OFFICIAL_SAMPLES = {"far_reach": 3.7e9, "box_push": 7.4e9}
# The paper's Table 1 proxies where it gives them: avg(|roll|, |pitch|) (rad), root height (m),
# mean |τ| (N·m), energy.
PAPER_PROXIES = {"far_reach": {"SkillBlender-RL": (0.061, 0.915, 17.4, 43.1), "PPO": (0.241, 0.823, 28.7, 62.2)}}
PROXIES = ("base_roll", "base_pitch", "root_height", "dof_torque", "dof_energy")


def measure(task: str, policy, seeds: list[int], rollouts: int, threads: int | None) -> dict:
    """One policy on the report seeds: accuracy (mean over seeds), falls per 100, the proxies."""
    runs = [evaluate(task, policy, rollouts=rollouts, seed=s, threads=threads) for s in seeds]
    acc = [r["accuracy"] for r in runs if r["accuracy"] is not None]
    out = {
        "accuracy": statistics.mean(acc) if acc else None,
        "accuracy_per_seed": [r["accuracy"] for r in runs],
        "falls_per_100": 100 * sum(r["falls"] for r in runs) / sum(r["rollouts"] for r in runs),
        "rollouts": sum(r["rollouts"] for r in runs),
        "seeds": seeds,
    }
    for k in PROXIES:
        out[k] = statistics.mean(r[k] for r in runs)
    if runs[0].get("accuracy_untouched") is not None:
        out["accuracy_untouched"] = statistics.mean(r["accuracy_untouched"] for r in runs)
    return out


def seed_dirs(root: Path, task: str, suffix: str) -> list[Path]:
    """A row's trained policies: `<task>-<suffix>/` and any `<task>-<suffix>-seed<N>/`."""
    dirs = [root / f"{task}-{suffix}", *sorted(root.glob(f"{task}-{suffix}-seed*"))]
    return [d for d in dirs if (d / "policy.json").is_file()]


def training_of(d: Path) -> dict:
    meta = json.loads((d / "policy.json").read_text())
    return {
        "policy": d.name,
        "training_seed": meta.get("seed"),
        "env_steps": meta["training"].get("env_steps"),
        "wall_s": meta.get("wall_s"),
    }


def aggregate(cells: list[dict]) -> dict:
    """A row's cell over its training seeds: the mean of each metric, accuracy's SD and min–max."""
    acc = [c["accuracy"] for c in cells if c["accuracy"] is not None]
    out = {k: statistics.mean(c[k] for c in cells) for k in ("falls_per_100", *PROXIES)}
    out |= {
        "accuracy": statistics.mean(acc) if acc else None,
        "accuracy_sd": statistics.stdev(acc) if len(acc) > 1 else None,
        "accuracy_min": min(acc, default=None),
        "accuracy_max": max(acc, default=None),
        "training_seeds": len(cells),
        "rollouts": cells[0]["rollouts"],
        "seeds": cells[0]["seeds"],
    }
    if "accuracy_untouched" in cells[0]:
        out["accuracy_untouched"] = cells[0]["accuracy_untouched"]
    return out


def rows_for(task: str, root: Path) -> list[dict]:
    """Every row of both tables for `task`: its policies (none if not trained) and its command."""
    out = []
    for name, suffix, table in ROWS:
        train = f"sb-train task {task}" + ("" if suffix == "rl" else f" --variant {suffix}")
        if suffix not in VARIANTS and suffix != "rl":
            train = None  # no training config for it yet
        out.append({"row": name, "table": table, "dirs": seed_dirs(root, task, suffix), "train": train})
    for name, which in REFERENCE:
        dirs = ["scripted"] if which == "scripted" else [d for d in [root / task] if (d / "policy.json").is_file()]
        out.append({"row": name, "table": 0, "dirs": dirs, "train": None})
    return out


def fmt(v, digits=3):
    return "–" if v is None else f"{v:.{digits}f}"


def millions(v) -> str:
    return "–" if v is None else f"{v / 1e6:.1f} M"


def budget_line(task: str, rows: list[dict]) -> str:
    steps = sorted({t["env_steps"] for r in rows if r["table"] for t in r.get("training", []) if t["env_steps"]})
    if not steps:
        return "No row is trained yet."
    share = f"{100 * steps[-1] / OFFICIAL_SAMPLES[task]:.2g} %" if task in OFFICIAL_SAMPLES else "–"
    # Equal to within one iteration's samples: a flat PPO iteration is 6,144 env steps, a blender's 30,720.
    equal = (
        "every trained row"
        if steps[-1] - steps[0] <= 0.001 * steps[-1]
        else f"rows differ: {', '.join(map(millions, steps))}"
    )
    return (
        f"Budget: {millions(steps[-1])} env steps per training run ({equal}; {share} of the official "
        f"blender's configured samples)."
    )


def table_lines(task: str, rows: list[dict]) -> list[str]:
    lines = [
        "| row | accuracy (m) | SD, min–max | paper | falls / 100 | roll | pitch | height | \\|τ\\| | energy "
        "| env steps | seeds |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        m = r.get("metrics")
        paper = PAPER.get(task, {}).get(r["row"])
        if m is None:
            what = f"not trained (`{r['train']}`)" if r["train"] else "no training config yet"
            lines.append(f"| {r['row']} | {what} | | {fmt(paper)} | | | | | | | | |")
            continue
        spread = (
            f"{fmt(m['accuracy_sd'], 4)}, {fmt(m['accuracy_min'], 4)}–{fmt(m['accuracy_max'], 4)}"
            if m["accuracy_sd"] is not None
            else ""
        )
        steps = millions(statistics.mean(t["env_steps"] for t in r["training"])) if r.get("training") else "–"
        lines.append(
            f"| {r['row']} | {fmt(m['accuracy'], 4)} | {spread} | {fmt(paper)} | {m['falls_per_100']:.1f} | "
            f"{fmt(m['base_roll'])} | {fmt(m['base_pitch'])} | {fmt(m['root_height'])} | "
            f"{fmt(m['dof_torque'], 1)} | {fmt(m['dof_energy'], 1)} | {steps} | {m['training_seeds']} |"
        )
    return lines


def markdown(results: dict, seeds: list[int], rollouts: int, figures: dict) -> str:
    intro = (
        f"Generated by `python -m skillblender.tables` on {results['date']}: sb-eval's protocol on evaluation "
        f"seeds {', '.join(map(str, seeds))} ({rollouts} rollouts each; no checkpoint was selected on them), "
        "every learned row trained on the same task env and reward over the same frozen shipped skills (the "
        "ExBody-style row over its own tracker: a walking trained while the env moved its torso and arms between "
        "random smooth postures, which stand in for motion-capture references, none being on this machine; its "
        "155 M pretraining env steps are not in the row's budget, as the skills' are not). Accuracy in "
        "m (lower is better): the mean over the report seeds, then over a row's training seeds (SD and "
        "min–max across training seeds where there are several); falls per 100 rollouts; the proxies with "
        "the paper's definitions (mean |roll|, |pitch| in rad, root height in m, mean |τ| in N·m, energy = "
        "mean|q̇| × mean|τ|). Env steps are control steps (50 Hz) seen in training; a blender deciding every "
        "5 steps makes a fifth as many decisions. A row without a policy is not trained yet: its command "
        "trains it. The reference rows are not RL: the distilled blender imitates the scripted one (BoxPush's "
        "over its own reaching, trained inside BoxPush; the scripted row runs over the shipped skills)."
    )
    lines = ["# Results: the paper's Tables 1 and 2 on this machine", "", *textwrap.wrap(intro, 110), ""]
    for task, rows in results["tasks"].items():
        lines += [f"## {task}", "", *textwrap.wrap(budget_line(task, rows), 110), ""]
        for table, title in (
            (1, "Table 1: against flat PPO and an ExBody-style generalist"),
            (2, "Table 2: ablations of the blend"),
        ):
            chosen = [
                r
                for r in rows
                if r["table"] == table or r["row"] == "SkillBlender-RL" or (table == 1 and r["table"] == 0)
            ]
            lines += [f"### {title}", "", *table_lines(task, chosen), ""]
            if table == 1 and task in PAPER_PROXIES:
                said = "; ".join(f"{row} {' / '.join(map(str, v))}" for row, v in PAPER_PROXIES[task].items())
                lines += [
                    *textwrap.wrap(
                        f"The paper's proxies (avg of |roll| and |pitch| / height / |τ| / energy): {said}.", 110
                    ),
                    "",
                ]
        untouched = next(
            (
                r["metrics"]["accuracy_untouched"]
                for r in rows
                if r.get("metrics") and "accuracy_untouched" in r["metrics"]
            ),
            None,
        )
        if untouched is not None:
            lines += [f"Leaving the cube where it starts scores {untouched:.4f} m.", ""]
        for caption, path in figures.get(task, []):
            lines += [f"![{Path(path).stem}]({path})", "", *textwrap.wrap(caption, 110), ""]
    return "\n".join(lines)


def plot_curves(task: str, rows: list[dict], path: Path) -> bool:
    """Accuracy against env steps for every trained row (its learning curve, eval.csv: the selection
    seed). False if no row has a curve."""
    curves = []
    for r in rows:
        for d in r["dirs"]:
            if isinstance(d, Path) and (d / "eval.csv").is_file():
                with open(d / "eval.csv") as f:
                    pts = [(int(x["env_steps"]), float(x["accuracy"])) for x in csv.DictReader(f) if x["accuracy"]]
                if pts:
                    curves.append((f"{r['row']} ({d.name})", pts))
    if not curves:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for label, pts in curves:
        ax.plot([p[0] / 1e6 for p in pts], [p[1] for p in pts], marker=".", label=label)
    for name, acc in PAPER.get(task, {}).items():
        if name == "SkillBlender-RL":
            ax.axhline(acc, color="grey", ls="--", lw=0.8, label=f"paper's SkillBlender ({acc} m)")
    ax.set(
        xlabel="env steps (M)", ylabel="accuracy (m, lower is better)", title=f"{task}: learning curves", ylim=(0, None)
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def plot_blend_weights(task: str, policy: Path, path: Path, seed: int) -> None:
    """The per-joint weight of each skill over one episode of `policy` (rows: joints, columns: time),
    under the lengths of the task goal's 3-vectors (FarReach: each wrist to its target; BoxPush: cube
    to goal, each wrist to the cube), so that walking-then-reaching reads at a glance."""
    import matplotlib
    import numpy as np

    from . import _native
    from .env import env_spec, make

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    blender = _native.BlendedPolicy(str(policy))
    meta = json.loads((policy / "policy.json").read_text())
    skills = [s["name"] for s in meta["blend"]["skills"]]
    env = make(task, 1, seed=seed, threads=1)
    obs, _ = env.reset()
    lo, hi = meta["obs_layout"]["goal"]
    weights, goal, dt = [], [], meta["policy_dt"]
    for _ in range(round(env_spec(task)["episode_s"] / dt)):
        actions, w, _ = blender.act(np.asarray(obs, dtype=np.float32))
        weights.append(w[0].copy())
        goal.append(np.linalg.norm(np.asarray(obs[0, lo:hi]).reshape(-1, 3), axis=1))  # per 3-vector
        obs, _, _, dones, _ = env.step(actions)
        if dones[0]:
            break
    w = np.stack(weights)  # T × K × J
    t = np.arange(len(w)) * dt
    fig, axes = plt.subplots(
        len(skills) + 1,
        1,
        figsize=(9, 2 + 2.2 * len(skills)),
        sharex=True,
        gridspec_kw={"height_ratios": [0.6] + [1] * len(skills)},
    )
    axes[0].plot(t, np.stack(goal))
    axes[0].set(
        ylabel="goal |·| (m)", title=f"{task}: per-joint blend weights over one episode ({policy.name}, seed {seed})"
    )
    for k, (ax, name) in enumerate(zip(axes[1:], skills)):
        im = ax.imshow(
            w[:, k, :].T,
            aspect="auto",
            vmin=0,
            vmax=1,
            cmap="viridis",
            interpolation="nearest",
            extent=(t[0], t[-1] + dt, len(meta["joint_names"]) - 0.5, -0.5),
        )
        ax.set_yticks(
            range(len(meta["joint_names"])), [j.removesuffix("_joint") for j in meta["joint_names"]], fontsize=6
        )
        ax.set_ylabel(name)
    axes[-1].set_xlabel("time (s)")
    fig.subplots_adjust(left=0.17)  # room for the joint names and the skill's name beside them
    fig.colorbar(im, ax=axes[1:], label="weight")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m skillblender.tables", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--rollouts", type=int, default=200, help="rollouts per seed (default 200)")
    p.add_argument("--seeds", default="3,4", help="report seeds, comma-separated (default 3,4)")
    p.add_argument("--tasks", default="far_reach,box_push", help="tasks (default far_reach,box_push)")
    p.add_argument("--threads", type=int, help="simulator threads (default: all cores)")
    p.add_argument("--out", default=None, help="folder for results.md, results.json and results/ (default docs/)")
    p.add_argument(
        "--markdown-only", action="store_true", help="rewrite results.md from the folder's results.json and figures"
    )
    a = p.parse_args(argv)
    try:
        seeds = [int(s) for s in a.seeds.split(",")]
    except ValueError:
        print(f"tables: error: --seeds takes comma-separated integers, got {a.seeds!r}", file=sys.stderr)
        return 2
    if a.rollouts < 1 or any(s < 0 for s in seeds):
        print("tables: error: --rollouts must be ≥ 1 and seeds ≥ 0", file=sys.stderr)
        return 2
    tasks = a.tasks.split(",")
    if unknown := [t for t in tasks if t not in PAPER]:
        print(f"tables: error: no table for {', '.join(unknown)} (tables: {', '.join(PAPER)})", file=sys.stderr)
        return 2
    root = policies_dir()
    repo = root.parent.parent
    out = Path(a.out) if a.out else repo / "docs"
    if not out.is_dir():
        print(f"tables: error: --out {out} is not a folder", file=sys.stderr)
        return 2
    if a.markdown_only:
        try:
            results = json.loads((out / "results.json").read_text())
        except (OSError, ValueError) as e:
            print(f"tables: error: --markdown-only needs {out / 'results.json'}: {e}", file=sys.stderr)
            return 2
        (out / "results.md").write_text(
            markdown(results, results["seeds"], results["rollouts_per_seed"], results.get("figures", {}))
        )
        print(f"wrote {out / 'results.md'}")
        return 0
    results = {"date": datetime.date.today().isoformat(), "seeds": seeds, "rollouts_per_seed": a.rollouts, "tasks": {}}
    figures: dict[str, list] = {}
    # A subset of the tasks is measured again; the others' rows stay as the folder's results.json
    # holds them, which is only a table if they were measured under the same protocol.
    try:
        kept = json.loads((out / "results.json").read_text()) if (out / "results.json").is_file() else {}
    except (OSError, ValueError) as e:
        print(f"tables: error: cannot read {out / 'results.json'}: {e}", file=sys.stderr)
        return 2
    if others := sorted(set(kept.get("tasks", {})) - set(tasks)):
        if (kept.get("seeds"), kept.get("rollouts_per_seed")) != (seeds, a.rollouts):
            print(
                f"tables: error: {out / 'results.json'} holds {', '.join(others)} on seeds {kept.get('seeds')} × "
                f"{kept.get('rollouts_per_seed')} rollouts; measure every task again or use the same --seeds and "
                "--rollouts",
                file=sys.stderr,
            )
            return 2
        results["tasks"] = {t: rows for t, rows in kept["tasks"].items() if t not in tasks}
        figures = {t: f for t, f in kept.get("figures", {}).items() if t not in tasks}
    (out / "results").mkdir(exist_ok=True)
    for task in tasks:
        rows = rows_for(task, root)
        for r in rows:
            if not r["dirs"]:
                continue
            print(f"{task}: {r['row']} …", file=sys.stderr, flush=True)
            try:
                cells = [measure(task, d, seeds, a.rollouts, a.threads) for d in r["dirs"]]
            except (ValueError, KeyError, OSError) as e:
                print(f"tables: error: {task} {r['row']}: {e}", file=sys.stderr)
                return 2
            r["metrics"] = aggregate(cells)
            r["per_training_seed"] = cells
            if r["table"]:  # a learned row: its training budget (the reference rows are not RL)
                r["training"] = [training_of(d) for d in r["dirs"]]
        figures[task] = []
        if plot_curves(task, rows, out / "results" / f"{task}_curves.png"):
            figures[task].append(
                (
                    f"{task}: accuracy against env steps of every trained row, from its learning "
                    "curve (evaluation seed 1, 16 rollouts, the selection seed).",
                    f"results/{task}_curves.png",
                )
            )
        blended = next((r["dirs"][0] for r in rows if r["row"] == "SkillBlender-RL" and r["dirs"]), None) or next(
            (r["dirs"][0] for r in rows if r["table"] == 0 and r["dirs"] and r["dirs"][0] != "scripted"), None
        )
        if blended is not None:
            plot_blend_weights(task, blended, out / "results" / f"{task}_blend_weights.png", seed=seeds[0])
            figures[task].append(
                (
                    f"{task}: the weight of each skill on each joint over one episode of "
                    f"{blended.name} (report seed {seeds[0]}), under the distance to the goal.",
                    f"results/{task}_blend_weights.png",
                )
            )
        for r in rows:
            r["policies"] = [d if d == "scripted" else str(d.relative_to(repo)) for d in r.pop("dirs")]
        results["tasks"][task] = rows
    results["tasks"] = {t: results["tasks"][t] for t in PAPER if t in results["tasks"]}
    results["figures"] = figures
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "results.md").write_text(markdown(results, seeds, a.rollouts, figures))
    print(f"wrote {out / 'results.md'}, {out / 'results.json'} and the figures in {out / 'results'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

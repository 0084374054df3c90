"""A run's curves: the learning curve (sb-eval's accuracy every few iterations, eval.csv and
eval_curve.png) and the training curve drawn from progress.csv."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from .run_folder import read_progress, write_atomic

EVAL_CURVE = "eval.csv"
EVAL_COLUMNS = ["iteration", "env_steps", "wall_s", "accuracy", "accuracy_std", "falls", "rollouts", "seed"]


class LearningCurve:
    """sb-eval's accuracy of the current actor every `interval` iterations, on one fixed evaluation
    seed (the config's `eval` section), into <run>/eval.csv and eval_curve.png: accuracy against
    env steps, read rather than reconstructed. The seed is one checkpoints are selected on; report
    on others."""

    def __init__(self, out: Path, env, spec: dict, threads: int | None):
        self.out, self.env, self.threads = out, env, threads or 1
        self.interval, self.rollouts, self.seed = int(spec["interval"]), int(spec["rollouts"]), int(spec["seed"])
        if not (out / EVAL_CURVE).is_file():
            write_atomic(out / EVAL_CURVE, ",".join(EVAL_COLUMNS) + "\n")

    def measure(self, runner, it: int, env_steps: int, wall: float) -> dict:
        import tempfile

        from .evaluation import evaluate
        from .export import export_actor

        with tempfile.TemporaryDirectory(prefix="sb-curve-") as tmp:
            export_actor(
                runner.alg.get_policy(), Path(tmp) / "policy", env=self.env, iterations=it + 1, env_steps=env_steps
            )
            m = evaluate(
                self.env.name, Path(tmp) / "policy", rollouts=self.rollouts, seed=self.seed, threads=self.threads
            )
        row = {
            "iteration": it,
            "env_steps": env_steps,
            "wall_s": f"{wall:.1f}",
            "accuracy": m["accuracy"],
            "accuracy_std": m["accuracy_std"] if m["accuracy"] is not None else None,
            "falls": m["falls"],
            "rollouts": m["rollouts"],
            "seed": self.seed,
        }
        with open(self.out / EVAL_CURVE, "a", newline="") as f:
            csv.DictWriter(f, EVAL_COLUMNS).writerow(row)
        plot_eval_curve(self.out / EVAL_CURVE, self.out / "eval_curve.png", f"{self.env.name}: sb-eval accuracy")
        return row


def curve_line(row: dict) -> str:
    """One learning-curve measurement in words (its accuracy is None when every rollout fell
    before the metric's first sample)."""
    acc = "none (every rollout fell first)" if row["accuracy"] is None else f"{row['accuracy']:.4f}"
    return (
        f"iteration {row['iteration']}: sb-eval accuracy {acc} on seed {row['seed']}, "
        f"{row['falls']} of {row['rollouts']} fell"
    )


def read_eval_curve(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f) if r.get("iteration", "").isdigit()]


def restore_eval_curve(resume: Path, out: Path, last_it: int) -> None:
    """eval.csv as of the restored checkpoint, as `run_folder.restore_progress` does for progress.csv."""
    if not (resume / EVAL_CURVE).is_file():
        return
    rows = [r for r in read_eval_curve(resume / EVAL_CURVE) if int(r["iteration"]) <= last_it]
    buf = io.StringIO()
    w = csv.DictWriter(buf, EVAL_COLUMNS, extrasaction="ignore")
    w.writeheader()
    w.writerows(rows)
    write_atomic(out / EVAL_CURVE, buf.getvalue())


def plot_eval_curve(csv_path: Path, png: Path, title: str, until: int | None = None) -> None:
    """Accuracy (log scale) and falls against env steps, from an eval.csv."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in read_eval_curve(csv_path) if until is None or int(r["iteration"]) <= until]
    if not rows:
        return
    steps = np.array([float(r["env_steps"]) for r in rows]) / 1e6
    acc = np.array([float(r["accuracy"] or "nan") for r in rows])  # empty: every rollout fell first
    falls = np.array([100 * float(r["falls"]) / max(1, float(r["rollouts"])) for r in rows])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(steps, acc, "o-", color="tab:blue", markersize=3)
    ax.set_yscale("log")
    ax.set_xlabel("env steps (millions)")
    ax.set_ylabel(f"accuracy (seed {rows[0]['seed']}, {rows[0]['rollouts']} rollouts)", color="tab:blue")
    ax.grid(True, which="both", alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(steps, falls, color="tab:red", alpha=0.5)
    ax2.set_ylabel("falls per 100 rollouts", color="tab:red")
    ax2.set_ylim(bottom=0)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def plot_curve(run: Path, png: Path, title: str, stages: list[dict] | None = None, until: int | None = None) -> None:
    """Mean return and episode length against env steps; `stages` (the sidecar's
    training.stages, for a policy trained in several runs) draws each run's start; `until`: the
    last iteration drawn (that of an exported checkpoint)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in read_progress(run) if until is None or int(r["iteration"]) <= until]
    steps = np.array([float(r["env_steps"]) for r in rows]) / 1e6
    rew = np.array([float(r["mean_reward"]) for r in rows])
    length = np.array([float(r["mean_episode_length"]) for r in rows])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(steps, rew, color="tab:blue")
    ax.set_xlabel("env steps (millions)")
    ax.set_ylabel("mean episode return", color="tab:blue")
    ax2 = ax.twinx()
    ax2.plot(steps, length, color="tab:orange", alpha=0.6)
    ax2.set_ylabel("mean episode length (steps)", color="tab:orange")
    ax.set_title(title)
    start = 0
    for i, st in enumerate(stages or []):
        if i > 0:  # each later run restarts its logging and usually widens the training distribution
            ax.axvline(start / 1e6, color="gray", linestyle="--", linewidth=0.8)
            ax.text(
                start / 1e6,
                ax.get_ylim()[1],
                f"stage {i + 1} ",
                va="top",
                ha="right",
                rotation=90,
                fontsize=8,
                color="gray",
            )
        start += st["env_steps"]
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)

"""A run folder: what sb-train writes into it (config.json, progress.csv, checkpoint.pt, …),
how (atomically, set aside and put back under --force), and how it is read back."""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
from pathlib import Path

from .errors import CliError

CHECKPOINT = "checkpoint.pt"
PROGRESS = "progress.csv"
CONFIG = "config.json"
PROGRESS_COLUMNS = ["iteration", "env_steps", "wall_s", "mean_reward", "mean_episode_length", "steps_per_s"]
# What sb-train writes into a run folder (what --force replaces).
RUN_FILES = (
    CONFIG,
    PROGRESS,
    CHECKPOINT,
    "checkpoints",
    "policy",
    "tensorboard",
    "skills",
    "eval.csv",
    "eval_curve.png",
)


def write_atomic(path: Path, text: str) -> None:
    """Readers see the old file or the new one, never half of one (a kill can come at any time)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def copy_policy(src: Path, dst: Path) -> None:
    """Copies an exported policy's files (policy.json, policy.safetensors, and a declared task's
    task.json) into `dst`."""
    dst.mkdir(parents=True, exist_ok=True)
    for f in ("policy.json", "policy.safetensors"):
        shutil.copy(src / f, dst / f)
    if (src / "task.json").is_file():
        shutil.copy(src / "task.json", dst / "task.json")


def read_config(run: Path) -> dict:
    try:
        meta = json.loads((run / CONFIG).read_text())
        if not isinstance(meta, dict) or not {"skill", "seed", "train"} <= set(meta):
            raise ValueError("not an sb-train config")
        if not (isinstance(meta["skill"], str) and isinstance(meta["seed"], int) and isinstance(meta["train"], dict)):
            raise ValueError("its skill, seed or train is not a name, an integer and a settings object")
        return meta
    except (OSError, ValueError) as e:
        raise CliError(f"{run / CONFIG} is missing or unreadable ({e}); it is the run's record") from None


def is_run(d: Path) -> bool:
    try:
        read_config(d)
        return True
    except CliError:
        return (d / CHECKPOINT).is_file()


def check_new_out(out: Path, force: bool) -> None:
    """A new run goes into a missing or empty folder; anything else only with --force."""
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out} is a file, not a folder")
    if not out.is_dir() or not any(out.iterdir()) or force:
        return
    if (out / CHECKPOINT).exists():
        raise CliError(
            f"{out} already holds a run; pass --resume {out} to continue it, --force to start it "
            "over, or pick a new --out"
        )
    if is_run(out):
        raise CliError(
            f"{out} holds a run stopped before its first checkpoint (nothing to resume); pass --force "
            "to start it over, or pick a new --out"
        )
    raise CliError(
        f"{out} is not empty and is not an sb-train run; pick a new --out (or pass --force to write "
        f"{', '.join(RUN_FILES)} into it)"
    )


ASIDE = ".sb-train-replaced"


def set_aside(out: Path) -> Path | None:
    """--force: what an earlier run left in `out` is moved into `out/.sb-train-replaced`, so that
    nothing old mixes in and everything can be put back if the new run is refused."""
    if not out.is_dir():
        return None
    aside = out / ASIDE
    if aside.exists():  # left by a process killed while replacing: that older run is the one to keep
        put_back(aside, out)
    aside.mkdir()
    for name in RUN_FILES:
        if (out / name).exists() or (out / name).is_symlink():
            os.replace(out / name, aside / name)
    return aside


def put_back(aside: Path | None, out: Path) -> None:
    """Undoes `set_aside`: the earlier run's files back in place of anything the refused one wrote."""
    if aside is None or not aside.is_dir():
        return
    for p in aside.iterdir():
        dst = out / p.name
        if dst.is_dir() and not dst.is_symlink():
            shutil.rmtree(dst)
        elif dst.exists() or dst.is_symlink():
            dst.unlink()
        os.replace(p, dst)
    aside.rmdir()


def save(runner, out: Path, env_steps: int, wall: float, keep: bool = False) -> None:
    tmp = out / (CHECKPOINT + ".tmp")
    runner.save(str(tmp), infos={"env_steps": env_steps, "wall_s": wall})
    if keep:  # a numbered copy per save, for choosing a checkpoint afterwards (as legged_gym's model_N.pt)
        (out / "checkpoints").mkdir(exist_ok=True)
        shutil.copy(tmp, out / "checkpoints" / f"model_{runner.current_learning_iteration + 1}.pt")
    os.replace(tmp, out / CHECKPOINT)


def check_finite_actor(runner, checkpoint: Path) -> None:
    """A diverged checkpoint (a NaN or infinite weight in the actor or critic) is refused."""
    import torch

    for part in ("actor", "critic"):
        model = getattr(runner.alg, part, None)
        for name, t in model.state_dict().items() if model is not None else ():
            if torch.is_floating_point(t) and not torch.isfinite(t).all():
                raise CliError(
                    f"{checkpoint}: the {part}'s {name} is not finite (the run diverged); nothing was "
                    "loaded or written. Resume or export an earlier checkpoint (--keep-checkpoints)"
                )


def restore_progress(resume: Path, out: Path, last_it: int) -> None:
    """progress.csv as of the restored checkpoint: rows after it (trained, then lost with the
    process) are dropped, so the curve never shows an iteration twice or steps going back."""
    rows = []
    if (resume / PROGRESS).is_file():
        with open(resume / PROGRESS, newline="") as f:
            for row in csv.reader(f):
                if len(row) == len(PROGRESS_COLUMNS) and row[0].isdigit() and int(row[0]) <= last_it:
                    rows.append(row)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(PROGRESS_COLUMNS)
    w.writerows(rows)
    write_atomic(out / PROGRESS, buf.getvalue())


def read_progress(run: Path) -> list[dict]:
    try:
        with open(run / PROGRESS, newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
            columns = reader.fieldnames or []
    except OSError as e:
        raise CliError(f"cannot read {run / PROGRESS}: {e}") from None
    if not {"env_steps", "mean_reward", "mean_episode_length"} <= set(columns):
        raise CliError(f"{run / PROGRESS} is not an sb-train progress file (columns: {', '.join(columns) or 'none'})")
    return rows

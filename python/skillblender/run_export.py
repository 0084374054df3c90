"""`sb-train export`: a run's checkpoint (its last, a kept one, or the mean of a few) exported as a
policy, copied with its training and learning curves into a policy folder."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

from .build import build
from .curves import EVAL_COLUMNS, EVAL_CURVE, plot_curve, plot_eval_curve, read_eval_curve
from .errors import CliError
from .run_folder import CHECKPOINT, CONFIG, check_finite_actor, copy_policy, read_config, read_progress, write_atomic


def checkpoints_to_average(checkpoint: Path, count: int) -> list[Path]:
    """`checkpoint` (a kept `model_<iteration>.pt`) and the `count − 1` kept checkpoints before it
    in its folder, oldest first."""

    def iteration(p: Path) -> int | None:
        stem = p.stem.removeprefix("model_")
        return int(stem) if p.stem.startswith("model_") and stem.isdigit() else None

    last = iteration(checkpoint)
    if last is None:
        raise CliError(f"--average needs a kept checkpoint named model_<iteration>.pt, not {checkpoint.name}")
    kept = sorted(
        (it, p) for p in checkpoint.parent.glob("model_*.pt") if (it := iteration(p)) is not None and it <= last
    )
    if len(kept) < count:
        raise CliError(
            f"--average {count}: {checkpoint.parent} holds only {len(kept)} kept checkpoints up to iteration {last}"
        )
    return [p for _, p in kept[-count:]]


def average_actors(loaded: list[dict]) -> dict:
    """The last checkpoint with its actor's floating-point tensors (weights, observation
    normaliser) replaced by their mean over all of them. PPO's late checkpoints swing between
    neighbouring compromises (one tracks vx better, the next vy); the mean of a few is a smoother
    policy than any one of them (measured on walking's command grid)."""
    import torch

    actors = [c["actor_state_dict"] for c in loaded]
    if any(a.keys() != actors[-1].keys() for a in actors):
        raise CliError("cannot average checkpoints of different models")
    mean = {
        k: (torch.stack([a[k] for a in actors]).mean(0) if torch.is_floating_point(v) else v)
        for k, v in actors[-1].items()
    }
    return {**loaded[-1], "actor_state_dict": mean}


def export_checkpoint(run: Path, checkpoint: Path | None = None, dest: Path | None = None, average: int = 1) -> int:
    """Exports a checkpoint of `run` (default: its last, `checkpoint.pt`) as a policy into `dest`
    (default: `run/policy`, e.g. after an interrupted run); `average` > 1 exports the mean actor of
    that kept checkpoint and the ones before it ([`average_actors`]). Returns the checkpoint's
    iteration."""
    import torch

    from .export import export_actor

    checkpoint = checkpoint or run / CHECKPOINT
    if not checkpoint.is_file() or not (run / "config.json").is_file():
        raise CliError(
            f"{run} has no {checkpoint.name} and config.json"
            if checkpoint.parent == run
            else f"cannot export: {checkpoint} or {run / 'config.json'} does not exist"
        )
    if average < 1:
        raise CliError(f"--average must be at least 1, not {average}")
    paths = checkpoints_to_average(checkpoint, average) if average > 1 else [checkpoint]
    meta = read_config(run)
    cfg = meta["train"]
    cfg["num_envs"] = 2
    cfg.pop("legs_on_walking", None)  # a training-time driver of the legs; the actor is all an export needs
    env, _, runner = build(meta["skill"], cfg, meta["seed"], 1, run_dir=run if cfg.get("in_task") else None, root=run)
    try:
        each = [torch.load(p, weights_only=False, map_location="cpu") for p in paths]
        loaded = average_actors(each) if len(each) > 1 else each[0]
        runner.alg.load(loaded, None, True)
        check_finite_actor(runner, checkpoint)
    except CliError:
        raise
    except Exception as e:  # noqa: BLE001 - torch raises many kinds; the message says which
        raise CliError(
            f"cannot load {checkpoint} into the {meta['skill']} run's model: {str(e).splitlines()[0]}"
        ) from None
    infos = loaded["infos"]
    extra = {"seed": meta["seed"], "wall_s": round(float(infos["wall_s"]), 1)}
    if len(each) > 1:
        extra["averaged_iterations"] = [int(c["iter"]) for c in each]
    export_actor(
        runner.alg.get_policy(),
        dest or run / "policy",
        env=env,
        iterations=int(loaded["iter"]) + 1,
        env_steps=int(infos["env_steps"]),
        extra=extra,
    )
    return int(loaded["iter"])


def check_export_target(run: Path, to: Path) -> None:
    """`--to` is a new or empty folder, or a policy folder (whose policy files it replaces; other
    files such as a model card stay): never a foreign folder, checked before anything is written."""
    if to.exists() and not to.is_dir():
        raise CliError(f"--to {to} is a file, not a folder")
    if to.is_dir() and any(to.iterdir()) and not (to / "policy.json").is_file():
        raise CliError(
            f"--to {to} is not empty and holds no policy (policy.json); pick a new or empty folder, or a "
            "policy folder to replace"
        )
    if not (run / CONFIG).is_file():
        raise CliError(f"{run} is not an sb-train run (no {CONFIG})")
    try:  # a new folder is made now, so an unwritable place fails before any export work
        to.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"--to {to}: cannot create the folder ({e.strerror or e})") from None


def export_command(args) -> None:
    """`sb-train export RUN --to DIR`: the run's policy (or one of its checkpoints) into DIR, with its
    training and learning curves; DIR is checked before anything in it changes."""
    import shutil

    run, to = Path(args.run), Path(args.to)
    until = None
    check_export_target(run, to)
    if args.checkpoint:
        # A numbered checkpoint (checkpoints/model_<it>.pt) straight into --to; run/policy is left alone.
        if args.from_checkpoint:
            raise CliError("--checkpoint FILE exports that checkpoint; --from-checkpoint the run's last one: pick one")
        read_progress(run)
        to.mkdir(parents=True, exist_ok=True)
        until = export_checkpoint(run, Path(args.checkpoint), to, args.average)
    else:
        if args.average != 1:
            raise CliError(
                "--average averages kept checkpoints: pass --checkpoint RUN/checkpoints/model_<iteration>.pt"
            )
        if args.from_checkpoint:
            export_checkpoint(run)
        if not (run / "policy" / "policy.json").is_file():
            raise CliError(f"{run} has no exported policy (train it first, or pass --from-checkpoint)")
        read_progress(run)  # checked before anything is copied
        from .export import PolicyError, load_policy

        try:
            load_policy(run / "policy")
        except PolicyError as e:
            raise CliError(f"{run / 'policy'}: {e}") from None
        copy_policy(run / "policy", to)
        if (run / "policy" / "skills").is_dir():  # a blender carries its frozen skills
            staged = to / ".skills.new"  # the new copies complete before the old ones go
            shutil.rmtree(staged, ignore_errors=True)
            shutil.copytree(run / "policy" / "skills", staged)
            shutil.rmtree(to / "skills", ignore_errors=True)
            os.replace(staged, to / "skills")
    meta = json.loads((to / "policy.json").read_text())
    plot_curve(run, to / "training_curve.png", f"{meta['env']}: PPO on CPU", meta["training"].get("stages"), until)
    if (run / EVAL_CURVE).is_file():  # the learning curve: sb-eval accuracy against env steps
        rows = [r for r in read_eval_curve(run / EVAL_CURVE) if until is None or int(r["iteration"]) <= until]
        buf = io.StringIO()
        w = csv.DictWriter(buf, EVAL_COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
        write_atomic(to / EVAL_CURVE, buf.getvalue())
        plot_eval_curve(to / EVAL_CURVE, to / "eval_curve.png", f"{meta['env']}: sb-eval accuracy")
    if args.onnx:
        from .onnx_export import export_onnx

        try:
            export_onnx(to)
        except ImportError as e:
            raise CliError(f"--onnx needs the {e.name} package: pip install -e .[onnx]") from None
    print(f"exported {run} to {to}" + (" (+ policy.onnx)" if args.onnx else ""))

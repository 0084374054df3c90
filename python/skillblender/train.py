"""sb-train: PPO training on CPU (rsl-rl-lib) of the primitive skills and of the blender policies
of the high-level tasks, with checkpoints and resume.

    sb-train skill h1_reaching --out runs/reaching [--iterations N] [--num-envs M] [--seed S]
    sb-train task far_reach --out runs/far_reach [--skills-dir assets/policies]   # blender
    sb-train skill h1_reaching --out runs/reaching --resume runs/reaching   # continue a run
    sb-train export runs/reaching --to assets/policies/h1_reaching          # policy + curve

A resumed run continues as it was: its config.json is the source of truth, a flag that
contradicts it is refused (or, with --change, applied and recorded), and without --iterations it
trains up to the iterations its first session planned. Ctrl-C or SIGTERM finishes the current
iteration, saves, exports and exits 130 or 143. docs/reliability.md lists every promise.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys

from . import settings
from .configs import TASKS
from .errors import CliError, OneLineParser, UsageExit
from .run_export import export_command
from .tasks import declare_beside
from .training import TrainingError, train


def _run_args(s, what: str) -> None:
    s.add_argument(
        "--out",
        required=True,
        help="run directory (checkpoint, progress.csv, tensorboard, policy/); "
        "a new run needs a missing or empty folder",
    )
    s.add_argument(
        "--iterations",
        type=int,
        help=f"PPO iterations (default: the {what}'s config); with --resume, iterations to train more "
        "(default: up to the total the run was started for)",
    )
    s.add_argument("--num-envs", type=int, help=f"parallel envs (default: the {what}'s config, or the resumed run's)")
    s.add_argument("--seed", type=int, help=f"random seed (default: the {what}'s config, or the resumed run's)")
    s.add_argument(
        "--resume",
        help="run directory to continue from (usually the same as --out); its config.json "
        "is kept, and a flag that contradicts it is refused unless --change",
    )
    s.add_argument(
        "--change",
        action="store_true",
        help="with --resume: apply flags that differ from the run's config.json, recorded in it",
    )
    s.add_argument(
        "--force",
        action="store_true",
        help="start a new run in a non-empty --out: what sb-train writes there (config.json, "
        "progress.csv, checkpoint.pt, checkpoints/, policy/, tensorboard/, skills/) is replaced",
    )
    s.add_argument("--threads", type=int, help="simulator threads (default: all cores)")
    s.add_argument(
        "--torch-threads",
        type=int,
        default=max(1, (os.cpu_count() or 2) // 2),
        help="torch intra-op threads (default: half the cores)",
    )
    s.add_argument("--max-hours", type=float, help="stop cleanly (save + export) after this wall time")
    s.add_argument(
        "--env",
        action="append",
        metavar="KEY=VALUE",
        help="env setting override, e.g. --env vx_max=1.5 or --env reward_scale.tracking_lin_vel=3.6 "
        "(repeatable; kept in config.json)",
    )
    s.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="training config override by dotted key, e.g. --set algorithm.desired_kl=0.005 or "
        "--set actor.distribution_cfg.init_std=0.5 (repeatable; kept in config.json)",
    )
    s.add_argument(
        "--critic-warmup",
        type=int,
        default=0,
        metavar="N",
        help="train only the critic for the first N iterations (actor and its normaliser frozen), for --init-from",
    )
    s.add_argument(
        "--keep-checkpoints",
        action="store_true",
        help="also keep every saved checkpoint as checkpoints/model_<iteration>.pt",
    )
    s.add_argument(
        "--logger",
        choices=["tensorboard", *settings.LOG_WRITERS],
        help="where rsl-rl logs the training curves (default tensorboard, in <out>/tensorboard: "
        "`tensorboard --logdir <out>`); wandb and neptune need their package and login",
    )
    s.add_argument("--log-project", metavar="NAME", help="wandb / neptune project (default: skillblender)")
    s.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="collect the rollouts on N Ray actors, each with its share of --num-envs, seed the run's + 1000·k "
        "and --threads simulator threads; PPO stays in this process (`pip install -e .[ray]`; docs/scaling.md)",
    )
    s.add_argument(
        "--ray-address",
        metavar="ADDR",
        help="with --workers: join this Ray cluster (e.g. 10.0.0.1:6379, or `auto` for the one "
        "`ray start --head` made on this machine)",
    )


def _skill_args(s) -> None:
    """The flags only skills take: the symmetry loss, and training inside a blend."""
    s.add_argument(
        "--symmetry",
        action="store_true",
        help="h1_walking, h1_reaching: rsl-rl's symmetry extension with a left-right mirror loss (the policy "
        "must answer a mirrored observation with the mirrored action; skillblender/symmetry.py). "
        "Kept in config.json; a resumed run keeps it without the flag",
    )
    s.add_argument(
        "--legs-on-walking",
        metavar="DIR",
        help="other skills than walking: in a share of the episodes this walking policy drives the legs, "
        "as a blender would (skillblender/compose.py). Copied into the run and kept in config.json",
    )
    s.add_argument(
        "--legs-share",
        type=float,
        metavar="P",
        help="with --legs-on-walking: the share of such episodes (default 0.5)",
    )
    s.add_argument(
        "--in-task",
        metavar="TASK",
        help="train the skill inside TASK's scripted blend (skillblender/in_task.py): the script gives the "
        "weights and subgoals, the other skills are those in --task-skills, the reward is the task's",
    )
    s.add_argument(
        "--task-skills",
        metavar="DIR",
        help="with --in-task: the folder of the skills the script blends (one subfolder per skill)",
    )
    s.add_argument(
        "--task-driver",
        metavar="POLICY",
        help="with --in-task: an exported blender of the task gives the weights and subgoals instead of its "
        "script, so the skill is trained for the blender that will use it. Copied into the run and kept "
        "in config.json; on a --resume with --change it switches the run's driver",
    )


def main(argv=None) -> None:
    """Exit status: 0 finished (or stopped by --max-hours), 1 a run that had to stop (a lost Ray
    worker) after saving, 2 a usage error, 128 + signal when interrupted (130 Ctrl-C, 143 SIGTERM)
    after saving."""
    try:
        signum = _main(argv)
    except CliError as e:
        print(f"sb-train: error: {e}", file=sys.stderr)
        raise UsageExit(str(e)) from None
    except TrainingError as e:
        print(f"sb-train: error: {e}", file=sys.stderr)
        raise SystemExit(1) from None
    except KeyboardInterrupt:  # a second Ctrl-C, or one before the handler was installed
        print("sb-train: stopped at once; the run keeps its last checkpoint", file=sys.stderr)
        raise SystemExit(128 + signal.SIGINT) from None
    if signum:
        raise SystemExit(128 + signum)


def _main(argv) -> int:
    from .configs import SKILLS, VARIANTS

    p = OneLineParser(prog="sb-train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("skill", help="train a primitive skill with PPO")
    s.add_argument("skill", help=f"skill env: {', '.join(SKILLS)}")
    _run_args(s, "skill")
    _skill_args(s)
    s.add_argument("--init-from", help="start the actor from an exported policy directory (warm start)")
    t = sub.add_parser("task", help="train a task's blender policy over frozen skills with PPO")
    t.add_argument("skill", metavar="task", help=f"task env: {', '.join(TASKS)}")
    _run_args(t, "task")
    t.add_argument("--skills-dir", help="folder holding the frozen skill policies (default: assets/policies)")
    t.add_argument(
        "--variant",
        metavar="NAME",
        help=f"a row of the paper's tables instead of the recipe: {', '.join(VARIANTS)} (configs.VARIANTS "
        "says what each changes); kept in config.json",
    )
    t.add_argument("--init-from", help="start the blender from an exported blender over the same skills (warm start)")
    e = sub.add_parser("export", help="copy a run's policy into a folder with its training curve")
    e.add_argument("run")
    e.add_argument("--to", required=True)
    e.add_argument(
        "--from-checkpoint",
        action="store_true",
        help="export the run's last checkpoint (for a run that was stopped before it finished)",
    )
    e.add_argument(
        "--checkpoint",
        metavar="FILE",
        help="export this checkpoint of the run instead, e.g. RUN/checkpoints/model_8449.pt (kept by "
        "--keep-checkpoints), with the training curve up to its iteration; RUN/policy is not touched",
    )
    e.add_argument(
        "--average",
        type=int,
        default=1,
        metavar="N",
        help="with --checkpoint model_<it>.pt: export the mean actor of it and the N-1 kept checkpoints "
        "before it (smooths PPO's swing between neighbouring checkpoints)",
    )
    e.add_argument(
        "--onnx",
        action="store_true",
        help="also write policy.onnx: obs → actions in one graph (a blender with its frozen skills; "
        "needs `pip install -e .[onnx]`; run it with onnxruntime)",
    )
    args = p.parse_args(argv)
    folder = args.run if args.command == "export" else args.resume
    try:  # a declared task's run carries its declaration (task.json)
        if folder:
            declare_beside(folder)
    except ValueError as e:
        raise CliError(str(e)) from None
    if args.command == "skill" and args.skill not in SKILLS:
        p.error(f"unknown skill {args.skill!r} (known: {', '.join(SKILLS)})")
    if args.command == "task" and args.skill not in TASKS:
        p.error(f"unknown task {args.skill!r} (known: {', '.join(TASKS)})")
    if args.command == "export":
        export_command(args)
        return 0
    args.init_from = getattr(args, "init_from", None)
    return train(args, sys.argv[1:] if argv is None else argv)[1]


if __name__ == "__main__":
    main()

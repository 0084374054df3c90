"""sb-recipe: the shipped skills, one command each.

    sb-recipe h1_walking --out runs/h1_walking     # every stage, then the export as shipped
    sb-recipe h1_reaching --out runs/h1_reaching --stages   # list the stages and stop

A recipe is the schedule of settings the shipped policy was trained under (its MODEL_CARD.md,
"How it was made"): stages of one PPO run, each a resume of the same run folder with that stage's
`sb-train` flags, up to the iteration where the shipped run changed them; then the export the
shipped policy was made with. Running the command again continues where the run stopped (a stage
already done is skipped), so Ctrl-C loses at most the iteration in progress.

What a recipe cannot replay is said in each skill's model card: the shipped runs began from warm
starts and went through code changes that today's env has from the start.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .errors import CliError, OneLineParser, UsageExit
from .run_folder import is_run, read_progress


@dataclass(frozen=True)
class Stage:
    name: str
    # The run's iteration at the stage's end (iterations count from the run's start).
    until: int
    # sb-train flags in effect from this stage on (--env / --set / --symmetry), the earlier
    # stages' included: a resume applies what differs (--change) and records it.
    flags: tuple[str, ...] = ()
    why: str = ""


@dataclass(frozen=True)
class Recipe:
    skill: str
    stages: tuple[Stage, ...]
    # `sb-train export` of the last stage: --checkpoint model_<until>.pt with --average K.
    average: int = 1
    # The shipped run's seed.
    seed: int = 0
    # Flags every stage gets (settings the shipped run had from its start).
    base: tuple[str, ...] = field(default=("--set", "save_interval=50"))


def _env(*pairs: str) -> tuple[str, ...]:
    return tuple(x for p in pairs for x in ("--env", p))


# The walking run (assets/policies/h1_walking/MODEL_CARD.md). Terms that today's walking env has
# on by default but the run added later are off until their stage.
_WALK_START = _env(
    "reward_scale.tracking_lin_vel=3.6",
    "reward_scale.tracking_ang_vel=3.3",
    "reward_scale.tracking_lin_vel_cycle=0",
    "reward_scale.tracking_vy_sharp=0",
)


def _walk(*changes: str, symmetry: bool = True) -> tuple[str, ...]:
    """The walking flags with `changes` (KEY=VALUE) applied over the start's."""
    settings = dict(p.split("=", 1) for p in _WALK_START[1::2])
    settings.update(dict(c.split("=", 1) for c in changes))
    return _env(*(f"{k}={v}" for k, v in settings.items())) + (("--symmetry",) if symmetry else ())


_TURN = ("reward_scale.tracking_ang_vel=4.4",)
_EDGES = (*_TURN, "edge_prob=0.5")
_POSE = (*_EDGES, "reward_scale.joint_pos=0.8")
_CYCLE = (*_POSE, "reward_scale.tracking_lin_vel_cycle=1.5")

# The reaching run (assets/policies/h1_reaching/MODEL_CARD.md): the widened targets first with the
# official 1-s targets, standing starts and no fine term.
_REACH_WIDE = (
    "--set",
    "actor.distribution_cfg.init_std=0.5",
    *_env("reward_scale.wrist_pos_fine=0", "init_walking_prob=0", "goal_period_s=1", "goal_period_max_s=1"),
)
_REACH_FINE = (
    "--set",
    "actor.distribution_cfg.init_std=0.5",
    *_env("reward_scale.wrist_pos_fine=2", "init_walking_prob=0", "goal_period_s=1", "goal_period_max_s=1"),
)
_REACH_HANDOVER = (
    "--set",
    "actor.distribution_cfg.init_std=0.5",
    *_env("reward_scale.wrist_pos_fine=2", "init_walking_prob=0.5", "goal_period_s=1", "goal_period_max_s=4"),
)

RECIPES: dict[str, Recipe] = {
    "h1_walking": Recipe(
        "h1_walking",
        (
            Stage("omni", 1_850, _walk(symmetry=False), "the official command space, standing commands"),
            Stage("turn", 3_222, _walk(*_TURN, symmetry=False), "a stronger yaw-rate term"),
            Stage("mirror", 14_735, _walk(*_TURN), "the mirror loss (--symmetry)"),
            Stage("edges", 17_680, _walk(*_EDGES), "commands at the command box's ends"),
            Stage("pose", 22_400, _walk(*_POSE), "a weaker joint_pos term"),
            Stage("cycle", 26_100, _walk(*_CYCLE), "the gait-cycle tracking term"),
            Stage("sharp", 28_000, _walk(*_CYCLE, "reward_scale.tracking_vy_sharp=3.0"), "tracking_vy_sharp"),
        ),
        average=4,
        seed=21,
    ),
    "h1_reaching": Recipe(
        "h1_reaching",
        (
            Stage("wide", 2_649, _REACH_WIDE, "targets over the tasks' working space, any heading"),
            Stage("fine", 5_253, _REACH_FINE, "+ wrist_pos_fine"),
            Stage("handover", 12_899, _REACH_HANDOVER, "half the episodes start as walking hands over"),
        ),
        seed=31,
    ),
}


def _done_iterations(out: Path) -> int:
    """Iterations the run in `out` has trained (0 for a new run)."""
    if not is_run(out):
        return 0
    rows = read_progress(out)
    return int(rows[-1]["iteration"]) + 1 if rows else 0


def stage_commands(recipe: Recipe, out: Path, done: int, extra: list[str]) -> list[list[str]]:
    """The sb-train argument lists still to run for a run that has trained `done` iterations."""
    commands = []
    for stage in recipe.stages:
        if done >= stage.until:
            continue
        head = ["skill", recipe.skill, "--out", str(out)]
        if stage is recipe.stages[-1] and recipe.average > 1:  # the checkpoints the export averages
            head.append("--keep-checkpoints")
        if done == 0:
            head += ["--iterations", str(stage.until), "--seed", str(recipe.seed)]
        else:
            head += ["--resume", str(out), "--change", "--iterations", str(stage.until - done)]
        commands.append(head + list(recipe.base) + list(stage.flags) + extra)
        done = stage.until
    return commands


def export_command(recipe: Recipe, out: Path, to: Path) -> list[str]:
    """The export as shipped: the last checkpoint, or the mean actor of the last `average` kept ones."""
    if recipe.average == 1:
        return ["export", str(out), "--to", str(to), "--from-checkpoint"]
    checkpoint = out / "checkpoints" / f"model_{recipe.stages[-1].until}.pt"
    return ["export", str(out), "--to", str(to), "--checkpoint", str(checkpoint), "--average", str(recipe.average)]


def main(argv=None) -> None:
    p = OneLineParser(prog="sb-recipe", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("skill", help=f"a shipped skill: {', '.join(RECIPES)}")
    p.add_argument("--out", required=True, help="the run folder (a new one, or this recipe's run to continue)")
    p.add_argument("--to", help="where the policy is exported at the end (default: OUT/shipped)")
    p.add_argument("--stages", action="store_true", help="print the stages and the commands still to run, and stop")
    p.add_argument("--threads", type=int, default=1, help="simulator threads (default 1, as the shipped runs)")
    p.add_argument("--torch-threads", type=int, default=1, help="torch threads (default 1, as the shipped runs)")
    a = p.parse_args(argv)
    if a.skill not in RECIPES:
        p.error(f"no recipe for {a.skill!r} (known: {', '.join(RECIPES)})")
    recipe, out = RECIPES[a.skill], Path(a.out)
    try:
        done = _done_iterations(out)
    except CliError as e:
        print(f"sb-recipe: error: {e}", file=sys.stderr)
        raise UsageExit(str(e)) from None
    extra = ["--threads", str(a.threads), "--torch-threads", str(a.torch_threads)]
    commands = stage_commands(recipe, out, done, extra)
    export = export_command(recipe, out, Path(a.to) if a.to else out / "shipped")
    if a.stages:
        for s in recipe.stages:
            print(f"{s.name:>9}: to iteration {s.until:>6,}  {s.why}")
        print(f"the run in {out} has trained {done:,} iterations; still to run:")
        for c in [*commands, export]:
            print("  sb-train " + " ".join(c))
        return
    run(commands, export)
    print(f"sb-recipe: {a.skill} as shipped in {export[3]} ({recipe.stages[-1].until:,} iterations)")


def run(commands: list[list[str]], export: list[str]) -> None:
    """Each stage's sb-train, then the export; sb-train exits non-zero (interrupted, a lost worker)
    with the run saved, and the recipe stops there."""
    from .train import main as sb_train

    for c in commands:
        print("sb-recipe: sb-train " + " ".join(c), file=sys.stderr)
        sb_train(c)
    sb_train(export)


if __name__ == "__main__":
    main()

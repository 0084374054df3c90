"""What every process of a run builds alike from its config: the env, its rsl-rl view and
rsl-rl's runner over it (build.py assembles a run from them, ray_rollouts.py's workers their share)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

from .configs import is_task
from .env import make
from .errors import CliError


def make_env(name: str, cfg: dict, seed: int, threads: int | None, num_envs: int):
    try:
        return make(name, num_envs, seed=seed, threads=threads, **cfg.get("env_overrides", {}))
    except OverflowError:
        raise CliError(f"--num-envs {num_envs}, --threads {threads} or --seed {seed}: out of range") from None
    except (ValueError, TypeError, MemoryError) as e:  # bad --env, --num-envs, --threads, --seed
        raise CliError(str(e)) from None


def blends_in_env(name: str, cfg: dict) -> bool:
    """A `BlenderOutputModel` blender: PPO's actions are the blender's outputs, blended in the env."""
    return is_task(name) and cfg["actor"]["class_name"].endswith(":BlenderOutputModel")


def rsl_env(name: str, env, cfg: dict, run_dir: Path | None = None):
    """The rsl-rl view of `env`: PPO's actions are joint targets, or for `BlenderOutputModel` the
    blender's outputs (exploration noise on them; the env blends the frozen skills)."""
    from .rsl import BlendingEnv, RslRlEnv

    if blends_in_env(name, cfg):
        a = cfg["actor"]
        a["num_joints"] = env.num_actions
        return BlendingEnv(
            env,
            a["skills"],
            a["task_goal_dim"],
            a.get("per_joint", True),
            hold=a.get("hold", 1),
            shared_logits=a.get("shared_logits", False),
            posture=a.get("posture"),
        )
    if "legs_on_walking" in cfg:
        from .compose import LegsOnWalkingEnv

        legs = cfg["legs_on_walking"]
        policy = Path(legs["policy"]) if run_dir is None else run_dir / legs["policy"]
        try:
            return LegsOnWalkingEnv(env, policy, legs["share"], seed=cfg.get("seed", 0))
        except (OSError, ValueError, KeyError) as e:
            raise CliError(f"--legs-on-walking {legs['policy']}: {e}") from None
    return RslRlEnv(env)


def new_runner(rsl_env, cfg: dict):
    """rsl-rl's runner over `rsl_env`: its algorithm, storage and logger (ppo_loop drives them;
    checkpoints go through run_folder.save)."""
    from rsl_rl.runners import OnPolicyRunner

    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the model summaries
        return OnPolicyRunner(rsl_env, cfg, log_dir=None, device="cpu")

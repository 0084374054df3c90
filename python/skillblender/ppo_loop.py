"""sb-train's PPO loop: rsl-rl's `OnPolicyRunner.learn()` step for step, over the runner's own
algorithm, storage and logger, as a generator of completed iterations. The caller decides after each
one whether to go on (the planned total, a signal, --max-hours) and where checkpoints go; `learn()`
would run to its end and save into its logger's folder. Same updates as `learn()` on the same seed:
tests/test_training.py."""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass

import torch
from rsl_rl.utils import check_nan


@dataclass(frozen=True)
class Iteration:
    """A completed PPO iteration: its number and where its time went."""

    it: int
    collect_s: float
    learn_s: float


def env_rollout(runner, obs):
    """`num_steps_per_env` steps of the runner's env, each filed into the algorithm's storage (as
    `learn()` does); returns the last observations."""
    alg, env, cfg = runner.alg, runner.env, runner.cfg
    for _ in range(cfg["num_steps_per_env"]):
        actions = alg.act(obs)
        obs, rewards, dones, extras = env.step(actions.to(env.device))
        if cfg.get("check_for_nan", True):
            check_nan(obs, rewards, dones)
        alg.process_env_step(obs, rewards, dones, extras)
        intrinsic = alg.intrinsic_rewards if cfg["algorithm"].get("rnd_cfg") else None
        runner.logger.process_env_step(rewards, dones, extras, intrinsic)
    return obs


def ppo_iterations(runner, count: int) -> Iterator[Iteration]:
    """`count` PPO iterations from `runner.current_learning_iteration` on, yielding each once it is
    complete (`current_learning_iteration` then holds it). An env with a `rollout(runner, obs)` of
    its own collects with it (ray_rollouts.RayEnv: the workers step their worlds)."""
    env, alg = runner.env, runner.alg
    # Random initial episode lengths spread resets and gait phases (learn's init_at_random_ep_len).
    env.episode_length_buf = torch.randint_like(env.episode_length_buf, high=int(env.max_episode_length))
    obs = env.get_observations()
    alg.train_mode()
    runner.logger.init_logging_writer()
    rollout = getattr(env, "rollout", env_rollout)
    start = runner.current_learning_iteration
    for it in range(start, start + count):
        t0 = time.time()
        with torch.inference_mode():
            obs = rollout(runner, obs)
            t1 = time.time()
            alg.compute_returns(obs)
        losses = alg.update()
        t2 = time.time()
        runner.current_learning_iteration = it
        runner.logger.log(
            it=it,
            start_it=start,
            total_it=start + count,
            collect_time=t1 - t0,
            learn_time=t2 - t1,
            loss_dict=losses,
            learning_rate=alg.learning_rate,
            action_std=alg.get_policy().output_std,
            rnd_weight=alg.rnd.weight if runner.cfg["algorithm"].get("rnd_cfg") else None,
        )
        yield Iteration(it, t1 - t0, t2 - t1)

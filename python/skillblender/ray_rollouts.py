"""Distributed rollouts on Ray for `sb-train … --workers N` (docs/scaling.md).

N Ray actors (`RolloutWorker`) each own a `skillblender.make(...)` batch with its own seed, and a
copy of the policy. Once per PPO iteration the learner puts its actor's weights into the object
store, every worker runs the whole rollout (num_steps_per_env steps of its own worlds) with them
and sends back its transitions, and the learner, rsl-rl's PPO, files them in its rollout storage
exactly as rsl-rl's own loop does (critic values, time-out bootstrapping, episode statistics),
then computes returns and updates. Everything else (checkpoints, resume, logs, export, the
progress bar) is sb-train's usual machinery.

Why one worker reproduces a single-process run bit for bit: rsl-rl's actor is fixed during a
rollout (its observation normaliser is updated in `update()`, after the rollout), worker 0's
envs are made with the run's seed, and worker 0 draws its exploration noise from the learner's
torch random stream (the learner hands it over and takes it back), so it samples exactly the
actions the learner would have. Worker k > 0 uses seed + 1000·k for its envs and its noise.
"""

from __future__ import annotations

import copy
import os
import time
from pathlib import Path

import numpy as np
import torch
from rsl_rl.env import VecEnv as RslVecEnv
from tensordict import TensorDict

from . import training_env

SEED_STRIDE = 1000  # worker k's seed: the run's + SEED_STRIDE·k


class WorkerLost(RuntimeError):
    """A worker died (its process or its node): the iteration cannot be completed."""


def ray_module():
    try:
        import ray
    except ImportError:
        raise ImportError("--workers needs Ray: pip install 'skillblender[ray]'") from None
    return ray


def split_envs(num_envs: int, workers: int) -> list[int]:
    """Envs per worker, as even as possible (the first ones take the remainder)."""
    if workers < 1:
        raise ValueError(f"--workers must be ≥ 1 (got {workers})")
    if num_envs < workers:
        raise ValueError(f"{num_envs} envs cannot be split over {workers} workers (each needs at least one)")
    base, extra = divmod(num_envs, workers)
    return [base + (i < extra) for i in range(workers)]


def _to_numpy(td: TensorDict) -> dict:
    return {k: v.numpy() for k, v in td.items()}


def _to_td(d: dict, batch: list[int]) -> TensorDict:
    return TensorDict({k: torch.from_numpy(v) for k, v in d.items()}, batch_size=batch)


class RolloutWorker:
    """One worker: a batch of `num_envs` envs (seed `seed`, `threads` simulator threads) and a
    policy copy. Made a Ray actor by `start_workers`."""

    def __init__(self, name: str, cfg: dict, num_envs: int, seed: int, threads: int, skill_files: dict):
        torch.set_num_threads(1)
        torch.manual_seed(seed)
        cfg = copy.deepcopy(cfg)
        cfg["num_envs"] = num_envs
        if skill_files:
            # A blender's frozen skills travel with the worker, so a node needs no copy of the run.
            import tempfile

            root = Path(tempfile.mkdtemp(prefix="sb-skills-"))
            paths = []
            for skill, files in skill_files.items():
                (root / skill).mkdir()
                for fname, data in files.items():
                    (root / skill / fname).write_bytes(data)
                paths.append(str(root / skill))
            cfg["actor"]["skills"] = paths
        self.env = training_env.make_env(name, cfg, seed, threads, num_envs)
        self.rsl_env = training_env.rsl_env(name, self.env, cfg)
        self.actor = training_env.new_runner(self.rsl_env, cfg).alg.actor
        self.actor.train()  # as the learner's alg.train_mode()
        self.check_nan = cfg.get("check_for_nan", True)
        self.obs = self.rsl_env.get_observations()

    def describe(self) -> dict:
        e = self.rsl_env
        return {
            "num_actions": e.num_actions,
            "max_episode_length": int(e.max_episode_length),
            "cfg": e.cfg,
            "pid": os.getpid(),
        }

    def observations(self) -> dict:
        return _to_numpy(self.obs)

    def episode_lengths(self) -> np.ndarray:
        return self.rsl_env.episode_length_buf.numpy()

    def set_episode_lengths(self, lengths: np.ndarray) -> None:
        self.rsl_env.episode_length_buf = torch.from_numpy(lengths)

    def collect(self, actor_state: dict, steps: int, rng_state) -> dict:
        """One rollout of `steps` steps with the given actor weights; `rng_state`: the torch
        random state to sample from (None: this worker's own stream)."""
        from rsl_rl.utils import check_nan

        t0 = time.perf_counter()
        self.actor.load_state_dict(actor_state)
        if rng_state is not None:
            torch.set_rng_state(rng_state)
        obs, acts, logps, params, rews, dones, touts, logs = [], [], [], [], [], [], [], []
        with torch.inference_mode():
            o = self.obs
            for _ in range(steps):
                a = self.actor(o, stochastic_output=True)
                obs.append(o)
                acts.append(a)
                logps.append(self.actor.get_output_log_prob(a))
                params.append(tuple(p.clone() for p in self.actor.output_distribution_params))
                o, r, d, extras = self.rsl_env.step(a)
                if self.check_nan:
                    check_nan(o, r, d)
                rews.append(r)
                dones.append(d)
                touts.append(extras["time_outs"])
                logs.append(extras["log"])
        self.obs = o
        return {
            "obs": {k: torch.stack([o[k] for o in obs]).numpy() for k in obs[0].keys()},
            "next_obs": _to_numpy(o),
            "actions": torch.stack(acts).numpy(),
            "log_prob": torch.stack(logps).numpy(),
            "params": [torch.stack(p).numpy() for p in zip(*params)],
            "rewards": torch.stack(rews).numpy(),
            "dones": torch.stack(dones).numpy(),
            "time_outs": torch.stack(touts).numpy(),
            "logs": logs,
            "rng_state": torch.get_rng_state() if rng_state is not None else None,
            "seconds": time.perf_counter() - t0,
        }


def _read_skill_files(cfg: dict) -> dict:
    """{skill: {file: bytes}} of a blender's frozen skills (none for a skill run)."""
    out = {}
    for p in cfg.get("actor", {}).get("skills", []):
        p = Path(p)
        out[p.name] = {f: (p / f).read_bytes() for f in ("policy.json", "policy.safetensors")}
    return out


class RayEnv(RslVecEnv):
    """The learner's view of all workers' envs, as one rsl-rl VecEnv of their concatenated worlds
    (worker 0's first). It has no `step()`: `rollout()` collects whole rollouts on the workers."""

    def __init__(self, name: str, cfg: dict, seed: int, workers: int, threads: int, address: str | None):
        ray = ray_module()
        self.ray = ray
        self.sizes = split_envs(cfg["num_envs"], workers)
        self.started_ray = False
        if not ray.is_initialized():
            if address:
                ray.init(address=address, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
            else:
                # A local instance sized for the workers; its workers import this very package.
                package_root = str(Path(__file__).resolve().parents[1])
                ray.init(
                    num_cpus=max(os.cpu_count() or 1, workers * threads),
                    include_dashboard=False,
                    log_to_driver=False,
                    logging_level="ERROR",
                    runtime_env={
                        "env_vars": {
                            "PYTHONPATH": os.pathsep.join([package_root, os.environ.get("PYTHONPATH", "")]).rstrip(
                                os.pathsep
                            )
                        }
                    },
                )
            self.started_ray = True
        actor_class = ray.remote(RolloutWorker)
        files = _read_skill_files(cfg)
        self.workers = [
            actor_class.options(num_cpus=threads, max_restarts=0).remote(
                name, cfg, n, seed + SEED_STRIDE * k, threads, files
            )
            for k, n in enumerate(self.sizes)
        ]
        try:
            specs = self._get([w.describe.remote() for w in self.workers])
        except BaseException:
            self.close()  # the workers that did start, and a local Ray instance started here
            raise
        self.pids = [s["pid"] for s in specs]
        self.num_envs = sum(self.sizes)
        self.num_actions = specs[0]["num_actions"]
        self.max_episode_length = specs[0]["max_episode_length"]
        self.device = "cpu"
        self.cfg = {**specs[0]["cfg"], "num_envs": self.num_envs, "workers": workers}
        self.bytes_out = self.bytes_in = 0  # per collect: weights sent once, transitions received

    def _get(self, futures):
        """ray.get, with a dead worker reported as `WorkerLost` and a worker's own error (e.g. a
        NaN observation) raised as itself."""
        ray = self.ray
        out = []
        for k, f in enumerate(futures):
            try:
                out.append(ray.get(f))
            except ray.exceptions.RayActorError as e:
                raise WorkerLost(f"Ray worker {k} died ({type(e).__name__}: {str(e).splitlines()[0]})") from None
            except ray.exceptions.RayTaskError as e:
                raise e.cause from None
        return out

    def get_observations(self) -> TensorDict:
        parts = self._get([w.observations.remote() for w in self.workers])
        return _to_td({k: np.concatenate([p[k] for p in parts]) for k in parts[0]}, [self.num_envs])

    @property
    def episode_length_buf(self) -> torch.Tensor:
        return torch.from_numpy(np.concatenate(self._get([w.episode_lengths.remote() for w in self.workers])))

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        parts = np.split(value.cpu().numpy(), np.cumsum(self.sizes)[:-1])
        self._get([w.set_episode_lengths.remote(p) for w, p in zip(self.workers, parts)])

    def step(self, actions):
        raise RuntimeError("RayEnv collects whole rollouts (rollout()); it has no step()")

    def rollout(self, runner, obs: TensorDict) -> TensorDict:
        """ppo_loop's rollout on the workers: one `collect` with the actor's weights, its
        transitions filed into the algorithm's storage step by step as `env_rollout` would
        (`act` + `process_env_step`); returns the last observations."""
        alg, steps = runner.alg, runner.cfg["num_steps_per_env"]
        b = self.collect({k: v.detach().clone() for k, v in alg.actor.state_dict().items()}, steps)
        seen = _to_td(b["obs"], [steps, self.num_envs])
        for t in range(steps):
            tr = alg.transition
            tr.hidden_states = (alg.actor.get_hidden_state(), alg.critic.get_hidden_state())
            tr.actions = torch.from_numpy(b["actions"][t])
            tr.values = alg.critic(seen[t]).detach()
            tr.actions_log_prob = torch.from_numpy(b["log_prob"][t])
            tr.distribution_params = tuple(torch.from_numpy(p[t]) for p in b["params"])
            tr.observations = seen[t]
            rewards, dones = torch.from_numpy(b["rewards"][t]), torch.from_numpy(b["dones"][t])
            extras = {"time_outs": torch.from_numpy(b["time_outs"][t]), "log": b["logs"][t]}
            nxt = seen[t + 1] if t + 1 < steps else _to_td(b["next_obs"], [self.num_envs])
            alg.process_env_step(nxt, rewards, dones, extras)
            runner.logger.process_env_step(rewards, dones, extras, None)
        return _to_td(b["next_obs"], [self.num_envs])

    def collect(self, actor_state: dict, steps: int) -> dict:
        """Every worker's rollout with these weights, concatenated over worlds; worker 0 continues
        the learner's torch random stream."""
        ray = self.ray
        weights = ray.put(actor_state)
        self.bytes_out = sum(t.numel() * t.element_size() for t in actor_state.values())
        rng = torch.get_rng_state()
        parts = self._get(
            [w.collect.remote(weights, steps, rng if k == 0 else None) for k, w in enumerate(self.workers)]
        )
        torch.set_rng_state(parts[0]["rng_state"])

        def cat(key, axis=1):
            return np.concatenate([p[key] for p in parts], axis=axis)

        batch = {
            "obs": {k: np.concatenate([p["obs"][k] for p in parts], axis=1) for k in parts[0]["obs"]},
            "next_obs": {k: np.concatenate([p["next_obs"][k] for p in parts]) for k in parts[0]["next_obs"]},
            "actions": cat("actions"),
            "log_prob": cat("log_prob"),
            "rewards": cat("rewards"),
            "dones": cat("dones"),
            "time_outs": cat("time_outs"),
            "params": [np.concatenate([p["params"][i] for p in parts], axis=1) for i in range(len(parts[0]["params"]))],
            # Per-step reward-term means, weighted by each worker's share of the worlds.
            "logs": [
                {
                    k: sum(float(p["logs"][t][k]) * n for p, n in zip(parts, self.sizes)) / self.num_envs
                    for k in parts[0]["logs"][t]
                }
                for t in range(steps)
            ],
            "worker_seconds": [p["seconds"] for p in parts],
        }
        self.bytes_in = sum(
            sum(v.nbytes for v in p["obs"].values())
            + sum(v.nbytes for v in p["next_obs"].values())
            + sum(p[k].nbytes for k in ("actions", "log_prob", "rewards", "dones", "time_outs"))
            + sum(x.nbytes for x in p["params"])
            for p in parts
        )
        return batch

    def close(self) -> None:
        for w in self.workers:
            self.ray.kill(w)
        if self.started_ray:
            self.ray.shutdown()

"""Scale-out path (docs/scaling.md): rollout workers that each own a batched env, feeding one
learner over sockets. This single-machine demo uses only the standard library
(`multiprocessing.connection`, TCP on loopback); the same roles map one-to-one onto Ray actors
(`@ray.remote class RolloutWorker`) or processes on other machines (a reachable address instead of
127.0.0.1).

Per round the learner broadcasts its actor weights, every worker steps its own envs with them (plus
Gaussian exploration noise) and sends back the transitions, and the learner updates its actor from
all of them. The update here is a plain advantage-weighted policy-gradient step, enough to show the
data path end to end; a real learner puts the batches into rsl-rl's PPO storage instead.

    python -m skillblender.distributed [--workers 2] [--envs-per-worker 32] [--steps 24] [--rounds 5]
"""
from __future__ import annotations

import argparse
import multiprocessing as mp
import secrets
import time
from multiprocessing.connection import Client, Listener

import numpy as np

STD = 0.3  # exploration noise of the workers' Gaussian policy


def _mlp_forward(weights: list[tuple[np.ndarray, np.ndarray]], x: np.ndarray) -> np.ndarray:
    for i, (w, b) in enumerate(weights):
        x = x @ w.T + b
        if i < len(weights) - 1:
            x = np.where(x > 0, x, np.expm1(np.minimum(x, 0)))
    return x


def rollout_worker(address, authkey: bytes, env_name: str, num_envs: int, seed: int, threads: int = 1) -> None:
    """One worker: owns `num_envs` envs, answers every `collect` request with its transitions."""
    from . import make

    env = make(env_name, num_envs, seed=seed, threads=threads)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset()
    with Client(address, authkey=authkey) as conn:
        conn.send({"hello": seed, "num_obs": env.num_obs, "num_actions": env.num_actions})
        while True:
            msg = conn.recv()
            if msg == "stop":
                return
            weights, steps = msg["weights"], msg["steps"]
            t0 = time.perf_counter()
            buf = {k: [] for k in ("obs", "actions", "rewards", "dones")}
            for _ in range(steps):
                mean = _mlp_forward(weights, obs)
                a = (mean + STD * rng.standard_normal(mean.shape)).astype(np.float32)
                buf["obs"].append(obs.copy())  # the env overwrites its buffers in place
                buf["actions"].append(a)
                obs, _, r, d, _ = env.step(a)
                buf["rewards"].append(r.copy())
                buf["dones"].append(d.copy())
            out = {k: np.stack(v) for k, v in buf.items()}
            out["seconds"] = time.perf_counter() - t0
            conn.send(out)


class Learner:
    """Accepts `num_workers` rollout workers on `address` and gathers their transitions."""

    def __init__(self, num_workers: int, address=("127.0.0.1", 0), authkey: bytes | None = None):
        self.authkey = authkey or secrets.token_bytes(16)
        self.listener = Listener(address, authkey=self.authkey)
        self.address = self.listener.address
        self.num_workers = num_workers
        self.conns: list = []
        self.info: list[dict] = []

    def accept(self) -> None:
        while len(self.conns) < self.num_workers:
            c = self.listener.accept()
            self.info.append(c.recv())
            self.conns.append(c)

    def collect(self, weights, steps: int) -> list[dict]:
        for c in self.conns:  # all workers step in parallel
            c.send({"weights": weights, "steps": steps})
        return [c.recv() for c in self.conns]

    def close(self) -> None:
        for c in self.conns:
            c.send("stop")
            c.close()
        self.listener.close()


def _returns(rewards: np.ndarray, dones: np.ndarray, gamma: float = 0.99) -> np.ndarray:
    out, run = np.zeros_like(rewards), np.zeros(rewards.shape[1], np.float32)
    for t in range(len(rewards) - 1, -1, -1):
        run = rewards[t] + gamma * run * (1 - dones[t])
        out[t] = run
    return out


def demo(env_name="h1_reaching", workers=2, envs_per_worker=32, steps=24, rounds=5, seed=0, log=print) -> dict:
    """Runs the learner here and `workers` rollout processes on loopback; returns a summary."""
    import torch

    learner = Learner(workers)
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=rollout_worker, args=(learner.address, learner.authkey, env_name, envs_per_worker,
                                                      seed + 1000 * i), daemon=True) for i in range(workers)]
    for p in procs:
        p.start()
    try:
        learner.accept()
        n_obs, n_act = learner.info[0]["num_obs"], learner.info[0]["num_actions"]
        torch.manual_seed(seed)
        actor = torch.nn.Sequential(torch.nn.Linear(n_obs, 64), torch.nn.ELU(), torch.nn.Linear(64, n_act))
        opt = torch.optim.Adam(actor.parameters(), lr=3e-4)
        history = []
        for r in range(rounds):
            weights = [(m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy())
                       for m in actor if isinstance(m, torch.nn.Linear)]
            t0 = time.perf_counter()
            batches = learner.collect(weights, steps)
            wall = time.perf_counter() - t0
            obs = torch.from_numpy(np.concatenate([b["obs"] for b in batches], axis=1))
            act = torch.from_numpy(np.concatenate([b["actions"] for b in batches], axis=1))
            ret = torch.from_numpy(np.concatenate([_returns(b["rewards"], b["dones"]) for b in batches], axis=1))
            adv = (ret - ret.mean()) / (ret.std() + 1e-8)
            logp = torch.distributions.Normal(actor(obs), STD).log_prob(act).sum(-1)
            loss = -(adv * logp).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            transitions = obs.shape[0] * obs.shape[1]
            history.append({"round": r, "transitions": transitions, "steps_per_s": transitions / wall,
                            "mean_reward": float(np.mean([b["rewards"].mean() for b in batches]))})
            log(f"round {r}: {transitions} transitions from {workers} workers in {wall:.2f} s "
                f"({transitions / wall:,.0f} env steps/s), mean reward {history[-1]['mean_reward']:.4f}")
        return {"workers": [i["hello"] for i in learner.info], "history": history,
                "weights_changed": bool(not np.allclose(weights[0][0], actor[0].weight.detach().numpy()))}
    finally:
        learner.close()
        for p in procs:
            p.join(timeout=10)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="h1_reaching")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--envs-per-worker", type=int, default=32)
    p.add_argument("--steps", type=int, default=24)
    p.add_argument("--rounds", type=int, default=5)
    a = p.parse_args(argv)
    demo(a.env, a.workers, a.envs_per_worker, a.steps, a.rounds)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Rust MLP inference (crates/sb-blend) against torch on CPU, same exported weights, same run.

Times one forward pass (normaliser + MLP) of a shipped skill at batch 1, 64 and 1024 on 1 and 2
threads; torch gets `torch.set_num_threads` equal to the Rust pool and runs under
`torch.inference_mode()`. Each figure is the median of --repeats timed repeats (min, max beside).

    python bench/inference.py [--policy assets/policies/h1_walking] [--repeats 7] [--json out.json]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "python"))


def rust_times(policy, threads, repeats, batches):
    subprocess.run(
        ["cargo", "build", "-q", "--release", "-p", "sb-blend", "--example", "infer_bench"], cwd=REPO, check=True
    )
    exe = os.path.join(REPO, "target", "release", "examples", "infer_bench")
    out = subprocess.run(
        [exe, policy, str(threads), str(repeats), *map(str, batches)], check=True, capture_output=True, text=True
    ).stdout
    return {r["batch"]: r["us_per_call"] for r in map(json.loads, out.splitlines())}


def torch_times(policy, threads, repeats, batches):
    import numpy as np
    import torch
    from skillblender.export import load_policy

    p = load_policy(policy)
    torch.set_num_threads(threads)
    layers = []
    for i, (w, b) in enumerate(zip(p.weights, p.biases)):
        lin = torch.nn.Linear(w.shape[1], w.shape[0])
        lin.weight.data, lin.bias.data = torch.from_numpy(w), torch.from_numpy(b)
        layers.append(lin)
        if i < len(p.weights) - 1:
            layers.append(torch.nn.ELU())
    net = torch.nn.Sequential(*layers).eval()
    mean, scale = torch.from_numpy(p.mean), torch.from_numpy(p.std + p.eps)
    res = {}
    with torch.inference_mode():
        for batch in batches:
            x = torch.from_numpy(
                (np.arange(batch * p.obs_dim) * 37 % 101 / 50.0 - 1.0).astype(np.float32).reshape(batch, p.obs_dim)
            )
            t = time.perf_counter()
            net((x - mean) / scale)
            once = time.perf_counter() - t
            calls = int(min(max(0.2 / max(once, 1e-7), 3), 200_000))
            us = []
            for _ in range(repeats):
                t = time.perf_counter()
                for _ in range(calls):
                    net((x - mean) / scale)
                us.append((time.perf_counter() - t) / calls * 1e6)
            res[batch] = us
    return res


def run(policy, repeats=7, batches=(1, 64, 1024), threads=(1, 2)):
    rows = []
    for th in threads:
        r, t = rust_times(policy, th, repeats, batches), torch_times(policy, th, repeats, batches)
        for b in batches:
            rows.append(
                {
                    "batch": b,
                    "threads": th,
                    "rust_us": r[b],
                    "torch_us": t[b],
                    "speedup": statistics.median(t[b]) / statistics.median(r[b]),
                }
            )
    return rows


def markdown(rows):
    def fmt(v):
        return f"{statistics.median(v):.1f} ({min(v):.1f}–{max(v):.1f})"

    out = ["| batch | threads | Rust µs/call | torch µs/call | Rust speed-up |", "|---|---|---|---|---|"]
    for r in rows:
        out.append(
            f"| {r['batch']} | {r['threads']} | {fmt(r['rust_us'])} | {fmt(r['torch_us'])} | {r['speedup']:.2f}× |"
        )
    return "\n".join(out)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default=os.path.join(REPO, "assets", "policies", "h1_walking"))
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--json")
    a = p.parse_args()
    rows = run(a.policy, a.repeats)
    print(markdown(rows))
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()

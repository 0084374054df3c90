"""Writes the parity fixture of crates/sb-blend: a small random policy in the export format, inputs,
and the outputs torch computes for them (`python crates/sb-blend/tests/data/make_fixture.py`).
tests/test_blend_fixture.py re-checks the stored outputs against torch."""
import json
from pathlib import Path

import numpy as np
import torch
from safetensors.numpy import save_file

HERE = Path(__file__).parent
LAYERS = [12, 32, 16, 5]


def torch_forward(t, obs, eps):
    x = (torch.from_numpy(obs) - t["normalizer.mean"]) / (t["normalizer.std"] + eps)
    n = len(LAYERS) - 1
    for i in range(n):
        x = torch.nn.functional.linear(x, t[f"mlp.{2 * i}.weight"], t[f"mlp.{2 * i}.bias"])
        if i < n - 1:
            x = torch.nn.functional.elu(x)
    return x.numpy()


def main():
    rng = np.random.default_rng(42)
    tensors = {"normalizer.mean": rng.normal(size=LAYERS[0]).astype(np.float32),
               "normalizer.std": rng.uniform(0.2, 2.0, LAYERS[0]).astype(np.float32)}
    for i in range(len(LAYERS) - 1):
        tensors[f"mlp.{2 * i}.weight"] = (rng.normal(size=(LAYERS[i + 1], LAYERS[i])) / np.sqrt(LAYERS[i])).astype(np.float32)
        tensors[f"mlp.{2 * i}.bias"] = rng.normal(scale=0.1, size=LAYERS[i + 1]).astype(np.float32)
    out = HERE / "tiny_policy"
    out.mkdir(exist_ok=True)
    save_file(tensors, str(out / "policy.safetensors"))
    meta = {"format": "skillblender-policy/1", "env": "fixture", "obs_dim": LAYERS[0], "action_dim": LAYERS[-1],
            "obs_layout": {"all": [0, LAYERS[0]]}, "joint_names": [], "action_scale": 0.25, "policy_dt": 0.02,
            "layers": LAYERS, "activation": "elu", "normalizer_eps": 0.01,
            "training": {"iterations": 0, "env_steps": 0, "git_commit": None}}
    (out / "policy.json").write_text(json.dumps(meta, indent=2) + "\n")
    obs = rng.normal(scale=2.0, size=(40, LAYERS[0])).astype(np.float32)
    t = {k: torch.from_numpy(v) for k, v in tensors.items()}
    expected = torch_forward(t, obs, 0.01)
    (HERE / "tiny_io.json").write_text(json.dumps({"obs": obs.tolist(), "actions": expected.tolist()}) + "\n")


if __name__ == "__main__":
    main()

"""The one reference forward pass of an exported policy network that every test oracle uses
(torch, written independently of the numpy, Rust, ONNX and blender code it checks): observation
normaliser, then linear layers `mlp.0, mlp.2, …` with ELU between them (docs/policy-format.md)."""

import numpy as np
import torch


def torch_forward(tensors, obs, eps, dtype=torch.float32):
    """`tensors`: the policy.safetensors entries (torch tensors or numpy arrays); `obs`: (batch, obs_dim);
    `dtype`: the precision of the pass (float64: the exact result, to measure float32's rounding)."""
    t = {k: torch.as_tensor(v).to(dtype) for k, v in tensors.items()}
    n = sum(1 for k in t if k.startswith("mlp.") and k.endswith(".weight"))
    x = (torch.as_tensor(np.asarray(obs, np.float32)).to(dtype) - t["normalizer.mean"]) / (t["normalizer.std"] + eps)
    for i in range(n):
        x = torch.nn.functional.linear(x, t[f"mlp.{2 * i}.weight"], t[f"mlp.{2 * i}.bias"])
        if i < n - 1:
            x = torch.nn.functional.elu(x)
    return x.numpy()


def policy_forward(policy_dir, obs, dtype=torch.float32):
    """The reference output of the exported policy in `policy_dir`."""
    import json
    from pathlib import Path

    from safetensors.numpy import load_file

    meta = json.loads((Path(policy_dir) / "policy.json").read_text())
    return torch_forward(load_file(str(Path(policy_dir) / "policy.safetensors")), obs, meta["normalizer_eps"], dtype)

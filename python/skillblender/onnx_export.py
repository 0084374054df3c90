"""ONNX export of an exported policy directory: a skill, or a task's blender together with the
frozen skills it carries, as one graph from the observation to the joint actions.

    sb-train export runs/reaching --to out/reaching --onnx        # writes out/reaching/policy.onnx
    python -m skillblender.onnx_export assets/policies/far_reach  # an existing policy directory

Inputs and outputs (float32, batch dimension dynamic):
    obs [B, obs_dim]                   the env observation (policy.json `obs_layout`)
    actions [B, 19]                    action units: joint targets are q_default + action_scale · actions
    weights [B, K, 19], subgoals [B, Σ goal dims]   blenders only: the per-joint skill weights and the
                                       clamped subgoals fed to each skill
The graph is built from the exported files (not from a training checkpoint), so it computes
exactly what `load_policy` and sb-eval compute; `tests/test_onnx.py` pins the parity.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from .export import load_policy


def _mlp_module(policy):
    import torch
    import torch.nn as nn

    class Mlp(nn.Module):
        """The exported forward pass: normaliser, linear layers, ELU between them."""

        def __init__(self):
            super().__init__()
            self.register_buffer("mean", torch.from_numpy(policy.mean.copy()))
            self.register_buffer("scale", torch.from_numpy(1.0 / (policy.std + policy.eps)).float())
            self.layers = nn.ModuleList()
            for w, b in zip(policy.weights, policy.biases):
                layer = nn.Linear(w.shape[1], w.shape[0])
                layer.weight.data.copy_(torch.from_numpy(w))
                layer.bias.data.copy_(torch.from_numpy(b))
                self.layers.append(layer)

        def forward(self, obs):
            x = (obs - self.mean) * self.scale
            for i, layer in enumerate(self.layers):
                x = layer(x)
                if i < len(self.layers) - 1:
                    x = torch.nn.functional.elu(x)
            return x

    return Mlp()


def policy_module(policy_dir: Path):
    """A torch module computing the exported policy in `policy_dir` (its blend, for a blender)."""
    import torch.nn as nn

    from .blend import Skill, blend_torch

    net = load_policy(policy_dir)
    top = _mlp_module(net)
    blend = net.meta.get("blend")
    if blend is None:
        return top, ["actions"]
    skills = nn.ModuleList()
    specs = []
    for s in blend["skills"]:
        p = load_policy(Path(policy_dir) / s["dir"])
        skills.append(_mlp_module(p))
        specs.append((s["goal_dim"], s["low"], s["high"], p.obs_dim))
    per_joint = blend["weighting"] == "per_joint"

    class Blend(nn.Module):
        def __init__(self):
            super().__init__()
            self.net, self.skills = top, skills

        def forward(self, obs):
            out = self.net(obs)
            blend_skills = [Skill(m, g, lo, hi, d) for m, (g, lo, hi, d) in zip(self.skills, specs)]
            return blend_torch(out, obs, blend["task_goal_dim"], blend_skills, blend["num_joints"], per_joint)

    return Blend(), ["actions", "weights", "subgoals"]


def export_onnx(policy_dir, out_path=None) -> Path:
    """Writes `policy_dir`/policy.onnx (or `out_path`) and returns its path."""
    import torch

    policy_dir = Path(policy_dir)
    out = Path(out_path) if out_path else policy_dir / "policy.onnx"
    blend = load_policy(policy_dir).meta.get("blend", {})
    # A mirror keeps per-rollout state (each episode's decision), which one ONNX graph does not.
    if blend.get("mirror"):
        raise ValueError(
            f"{policy_dir} runs episodes in the mirror ({blend['mirror']}): ONNX export covers "
            "blenders without one (crates/sb-blend/src/mirror.rs)"
        )
    if blend.get("hold", 1) > 1:
        raise ValueError(
            f"{policy_dir} decides every {blend['hold']} control steps and holds its output in between "
            "(blend.hold): ONNX export covers blenders that decide every step (crates/sb-blend/src/hold.rs)"
        )
    if blend.get("memory") or blend.get("gate") or blend.get("posture"):
        raise ValueError(
            f"{policy_dir} remembers its episode, gates a subgoal or sets a posture (blend.memory, "
            "blend.gate, blend.posture): ONNX export covers blenders without them (crates/sb-blend/src/"
            "memory.rs, gate.rs, blend.rs)"
        )
    module, outputs = policy_module(policy_dir)
    module.eval()
    obs_dim = load_policy(policy_dir).obs_dim
    example = torch.zeros(2, obs_dim)
    batch = torch.export.Dim("batch", min=1)
    # The exporter logs its operator-registry chatter as warnings: not the user's concern.
    log = logging.getLogger("torch.onnx")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        with torch.no_grad():
            torch.onnx.export(
                module,
                (example,),
                str(out),
                input_names=["obs"],
                output_names=outputs,
                dynamic_shapes=({0: batch},),
                dynamo=True,
                verbose=False,
                report=False,
            )
    finally:
        log.setLevel(level)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m skillblender.onnx_export",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("policy_dir", help="an exported policy directory (policy.json + policy.safetensors)")
    p.add_argument("--out", help="ONNX file to write (default: <policy_dir>/policy.onnx)")
    a = p.parse_args(argv)
    try:
        path = export_onnx(a.policy_dir, a.out)
    except (ValueError, OSError, ImportError) as e:  # PolicyError is a ValueError; so are the refusals
        print(f"onnx_export: error: {e}", file=sys.stderr)
        return 2
    data = Path(str(path) + ".data")
    print(
        f"wrote {path}"
        + (f" and its weights {data.name} (keep them side by side: the graph reads them)" if data.is_file() else "")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

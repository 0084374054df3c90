"""Exported policy format: `policy.safetensors` (weights) + `policy.json` (sidecar).

Tensors (float32, little-endian):
    normalizer.mean, normalizer.std   [obs_dim]   a = mlp((obs − mean) / (std + eps))
    mlp.{2i}.weight [out, in], mlp.{2i}.bias [out]  for each linear layer i (ELU between them)
The sidecar carries everything needed to use the weights without this package: see
docs/policy-format.md. Rust loads the same files (crates/sb-blend).
"""

from __future__ import annotations

import datetime
import json
import subprocess
from pathlib import Path

import numpy as np

from .env import env_spec

FORMAT = "skillblender-policy/1"


def git_commit() -> str | None:
    try:
        return subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=Path(__file__).parent, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def export_actor(actor, out_dir, *, env, iterations: int, env_steps: int, extra: dict | None = None) -> Path:
    """Writes an rsl-rl `MLPModel` actor (with its observation normaliser) to `out_dir`."""
    import torch
    from safetensors.torch import save_file

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tensors: dict[str, torch.Tensor] = {}
    norm = actor.obs_normalizer
    if hasattr(norm, "_mean"):
        tensors["normalizer.mean"] = norm._mean.detach().reshape(-1).float().contiguous().clone()
        tensors["normalizer.std"] = norm._std.detach().reshape(-1).float().contiguous().clone()
        eps = float(norm.eps)
    else:  # no normalisation: identity
        tensors["normalizer.mean"] = torch.zeros(env.num_obs)
        tensors["normalizer.std"] = torch.ones(env.num_obs)
        eps = 0.0
    linears = [m for m in actor.mlp if isinstance(m, torch.nn.Linear)]
    layers = [(layer.weight.detach().float(), layer.bias.detach().float()) for layer in linears]
    basis = getattr(actor, "output_basis", None)
    if basis is not None:  # a fixed linear map after the network (shared_logits): folded into its last layer
        w, b = layers[-1]
        layers[-1] = (basis @ w, basis @ b)
    for i, (w, b) in enumerate(layers):
        tensors[f"mlp.{2 * i}.weight"] = w.contiguous().clone()
        tensors[f"mlp.{2 * i}.bias"] = b.contiguous().clone()
    save_file(tensors, str(out / "policy.safetensors"))
    sidecar = {
        "format": FORMAT,
        "env": env.name,
        "obs_dim": env.num_obs,
        "action_dim": int(layers[-1][0].shape[0]),
        "obs_layout": {k: [s.start, s.stop] for k, s in env.obs_layout.items()},
        "goal": env.goal_encoding,
        "joint_names": env.joint_names,
        "action_scale": env_spec(env.name)["action_scale"],
        "policy_dt": env.dt,
        "layers": [int(linears[0].in_features)] + [int(w.shape[0]) for w, _ in layers],
        "activation": "elu",
        "normalizer_eps": eps,
        "training": {
            "iterations": iterations,
            "env_steps": env_steps,
            "git_commit": git_commit(),
            "exported": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        },
    }
    if hasattr(actor, "blend_skills"):  # a blender: its output feeds the frozen skills it carries
        skills = []
        for f, b in zip(actor.frozen, actor.blend_skills):
            dst = out / "skills" / f.name
            dst.mkdir(parents=True, exist_ok=True)
            for name, data in f.files.items():  # the skill exactly as the blender trained with it
                (dst / name).write_bytes(data)
            skills.append(
                {"name": f.name, "dir": f"skills/{f.name}", "goal_dim": b.goal_dim, "low": b.low, "high": b.high}
            )
        sidecar["blend"] = {
            "skills": skills,
            "weighting": "per_joint" if actor.per_joint else "scalar",
            "task_goal_dim": actor.task_goal_dim,
            "num_joints": actor.num_joints,
        }
        if getattr(env, "mirror_rule", None):  # it ran in a mirrored env (skillblender/mirror.py)
            sidecar["blend"]["mirror"] = env.mirror_rule
        if getattr(env, "memory_dim", 0):  # it remembers its episode (skillblender/memory.py)
            sidecar["blend"]["memory"] = {"horizon_s": env.horizon_s}
        if getattr(actor, "gate", None):  # one subgoal from gated candidates (skillblender.blend.apply_gate)
            sidecar["blend"]["gate"] = dict(actor.gate)
        if posture := getattr(actor, "posture", None):  # an ExBody-style upper body (crates/sb-blend/src/blend.rs)
            sidecar["blend"]["posture"] = {**posture, "action_scale": sidecar["action_scale"]}
        if getattr(actor, "hold", 1) > 1:  # it decides every `hold` control steps (crates/sb-blend/src/hold.rs)
            sidecar["blend"]["hold"] = int(actor.hold)
    if extra:
        sidecar.update(extra)
    (out / "policy.json").write_text(json.dumps(sidecar, indent=2) + "\n")
    from . import _native

    if declaration := _native.task_declaration(env.name):  # a declared task: the policy carries it
        (out / "task.json").write_text(declaration)
    return out


class PolicyError(ValueError):
    """A policy directory that is missing, corrupted or inconsistent."""


class Policy:
    """A frozen exported policy, evaluated with numpy (no torch needed)."""

    def __init__(self, meta: dict, tensors: dict[str, np.ndarray]):
        self.meta = meta
        self.mean = tensors["normalizer.mean"]
        self.std = tensors["normalizer.std"]
        self.eps = float(meta.get("normalizer_eps", 0.01))
        n = len(meta["layers"]) - 1
        self.weights = [tensors[f"mlp.{2 * i}.weight"] for i in range(n)]
        self.biases = [tensors[f"mlp.{2 * i}.bias"] for i in range(n)]

    @property
    def obs_dim(self) -> int:
        return int(self.meta["obs_dim"])

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = (np.asarray(obs, dtype=np.float32) - self.mean) / (self.std + self.eps)
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = x @ w.T + b
            if i < len(self.weights) - 1:
                x = np.where(x > 0, x, np.expm1(np.minimum(x, 0)))
        return x.astype(np.float32)


_SAFETENSORS_DTYPES = {"F32": "<f4", "F64": "<f8", "F16": "<f2", "I64": "<i8", "I32": "<i4"}


def read_safetensors(path) -> dict[str, np.ndarray]:
    """The tensors of a .safetensors file with numpy alone (an 8-byte little-endian header length,
    a JSON header of name → dtype, shape, byte offsets, then the raw data), so loading a policy
    needs no extra package. ValueError for anything malformed."""
    raw = Path(path).read_bytes()
    if len(raw) < 8:
        raise ValueError("shorter than the 8-byte header length")
    n = int.from_bytes(raw[:8], "little")
    if n > len(raw) - 8:
        raise ValueError(f"header length {n} runs past the end of the file")
    header = json.loads(raw[8 : 8 + n])
    data = memoryview(raw)[8 + n :]
    out = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        dtype = _SAFETENSORS_DTYPES.get(info.get("dtype"))
        if dtype is None:
            raise ValueError(f"tensor {name}: unsupported dtype {info.get('dtype')!r}")
        begin, end = info["data_offsets"]
        shape = tuple(int(d) for d in info["shape"])
        if not 0 <= begin <= end <= len(data) or end - begin != int(np.prod(shape)) * np.dtype(dtype).itemsize:
            raise ValueError(f"tensor {name}: byte range {begin}..{end} does not fit shape {shape} or the file")
        out[name] = np.frombuffer(data[begin:end], dtype=dtype).reshape(shape).astype(dtype[1:], copy=True)
    return out


def load_policy(path) -> Policy:
    """Loads `policy.json` + `policy.safetensors` from a directory (numpy only); clear errors for
    bad files."""
    d = Path(path)
    meta_path, weights_path = d / "policy.json", d / "policy.safetensors"
    for p in (meta_path, weights_path):
        if not p.is_file():
            raise PolicyError(f"missing policy file {p}")
    from . import _native

    try:  # one schema: the Rust loader's rules (sb-eval, the binding) decide what a policy is
        _native.check_policy(str(d))
    except ValueError as e:
        raise PolicyError(str(e)) from None
    try:
        meta = json.loads(meta_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise PolicyError(f"corrupted sidecar {meta_path}: {e}") from e
    if meta.get("format") != FORMAT:
        raise PolicyError(f"{meta_path} is not a {FORMAT} sidecar (format={meta.get('format')!r})")
    try:
        tensors = read_safetensors(weights_path)
    except (ValueError, KeyError, TypeError, UnicodeDecodeError) as e:
        raise PolicyError(f"corrupted weights {weights_path}: {e}") from e
    layers = meta.get("layers", [])
    expected = {"normalizer.mean": (layers[0],), "normalizer.std": (layers[0],)} if layers else {}
    for i in range(len(layers) - 1):
        expected[f"mlp.{2 * i}.weight"] = (layers[i + 1], layers[i])
        expected[f"mlp.{2 * i}.bias"] = (layers[i + 1],)
    for name, shape in expected.items():
        if name not in tensors:
            raise PolicyError(f"{weights_path} lacks tensor {name}")
        if tuple(tensors[name].shape) != shape:
            raise PolicyError(f"{weights_path}: {name} has shape {tuple(tensors[name].shape)}, sidecar says {shape}")
        # A NaN or inf weight makes every action that depends on it meaningless: refuse the file.
        bad = np.flatnonzero(~np.isfinite(tensors[name]))
        if bad.size:
            i = int(bad[0])
            raise PolicyError(
                f"corrupted weights {weights_path}: tensor {name} holds a non-finite value "
                f"({tensors[name].reshape(-1)[i]} at index {i})"
            )
    if not layers or layers[0] != meta["obs_dim"] or layers[-1] != meta["action_dim"]:
        raise PolicyError(f"{meta_path}: layers {layers} do not match obs_dim/action_dim")
    bad = np.flatnonzero(~(tensors["normalizer.std"] + float(meta.get("normalizer_eps", 0.01)) > 0))
    if bad.size:
        raise PolicyError(
            f"corrupted weights {weights_path}: tensor normalizer.std + normalizer_eps must be positive "
            f"(index {int(bad[0])}: {tensors['normalizer.std'][bad[0]]})"
        )
    return Policy(meta, tensors)

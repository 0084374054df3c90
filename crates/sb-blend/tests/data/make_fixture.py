"""Writes the parity fixtures of crates/sb-blend (`python crates/sb-blend/tests/data/make_fixture.py`):
a small random policy in the export format with inputs and the outputs torch computes for them
(tests/test_blend_fixture.py re-checks them against torch), and two tiny skills with blender
outputs and what python/skillblender/blend.py composes from them, and a copy of the small policy
with NaN biases (`nan_policy`, refused by both loaders)."""
import json
import sys
from pathlib import Path

import numpy as np
from safetensors.numpy import save_file

HERE = Path(__file__).parent
LAYERS = [12, 32, 16, 5]
sys.path.insert(0, str(HERE.parents[3] / "python"))
sys.path.insert(0, str(HERE.parents[3] / "tests"))
from mlp_reference import torch_forward  # noqa: E402  (the tests' one reference forward pass)
from skillblender.export import FORMAT  # noqa: E402


def random_policy(rng, layers, out: Path):
    tensors = {"normalizer.mean": rng.normal(size=layers[0]).astype(np.float32),
               "normalizer.std": rng.uniform(0.2, 2.0, layers[0]).astype(np.float32)}
    for i in range(len(layers) - 1):
        tensors[f"mlp.{2 * i}.weight"] = (rng.normal(size=(layers[i + 1], layers[i])) / np.sqrt(layers[i])).astype(np.float32)
        tensors[f"mlp.{2 * i}.bias"] = rng.normal(scale=0.1, size=layers[i + 1]).astype(np.float32)
    out.mkdir(exist_ok=True)
    save_file(tensors, str(out / "policy.safetensors"))
    meta = {"format": FORMAT, "env": "fixture", "obs_dim": layers[0], "action_dim": layers[-1],
            "obs_layout": {"all": [0, layers[0]]}, "joint_names": [], "action_scale": 0.25, "policy_dt": 0.02,
            "layers": layers, "activation": "elu", "normalizer_eps": 0.01,
            "training": {"iterations": 0, "env_steps": 0, "git_commit": None}}
    (out / "policy.json").write_text(json.dumps(meta, indent=2) + "\n")
    return tensors


def blend_fixture(rng):
    from skillblender.blend import Skill, blend
    from skillblender.export import load_policy

    proprio, joints, task_goal = 6, 5, 4
    skills = []
    for name, goal, clamp in (("skill_a", 2, (-2.0, 2.0)), ("skill_b", 3, (-1.0, 1.0))):
        random_policy(rng, [goal + proprio, 16, joints], HERE / f"blend_{name}")
        skills.append(Skill(load_policy(HERE / f"blend_{name}"), goal, *clamp))
    batch = 9
    task_obs = rng.normal(size=(batch, task_goal + proprio)).astype(np.float32)
    record = {"task_goal_dim": task_goal, "num_joints": joints, "task_obs": task_obs.tolist(),
              "skills": [{"dir": f"blend_skill_{c}", "goal_dim": s.goal_dim, "low": s.low, "high": s.high}
                         for c, s in zip("ab", skills)]}
    for per_joint, key in ((True, "per_joint"), (False, "scalar")):
        width = 5 + 2 * (joints if per_joint else 1)
        out = rng.normal(scale=1.5, size=(batch, width)).astype(np.float32)  # some subgoals beyond the clamp
        a, w, g = blend(out, task_obs, task_goal, skills, joints, per_joint)
        record[key] = {"out": out.tolist(), "actions": a.tolist(), "weights": w.tolist(), "subgoals": g.tolist()}
    (HERE / "blend_io.json").write_text(json.dumps(record) + "\n")


def nan_fixture():
    """tiny_policy with a third of its first-layer biases NaN: both loaders must refuse it
    (an ELU that turned NaN into 0 once let such a policy evaluate as a working one)."""
    import shutil

    from safetensors.numpy import load_file

    tensors = load_file(str(HERE / "tiny_policy" / "policy.safetensors"))
    tensors["mlp.0.bias"][::3] = np.nan
    out = HERE / "nan_policy"
    out.mkdir(exist_ok=True)
    save_file(tensors, str(out / "policy.safetensors"))
    shutil.copy(HERE / "tiny_policy" / "policy.json", out / "policy.json")


def main():
    rng = np.random.default_rng(42)
    tensors = random_policy(rng, LAYERS, HERE / "tiny_policy")
    obs = rng.normal(scale=2.0, size=(40, LAYERS[0])).astype(np.float32)
    expected = torch_forward(tensors, obs, 0.01)
    (HERE / "tiny_io.json").write_text(json.dumps({"obs": obs.tolist(), "actions": expected.tolist()}) + "\n")
    blend_fixture(rng)
    nan_fixture()


if __name__ == "__main__":
    main()

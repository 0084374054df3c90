"""The env-side blend of RL training (`rsl.BlendingEnv`, Rust `_native.SkillBlend`) computes what
the torch blend does (`blend.blend_torch`, the differentiable one that export and distillation use),
and `hold` turns k control steps into one high-level transition."""

import numpy as np
import pytest
import skillblender as sb
import torch
from skillblender import _native
from skillblender.blend import blend_torch
from skillblender.hierarchical import frozen_skills
from skillblender.paths import policies_dir

SKILLS = [str(policies_dir() / s) for s in ("h1_walking", "h1_reaching")]


def _task_env(n=5, seed=0):
    return sb.make("far_reach", num_envs=n, seed=seed, threads=1)


@pytest.mark.parametrize("weighting", ["per_joint", "scalar"])
def test_rust_blend_matches_the_torch_blend(weighting):
    env = _task_env()
    rust = _native.SkillBlend(SKILLS, 6, weighting)
    skills = [f.as_blend_skill() for f in frozen_skills(SKILLS)]
    rng = np.random.default_rng(1)
    # Outputs past the subgoal clamps and large logits too: both sides clamp and softmax alike.
    out = (rng.standard_normal((5, rust.output_dim)) * 2).astype(np.float32)
    want, _, _ = blend_torch(
        torch.from_numpy(out), torch.from_numpy(env.obs.copy()), 6, skills, 19, weighting == "per_joint"
    )
    np.testing.assert_allclose(rust.compose(out, env.obs), want.numpy(), atol=2e-5)


def test_rust_blend_refuses_bad_input():
    env = _task_env(2)
    rust = _native.SkillBlend(SKILLS, 6)
    with pytest.raises(ValueError, match="outputs must be batch"):
        rust.compose(np.zeros((2, rust.output_dim + 1), np.float32), env.obs)
    with pytest.raises(ValueError, match="not finite"):
        rust.compose(np.full((2, rust.output_dim), np.nan, np.float32), env.obs)
    with pytest.raises(ValueError, match="weighting"):
        _native.SkillBlend(SKILLS, 6, "softmax")
    with pytest.raises(ValueError, match="not a skill policy"):
        _native.SkillBlend([str(policies_dir() / "far_reach")], 6)


def test_holding_an_output_for_k_steps_is_k_control_steps_with_their_rewards_summed():
    from skillblender.rsl import BlendingEnv

    held, stepped = BlendingEnv(_task_env(3, 4), SKILLS, 6, hold=4), BlendingEnv(_task_env(3, 4), SKILLS, 6)
    out = torch.zeros(3, held.num_actions)
    _, r_held, d_held, _ = held.step(out)
    total = torch.zeros(3)
    for _ in range(4):
        _, r, d, _ = stepped.step(out)
        total += r
    assert not d_held.any()
    torch.testing.assert_close(r_held, total)
    np.testing.assert_array_equal(held.env.obs, stepped.env.obs)
    with pytest.raises(ValueError, match="hold"):
        BlendingEnv(_task_env(1), SKILLS, 6, hold=0)

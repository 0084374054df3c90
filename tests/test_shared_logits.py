"""`actor.shared_logits`: PPO acts on one logit per skill plus per-joint offsets; the env maps them
to per-joint logits, and the export folds that map into the network, so the shipped blender is a
plain per-joint one that acts exactly as the trained one. `actor.weight_prior`: per-joint logits
that start in favour of the skill each joint is for."""

import numpy as np
import pytest
import skillblender as sb
import torch
from skillblender.blend import shared_logit_basis
from skillblender.export import export_actor, load_policy
from skillblender.hierarchical import BlenderOutputModel
from skillblender.rsl import BlendingEnv
from tensordict import TensorDict

SKILLS = ["assets/policies/h1_walking", "assets/policies/h1_reaching"]
STD = {"class_name": "GaussianDistribution", "init_std": 0.3, "std_type": "scalar"}


def test_basis_adds_each_skills_shared_logit_to_its_joints():
    m = shared_logit_basis(n_goal=2, num_skills=2, num_joints=3)
    net = np.array([7.0, 8.0, 1.0, -1.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6], np.float32)
    np.testing.assert_allclose(m @ net, [7, 8, 1.1, 1.2, 1.3, -0.6, -0.5, -0.4], atol=1e-6)


def _model(env, wrapped, **kw):
    obs = TensorDict({"policy": torch.from_numpy(env.obs.copy())}, batch_size=[env.num_envs])
    goal = env.obs_layout["goal"].stop
    return BlenderOutputModel(
        obs, {"actor": ["policy"]}, "actor", wrapped.num_actions, skills=SKILLS, task_goal_dim=goal,
        distribution_cfg=dict(STD), **kw,
    )  # fmt: skip


def test_export_folds_the_shared_logits_and_acts_as_trained(tmp_path):
    env = sb.make("far_reach", num_envs=3, seed=0, threads=1, obs_noise=False, action_delay=False, action_noise=0)
    shared = BlendingEnv(env, SKILLS, env.obs_layout["goal"].stop, shared_logits=True)
    assert shared.num_actions == 3 + 6 + 2 + 2 * 19
    model = _model(env, shared, shared_logits=True, offset_std=0.05)
    std = model.distribution.std_param.detach().numpy()
    assert np.all(std[:11] == pytest.approx(0.3)) and np.all(std[11:] == pytest.approx(0.05))
    with torch.no_grad():  # a network whose shared logits and offsets are not zero
        for p in model.mlp.parameters():
            p.add_(0.05 * torch.randn_like(p))
    export_actor(model, tmp_path, env=env, iterations=1, env_steps=1)
    exported = load_policy(tmp_path)
    assert exported.meta["action_dim"] == 47 and exported.meta["blend"]["weighting"] == "per_joint"
    obs = env.obs.copy()
    with torch.no_grad():
        actions = model(TensorDict({"policy": torch.from_numpy(obs)}, batch_size=[3])).numpy()
    plain = BlendingEnv(env, SKILLS, env.obs_layout["goal"].stop)
    np.testing.assert_allclose(shared.blended(actions), plain.blended(exported(obs)), atol=1e-4)


def test_shared_logits_need_per_joint_weights():
    env = sb.make("far_reach", num_envs=1, seed=0, threads=1)
    scalar = BlendingEnv(env, SKILLS, env.obs_layout["goal"].stop, per_joint=False)
    with pytest.raises(ValueError, match="per-joint"):
        _model(env, scalar, per_joint=False, shared_logits=True)
    plain = BlendingEnv(env, SKILLS, env.obs_layout["goal"].stop)
    with pytest.raises(ValueError, match="offset_std"):
        _model(env, plain, offset_std=0.1)


def test_weight_prior_starts_each_joint_on_the_skill_it_is_for():
    env = sb.make("far_reach", num_envs=4, seed=0, threads=1)
    wrapped = BlendingEnv(env, SKILLS, env.obs_layout["goal"].stop)
    obs = TensorDict({"policy": torch.from_numpy(env.obs.copy())}, batch_size=[4])

    def weights(model):  # (envs, skills, joints) of the mean output
        with torch.no_grad():
            return torch.softmax(model(obs)[:, 9:].reshape(4, 2, 19), dim=1).numpy()

    w = weights(_model(env, wrapped, weight_prior=3.0))
    upper = [j for j, _, _ in sb._native.H1_UPPER_BODY]
    legs = [j for j in range(19) if j not in upper]
    assert upper == list(range(10, 19))
    assert np.all(w[:, 0, legs] > 0.9) and np.all(w[:, 1, upper] > 0.9)  # walking's legs, reaching's arms
    plain = weights(_model(env, wrapped))
    assert np.all(np.abs(plain - 0.5) < 0.2)  # without it: about half each
    scalar = BlendingEnv(env, SKILLS, env.obs_layout["goal"].stop, per_joint=False)
    with pytest.raises(ValueError, match="per joint"):
        _model(env, scalar, per_joint=False, weight_prior=3.0)
    # The joint-noise actor (the official way): the same prior, on its network's last bias.
    from skillblender.hierarchical import BlendedModel

    def last_bias(**kw):
        torch.manual_seed(0)
        goal = env.obs_layout["goal"].stop
        m = BlendedModel(obs, {"actor": ["policy"]}, "actor", 19, skills=SKILLS, task_goal_dim=goal, **kw)
        return [m for m in m.mlp if isinstance(m, torch.nn.Linear)][-1].bias.detach().numpy()

    shift = last_bias(weight_prior=3.0) - last_bias()
    favoured = np.zeros_like(shift)
    favoured[9 + np.array(legs)] = favoured[9 + 19 + np.array(upper)] = 3.0
    np.testing.assert_allclose(shift, favoured, atol=1e-6)

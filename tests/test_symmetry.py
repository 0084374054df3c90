"""The walking and reaching mirrors used by the symmetry loss: involutions on the real layouts, with
the fields that must change sign or swap doing so, a mirrored robot observing the mirrored
observation, and smoke runs with them on."""

import json

import numpy as np
import skillblender as sb
import torch
from skillblender.symmetry import (
    CRITIC_FRAME,
    JOINT_PERM,
    mirror_actor_obs,
    mirror_critic_obs,
    mirror_reaching,
    mirror_reaching_actor_obs,
    mirror_reaching_critic_obs,
    mirror_walking,
)
from skillblender.train import main as train_main
from tensordict import TensorDict


def _batch(n=16):
    env = sb.make("h1_walking", num_envs=n, seed=3, threads=1)
    env.set_goals(np.tile([0.6, 0.3, -0.7], (n, 1)).astype(np.float32))
    rng = np.random.default_rng(0)
    for _ in range(30):
        env.step((0.4 * rng.normal(size=(n, 19))).astype(np.float32))
    return env, torch.from_numpy(env.obs.copy()), torch.from_numpy(env.privileged_obs.copy())


def test_mirror_is_an_involution_on_the_real_layouts():
    env, obs, priv = _batch()
    assert priv.shape[1] % CRITIC_FRAME == 0 and priv.shape[1] == env.num_privileged_obs
    assert torch.equal(mirror_actor_obs(mirror_actor_obs(obs)), obs)
    assert torch.equal(mirror_critic_obs(mirror_critic_obs(priv)), priv)
    a = torch.randn(5, 19)
    _, twice = mirror_walking(actions=mirror_walking(actions=a)[1][5:])
    assert torch.equal(twice[5:], a)


def test_mirror_flips_the_command_swaps_the_legs_and_shifts_the_phase():
    env, obs, priv = _batch()
    m = mirror_actor_obs(obs)
    lo = env.obs_layout
    g, c = lo["goal"], lo["clock"]
    np.testing.assert_allclose(m[:, g], obs[:, g] * torch.tensor([1.0, -1.0, -1.0]))
    np.testing.assert_allclose(m[:, c], -obs[:, c])
    q = lo["dof_pos"]
    # Left knee ← right knee (same sign); left hip roll ← −right hip roll; torso yaw flips.
    np.testing.assert_allclose(m[:, q][:, 3], obs[:, q][:, 8])
    np.testing.assert_allclose(m[:, q][:, 1], -obs[:, q][:, 6])
    np.testing.assert_allclose(m[:, q][:, 10], -obs[:, q][:, 10])
    w, e = lo["base_ang_vel"], lo["base_euler"]
    np.testing.assert_allclose(m[:, w], obs[:, w] * torch.tensor([-1.0, 1.0, -1.0]))
    np.testing.assert_allclose(m[:, e], obs[:, e] * torch.tensor([-1.0, 1.0, -1.0]))
    # Critic: the raw command, the foot contacts and the stance flags (latest frame).
    f, mf = priv[:, -CRITIC_FRAME:], mirror_critic_obs(priv)[:, -CRITIC_FRAME:]
    np.testing.assert_allclose(mf[:, :3], f[:, :3] * torch.tensor([1.0, -1.0, -1.0]))
    np.testing.assert_allclose(mf[:, 80:82], f[:, [81, 80]])
    np.testing.assert_allclose(mf[:, 84:86], f[:, [85, 84]])
    assert sorted(JOINT_PERM) == list(range(19))
    td = TensorDict({"policy": obs, "critic": priv}, batch_size=[len(obs)])
    out, _ = mirror_walking(obs=td)
    assert out.batch_size[0] == 2 * len(obs) and torch.equal(out["policy"][: len(obs)], obs)


def test_walking_trains_with_symmetry_and_keeps_it_on_resume(tmp_path):
    out = tmp_path / "sym"
    args = [
        "skill",
        "h1_walking",
        "--out",
        str(out),
        "--iterations",
        "1",
        "--num-envs",
        "8",
        "--threads",
        "1",
        "--torch-threads",
        "1",
        "--symmetry",
    ]
    train_main(args)
    cfg = json.loads((out / "config.json").read_text())["train"]["algorithm"]["symmetry_cfg"]
    assert cfg["use_mirror_loss"] and cfg["data_augmentation_func"].endswith(":mirror_walking")
    train_main(
        [
            "skill",
            "h1_walking",
            "--out",
            str(out),
            "--resume",
            str(out),
            "--iterations",
            "1",
            "--threads",
            "1",
            "--torch-threads",
            "1",
        ]
    )
    assert json.loads((out / "config.json").read_text())["train"]["algorithm"]["symmetry_cfg"] == cfg


def test_reaching_mirror_is_an_involution_and_a_mirrored_robot_observes_it():
    """Two robots at the default pose (no joint noise), one given the other's targets mirrored about
    its own sagittal plane (hands swapped, y flipped in its heading frame): the second observes the
    mirror image of what the first observes."""
    env = sb.make(
        "h1_reaching",
        num_envs=2,
        seed=4,
        threads=1,
        init_q_noise=0.0,
        obs_noise=False,
        action_noise=0.0,
        push_interval_s=0,
        init_walking_prob=0,
    )
    env.reset()
    obs, priv = torch.from_numpy(env.obs.copy()), torch.from_numpy(env.privileged_obs.copy())
    assert torch.equal(mirror_reaching_actor_obs(mirror_reaching_actor_obs(obs)), obs)
    assert torch.equal(mirror_reaching_critic_obs(mirror_reaching_critic_obs(priv)), priv)
    s = env.state()
    heading = [(0.45, 0.35, 0.30), (0.55, -0.05, -0.10)]  # left, right target, ahead of the pelvis
    goals = np.zeros((2, 6), np.float32)
    for i, hands in enumerate((heading, [(x, -y, z) for x, y, z in heading[::-1]])):
        c, sn = np.cos(s["rpy"][i, 2]), np.sin(s["rpy"][i, 2])
        for h, (x, y, z) in enumerate(hands):
            goals[i, 3 * h : 3 * h + 3] = s["base_pos"][i] + [c * x - sn * y, sn * x + c * y, z]
    env.set_goals(goals)
    env.step(np.zeros((2, 19), np.float32))  # a zero action is its own mirror; the step observes the targets
    obs = torch.from_numpy(env.obs.copy())
    g, q = env.obs_layout["goal"], env.obs_layout["dof_pos"]
    m = mirror_reaching_actor_obs(obs)
    np.testing.assert_allclose(m[0, g], obs[1, g], atol=2e-3)
    assert obs[0, g].abs().max() > 0.1  # the targets are away from the wrists
    np.testing.assert_allclose(m[0, q], obs[1, q], atol=1e-4)
    np.testing.assert_allclose(m[0, g][[1, 4]], -obs[0, g][[4, 1]])  # y flips as the hands swap
    td = TensorDict({"policy": obs, "critic": torch.from_numpy(env.privileged_obs.copy())}, batch_size=[2])
    out, acts = mirror_reaching(obs=td, actions=torch.ones(2, 19))
    assert out.batch_size[0] == 4 and acts.shape == (4, 19)


def test_reaching_trains_with_symmetry(tmp_path):
    out = tmp_path / "sym"
    train_main(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(out),
            "--iterations",
            "1",
            "--num-envs",
            "8",
            "--threads",
            "1",
            "--torch-threads",
            "1",
            "--symmetry",
        ]
    )
    cfg = json.loads((out / "config.json").read_text())["train"]["algorithm"]["symmetry_cfg"]
    assert cfg["use_mirror_loss"] and cfg["data_augmentation_func"].endswith(":mirror_reaching")


def test_symmetry_is_refused_for_other_skills(tmp_path, capsys):
    import pytest

    with pytest.raises(SystemExit):
        train_main(["skill", "h1_squatting", "--out", str(tmp_path / "r"), "--iterations", "1", "--symmetry"])
    assert "mirrors the h1_walking and h1_reaching layouts only" in capsys.readouterr().err

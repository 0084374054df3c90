"""The walking mirror used for symmetry augmentation: an involution on the real layouts, with the
fields that must change sign or swap doing so, and a smoke run with it on."""
import json

import numpy as np
import skillblender as sb
import torch
from skillblender.symmetry import CRITIC_FRAME, JOINT_PERM, mirror_actor_obs, mirror_critic_obs, mirror_walking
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
    args = ["skill", "h1_walking", "--out", str(out), "--iterations", "1", "--num-envs", "8", "--threads", "1",
            "--torch-threads", "1", "--symmetry"]
    train_main(args)
    cfg = json.loads((out / "config.json").read_text())["train"]["algorithm"]["symmetry_cfg"]
    assert cfg["use_mirror_loss"] and cfg["data_augmentation_func"].endswith(":mirror_walking")
    train_main(["skill", "h1_walking", "--out", str(out), "--resume", str(out), "--iterations", "1",
                "--threads", "1", "--torch-threads", "1"])
    assert json.loads((out / "config.json").read_text())["train"]["algorithm"]["symmetry_cfg"] == cfg


def test_symmetry_is_refused_for_other_skills(tmp_path, capsys):
    import pytest

    with pytest.raises(SystemExit):
        train_main(["skill", "h1_reaching", "--out", str(tmp_path / "r"), "--iterations", "1", "--symmetry"])
    assert "mirrors the h1_walking layouts only" in capsys.readouterr().err

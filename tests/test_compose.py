"""Skills trained for a blend: the legs driven by a frozen walking policy (skillblender/compose.py)."""

import numpy as np
import pytest
import skillblender as sb
import torch
from skillblender.compose import LegsOnWalkingEnv, gait_clock
from skillblender.paths import policies_dir

WALKING = policies_dir() / "h1_walking"  # the omnidirectional walking, as the legs


def test_the_gait_clock_is_the_one_a_task_env_observes():
    env = sb.make("far_reach", num_envs=3, seed=0, threads=1)
    env.reset()
    env.episode_lengths = np.array([0, 7, 40])
    clock = env.obs_layout["clock"]
    for _ in range(5):
        env.step(np.zeros((3, env.num_actions), np.float32))
        np.testing.assert_allclose(env.obs[:, clock], gait_clock(env.episode_lengths, env.dt), atol=1e-5)


def test_the_walking_legs_carry_a_reaching_robot_where_they_are_commanded():
    n = 4
    base = sb.make("h1_reaching", num_envs=n, seed=1, threads=1, obs_noise=False, push_interval_s=0, init_yaw_max=0)
    env = LegsOnWalkingEnv(base, WALKING, share=1.0, seed=0)
    assert list(env.legs) == list(range(10))  # hips, knees, ankles of both legs
    assert env.composed.all()
    env.command[:] = [[0.0, 0.4, 0.0], [0.0, 0.4, 0.0], [0.0, -0.4, 0.0], [0.0, -0.4, 0.0]]
    env.step_window[:] = [0, 10**9]
    start = base.state()["base_pos"][:, :2].copy()
    for _ in range(100):  # 2 s; the arms and torso get zero actions (their default posture)
        _, _, dones, _ = env.step(torch.zeros(n, base.num_actions))
        assert not dones.any()
    moved = base.state()["base_pos"][:, :2] - start
    assert np.all(moved[:2, 1] > 0.2) and np.all(moved[2:, 1] < -0.2), moved


def test_legs_on_walking_refuses_what_cannot_drive_the_legs(tmp_path):
    base = sb.make("h1_reaching", num_envs=2, seed=0, threads=1)
    with pytest.raises(ValueError, match="not h1_walking"):
        LegsOnWalkingEnv(base, policies_dir() / "h1_reaching", share=0.5)
    with pytest.raises(ValueError, match="share"):
        LegsOnWalkingEnv(base, WALKING, share=1.5)


def test_a_legs_on_walking_run_keeps_its_walking_and_can_move(tmp_path):
    import json
    import shutil

    from skillblender.train import main as sb_train

    run = tmp_path / "a"
    common = ["--threads", "1", "--torch-threads", "1", "--num-envs", "4"]
    sb_train(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(run),
            "--iterations",
            "1",
            "--legs-on-walking",
            str(WALKING),
            "--legs-share",
            "0.75",
            *common,
        ]
    )
    legs = json.loads((run / "config.json").read_text())["train"]["legs_on_walking"]
    assert legs == {"policy": "legs/h1_walking", "share": 0.75}
    assert (run / "legs" / "h1_walking" / "policy.safetensors").read_bytes() == (
        WALKING / "policy.safetensors"
    ).read_bytes()
    moved = tmp_path / "b"
    shutil.copytree(run, moved)
    shutil.rmtree(run)  # nothing of the old folder is needed any more
    sb_train(["skill", "h1_reaching", "--out", str(moved), "--resume", str(moved), "--iterations", "1", *common[:4]])
    sb_train(["export", str(moved), "--to", str(tmp_path / "export")])
    assert (tmp_path / "export" / "policy.json").is_file()
    with pytest.raises(SystemExit):
        sb_train(["skill", "h1_walking", "--out", str(tmp_path / "w"), "--legs-on-walking", str(WALKING)])
    with pytest.raises(SystemExit):
        sb_train(["skill", "h1_reaching", "--out", str(tmp_path / "r"), "--legs-share", "0.5"])

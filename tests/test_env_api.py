"""API contract of the batched env: names, layouts, zero-copy buffers, determinism, auto-reset."""

import numpy as np
import pytest
import skillblender as sb
from conftest import zeros

GOAL_DIMS = {
    "h1_walking": 3,
    "h1_reaching": 6,
    "h1_squatting": 1,
    "h1_stepping": 4,
    "far_reach": 6,
    "box_push": 9,
    "button_press": 3,
}
TASKS = {"far_reach", "box_push", "button_press"}
# Walking and every task carry the gait clock (sin, cos) between goal and proprioception.
CLOCK = {"h1_walking"} | TASKS
EPISODE = {"box_push": 400, "button_press": 400}  # 8 s; the others 24 s


def test_list_envs():
    compiled = [n for n in sb.list_envs() if not sb.env_spec(n).get("declared")]  # tests declare tasks too
    assert sorted(compiled) == sorted(GOAL_DIMS)


@pytest.mark.parametrize("name", sorted(GOAL_DIMS))
def test_dimensions_and_layout(name):
    env = sb.make(name, num_envs=2, seed=0, threads=1)
    c = GOAL_DIMS[name]
    k = 2 if name in CLOCK else 0
    assert env.num_obs == c + k + 63 and env.num_actions == 19
    assert env.dt == pytest.approx(0.02)
    assert env.max_episode_length == EPISODE.get(name, 1200)  # 24 s at 50 Hz
    assert env.joint_names[0] == "left_hip_yaw_joint" and env.joint_names[18] == "right_elbow_joint"
    lay = env.obs_layout
    proprio = ["dof_pos", "dof_vel", "last_action", "base_ang_vel", "base_euler"]
    assert list(lay) == ["goal"] + (["clock"] if k else []) + proprio
    assert env.task_skills == (["h1_walking", "h1_reaching"] if name in TASKS else [])
    assert lay["goal"] == slice(0, c) and lay["base_euler"].stop == env.num_obs
    # The 63-D proprioceptive block is the same in every env.
    assert lay["dof_pos"].stop - lay["dof_pos"].start == 19
    obs, priv = env.reset()
    assert obs.shape == (2, env.num_obs) and obs.dtype == np.float32
    assert priv.shape == (2, env.num_privileged_obs) and priv.dtype == np.float32
    assert env.num_privileged_obs % 3 == 0  # three stacked critic frames


def test_zero_copy_buffers(reaching):
    obs, priv = reaching.reset()
    addr = obs.__array_interface__["data"][0]
    paddr = priv.__array_interface__["data"][0]
    for _ in range(5):
        o, p, r, d, info = reaching.step(zeros(reaching))
        assert o.__array_interface__["data"][0] == addr
        assert p.__array_interface__["data"][0] == paddr
        assert o is obs
    before = obs.copy()
    reaching.step(zeros(reaching))
    assert not np.array_equal(before, obs)  # overwritten in place: the aliasing rule


def test_step_outputs(reaching):
    reaching.reset()
    o, p, r, d, info = reaching.step(zeros(reaching))
    assert r.shape == (4,) and d.shape == (4,) and info["time_outs"].shape == (4,)
    assert set(info["rewards"]) == set(reaching.reward_names)
    assert np.all(r >= 0)  # only-positive rewards
    assert np.all(np.abs(o) <= 18) and np.all(np.isfinite(p))


def test_determinism_per_seed():
    def rollout(seed, threads):
        env = sb.make("h1_walking", num_envs=4, seed=seed, threads=threads)
        env.reset()
        rng = np.random.default_rng(0)
        out = []
        for _ in range(30):
            o, p, r, d, _ = env.step(rng.uniform(-1, 1, (4, 19)).astype(np.float32))
            out.append((o.copy(), r.copy(), d.copy()))
        return out

    a, b, c = rollout(1, 1), rollout(1, 2), rollout(2, 1)
    for (oa, ra, da), (ob, rb, db) in zip(a, b):
        assert np.array_equal(oa, ob) and np.array_equal(ra, rb) and np.array_equal(da, db)
    assert not all(np.array_equal(x[0], y[0]) for x, y in zip(a, c))


def test_auto_reset_after_fall():
    env = sb.make("h1_reaching", num_envs=2, seed=0, threads=1)
    env.reset()
    # Zero actions with the official gains: the robot sits down and falls over within seconds.
    for _ in range(400):
        o, p, r, d, info = env.step(zeros(env))
        if d.any():
            i = int(np.argmax(d))
            lengths = env.episode_lengths
            assert lengths[i] == 0  # a fresh episode
            assert env.state()["base_pos"][i, 2] > 0.95  # standing again
            assert info["time_outs"][i] == 0  # a termination, not a time-out
            return
    pytest.fail("no episode ended in 8 s of zero actions")


def test_time_out():
    env = sb.make("h1_squatting", num_envs=1, seed=0, threads=1, episode_s=0.1)
    env.reset()
    for _ in range(5):
        o, p, r, d, info = env.step(zeros(env))
    assert d[0] == 1 and info["time_outs"][0] == 1


def test_state_contents(reaching):
    reaching.reset()
    reaching.step(zeros(reaching))
    s = reaching.state()
    for key, shape in {
        "base_pos": (4, 3),
        "base_quat_xyzw": (4, 4),
        "q": (4, 19),
        "qd": (4, 19),
        "tau": (4, 19),
        "foot_contact_forces": (4, 2, 3),
        "foot_contact": (4, 2),
        "rpy": (4, 3),
        "projected_gravity": (4, 3),
        "base_lin_vel_body": (4, 3),
    }.items():
        assert s[key].shape == shape, key
    assert s["link_pos"].shape == (4, len(s["link_names"]), 3)
    w = s["link_names"].index("left_wrist_link")
    yaw = s["rpy"][0, 2]  # reaching spawns at any heading
    ahead = np.cos(yaw) * s["link_pos"][0, w, 0] + np.sin(yaw) * s["link_pos"][0, w, 1]
    assert 0.2 < ahead < 0.4  # ahead of the pelvis


def test_episode_lengths_settable(reaching):
    reaching.episode_lengths = np.array([0, 10, 100, 1000])
    assert list(reaching.episode_lengths) == [0, 10, 100, 1000]


def test_overrides_change_behaviour():
    env = sb.make(
        "h1_walking",
        num_envs=1,
        seed=0,
        threads=1,
        obs_noise=False,
        action_delay=False,
        action_noise=0,
        vx_min=1.0,
        vx_max=1.0,
        vy_max=0.0,
        stand_prob=0.0,
    )
    obs, _ = env.reset()
    assert obs[0, 0] == pytest.approx(2.0)  # 2·vx with vx fixed at 1 m/s

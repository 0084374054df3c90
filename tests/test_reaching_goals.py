"""The reaching skill's widened target space: what FarReach and BoxPush ask of a hand once the
robot stands near the goal, inside the arm's reach, a new target every second."""

from pathlib import Path

import numpy as np
import pytest
import skillblender as sb

ROOT = Path(__file__).resolve().parent.parent


def _offsets(n=4000, seed=0, **overrides):
    env = sb.make("h1_reaching", num_envs=n, seed=seed, threads=2, init_q_noise=0, init_yaw_max=0, **overrides)
    s = env.state()
    names = list(s["link_names"])
    rest = np.stack([s["link_pos"][:, names.index(f"{side}_wrist_link")] for side in ("left", "right")], 1)
    d = env.goals().reshape(-1, 2, 3) - rest
    d[:, 1, 1] *= -1  # y outward for both hands
    return env, d.reshape(-1, 3)


def test_targets_cover_the_tasks_working_space():
    _, d = _offsets()
    # Forward past the cube centre (+0.45 m), FarReach's height band (+0.75 m), table height,
    # and across the midline; never past the box the sampler draws from.
    assert d[:, 0].max() > 0.45 and d[:, 2].max() > 0.70 and d[:, 2].min() < -0.20
    assert d[:, 1].min() < -0.25 and d[:, 1].max() > 0.30
    assert np.all((d[:, 0] >= -0.15) & (d[:, 0] <= 0.50) & (d[:, 2] >= -0.25) & (d[:, 2] <= 0.75))
    # A real share of each region, not a tail: high (FarReach), forward (BoxPush), across.
    assert (d[:, 2] > 0.5).mean() > 0.15 and (d[:, 0] > 0.3).mean() > 0.10 and (d[:, 1] < -0.2).mean() > 0.05
    # Wider than the official 0.25-m sphere.
    assert (np.linalg.norm(d, axis=1) > 0.3).mean() > 0.4


def test_targets_stay_within_the_arms_reach():
    env, _ = _offsets(n=2000, seed=5)
    g = env.goals().reshape(-1, 2, 3)
    # Shoulders of the default pose (rest-pose robot at the origin); reach 0.58 m with up to
    # 0.20 m of forward lean.
    for h, y in ((0, 1.0), (1, -1.0)):
        p = g[:, h]
        assert np.all(p[:, 1] * y > -0.12)  # never far across the midline
        assert np.all(~((p[:, 0] < 0.15) & (np.abs(p[:, 1]) < 0.20)))  # never inside the chest


def test_the_two_targets_never_cross_the_hands():
    # init_yaw_max=0: the spawn frame is the world frame.
    env, d = _offsets(n=4000, seed=2)
    g = env.goals().reshape(-1, 2, 3)
    apart = g[:, 0, 1] - g[:, 1, 1]
    assert apart.min() >= 0.10, apart.min()
    # Each hand alone still goes across the midline (BoxPush pushes sideways with one hand).
    assert (d[:, 1] < -0.2).mean() > 0.05


def test_targets_turn_with_the_spawn_heading_and_are_observed_in_its_frame():
    env = sb.make("h1_reaching", num_envs=500, seed=4, threads=2, init_q_noise=0)
    s = env.state()
    yaw = s["rpy"][:, 2]
    assert yaw.min() < -3.0 and yaw.max() > 3.0
    c, sn = np.cos(-yaw), np.sin(-yaw)
    names = list(s["link_names"])
    for h, side in enumerate(("left", "right")):
        p = env.goals()[:, 3 * h : 3 * h + 3]
        local = np.stack([c * p[:, 0] - sn * p[:, 1], sn * p[:, 0] + c * p[:, 1], p[:, 2]], 1)
        # In the robot's frame the targets lie where they do for a robot at yaw 0.
        assert np.all(local[:, 0] > -0.2) and np.all(local[:, 0] < 0.85)
        assert np.all(local[:, 1] * (1 if h == 0 else -1) > -0.12)
        # The observation is the wrist-to-target difference in the heading frame.
        w = s["link_pos"][:, names.index(f"{side}_wrist_link")]
        d = w - p
        expect = np.stack([c * d[:, 0] - sn * d[:, 1], sn * d[:, 0] + c * d[:, 1], d[:, 2]], 1)
        np.testing.assert_allclose(env.obs[:, 3 * h : 3 * h + 3], expect, atol=1e-4)


def test_the_target_changes_every_second_at_the_official_period():
    env = sb.make(
        "h1_reaching",
        num_envs=4,
        seed=2,
        threads=2,
        obs_noise=False,
        push_interval_s=0,
        goal_period_s=1,
        goal_period_max_s=1,
    )
    env.reset()
    first = env.goals()
    for _ in range(49):
        env.step(np.zeros((4, env.num_actions), np.float32))
    assert np.array_equal(env.goals(), first)
    env.step(np.zeros((4, env.num_actions), np.float32))
    assert not np.any(np.all(env.goals() == first, axis=1))


def test_training_targets_last_one_to_four_seconds():
    """Training holds each target U[1, 4] s (FarReach holds one for up to 5 s); every target lasts at
    least 50 steps, none more than 200, and the holds differ between envs (holds cut short by an
    episode's end are not counted)."""
    n = 16
    env = sb.make("h1_reaching", num_envs=n, seed=2, threads=2, obs_noise=False, push_interval_s=0, init_walking_prob=0)
    env.reset()
    last, since, holds = env.goals(), np.zeros(n, int), []
    for _ in range(400):
        done = env.step(np.zeros((n, env.num_actions), np.float32))[3].astype(bool)
        since += 1
        g = env.goals()
        changed = np.any(g != last, axis=1)
        holds += list(since[changed & ~done])
        since[changed | done] = 0
        last = g
    assert min(holds) >= 50 and max(holds) <= 200, (min(holds), max(holds))
    assert len(set(holds)) > 5


def test_sampling_is_deterministic_per_seed():
    a = sb.make("h1_reaching", num_envs=64, seed=9, threads=2).goals()
    b = sb.make("h1_reaching", num_envs=64, seed=9, threads=1).goals()
    c = sb.make("h1_reaching", num_envs=64, seed=10, threads=2).goals()
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_reach_table_prob_draws_targets_beside_the_boxpush_cube():
    # The whole target space puts 1.6 % of a hand's targets in the cube band (x > +0.25,
    # −0.09 < z < +0.03 from the rest wrist); reach_table_prob = 0.3 draws 30 % of them from the
    # band's box, inside the same reach and chest limits.
    def band(d):
        return ((d[:, 0] > 0.25) & (d[:, 2] > -0.09) & (d[:, 2] < 0.03)).mean()

    _, plain = _offsets(n=3000, seed=6)
    env, d = _offsets(n=3000, seed=6, reach_table_prob=0.3)
    g = env.goals().reshape(-1, 2, 3)
    assert band(plain) < 0.03 and band(d) > 0.08, (band(plain), band(d))
    assert np.all((d[:, 2] >= -0.25) & (d[:, 2] <= 0.75) & (d[:, 0] <= 0.50))
    assert (g[:, 0, 1] - g[:, 1, 1]).min() >= 0.10
    for h in (0, 1):
        p = g[:, h]
        assert np.all(~((p[:, 0] < 0.15) & (np.abs(p[:, 1]) < 0.20)))
    with np.testing.assert_raises(ValueError):
        sb.make("h1_reaching", num_envs=2, seed=0, reach_table_prob=1.5)


@pytest.mark.slow
def test_reach_table_keys_take_the_cube_band_to_the_table_s_far_end_and_across():
    # BoxPush's goals lie up to 0.75 m ahead of the pelvis (cube spawn 0.55-0.65 m, goal up to
    # 0.1 m further), where its pushes stall with the hand 5-8 cm short. The default band ends at
    # +0.40 m from the rest wrist (0.297 m ahead) with the plain lean, 2.7 % of its targets past
    # 0.65 m ahead (+0.35); the opt-in keys move its end and the shoulder's lean, so that the
    # committed runs resume on the band they trained on.
    env, plain = _offsets(n=3000, seed=6, reach_table_prob=1.0)
    _, far = _offsets(n=3000, seed=6, reach_table_prob=1.0, reach_table_x_max=0.47, reach_table_lean=0.30)
    assert plain[:, 0].max() <= 0.40 + 0.03 and (plain[:, 0] > 0.35).mean() < 0.05  # + the reset's joint noise
    assert (far[:, 0] > 0.35).mean() > 0.15 and far[:, 0].max() > 0.44, ((far[:, 0] > 0.35).mean(), far[:, 0].max())
    assert far[:, 0].max() <= 0.47 + 0.03
    assert np.all((far[:, 2] > -0.13) & (far[:, 2] < 0.06))  # REACH_TABLE_Z, measured from the reset's wrists
    # Across the midline: BoxPush's long pushes end the pushing hand up to 0.2 m past it (the cube
    # 0.25 m past the pelvis, the hand 0.06 m behind it); the default band stops at 0.09 m.
    across = _offsets(
        n=3000, seed=6, reach_table_prob=1.0, reach_table_x_max=0.47, reach_table_lean=0.30, reach_table_y_across=0.45
    )[0]
    left_y, across_y = env.goals().reshape(-1, 2, 3)[:, 0, 1], across.goals().reshape(-1, 2, 3)[:, 0, 1]
    assert left_y.min() > -0.10 and across_y.min() < -0.18 and (across_y < -0.1).mean() > 0.02
    for bad in ({"reach_table_x_max": 0.9}, {"reach_table_lean": -0.1}, {"reach_table_y_across": 0.7}):
        with np.testing.assert_raises(ValueError):
            sb.make("h1_reaching", num_envs=2, seed=0, **bad)


@pytest.mark.slow
def test_reach_scene_prob_puts_boxpush_table_and_cube_in_front_of_the_robot():
    # A share of the episodes has BoxPush's table 1 m ahead in the spawn heading and its cube at
    # the table's near edge; the others park both far away. Episodes with the table draw half of
    # each hand's targets from the cube band.
    n = 400
    env = sb.make("h1_reaching", num_envs=n, seed=4, threads=2, init_q_noise=0, reach_scene_prob=0.5)
    s = env.state()
    names = [o["name"] for o in s["objects"]]
    assert names == ["table", "box"]
    yaw = s["rpy"][:, 2]
    table, cube = s["object_pos"][:, 0], s["object_pos"][:, 1]
    placed = np.linalg.norm(table[:, :2], axis=1) < 5.0
    assert 0.35 < placed.mean() < 0.65, placed.mean()
    np.testing.assert_allclose(table[~placed], np.tile([50.0, 0.0, 0.975], ((~placed).sum(), 1)), atol=1e-5)
    heading = np.stack([np.cos(yaw), np.sin(yaw)], 1)
    ahead = (table[:, :2] * heading).sum(1)
    np.testing.assert_allclose(ahead[placed], 1.0, atol=1e-4)
    np.testing.assert_allclose(table[placed, 2], 0.975, atol=1e-5)
    # The cube, in the robot's heading frame: 0.55–0.65 m ahead, ±0.3 m sideways, on the table top.
    c, sn = np.cos(-yaw), np.sin(-yaw)
    cx = c * cube[:, 0] - sn * cube[:, 1]
    cy = sn * cube[:, 0] + c * cube[:, 1]
    assert np.all((cx[placed] > 0.549) & (cx[placed] < 0.651) & (np.abs(cy[placed]) < 0.301))
    np.testing.assert_allclose(cube[:, 2], 1.05, atol=1e-5)

    # Cube-band targets (ahead of the rest wrist at table height, as in the test above).
    rest = np.stack(
        [s["link_pos"][:, list(s["link_names"]).index(f"{side}_wrist_link")] for side in ("left", "right")], 1
    )
    d = env.goals().reshape(-1, 2, 3) - rest
    c3, s3 = np.cos(-yaw)[:, None], np.sin(-yaw)[:, None]
    dx = c3 * d[..., 0] - s3 * d[..., 1]
    band = (dx > 0.25) & (d[..., 2] > -0.09) & (d[..., 2] < 0.03)
    assert band[placed].mean() > 0.15 and band[~placed].mean() < 0.05, (band[placed].mean(), band[~placed].mean())

    # The cube stays on its table, placed or parked, while the robot stands.
    for _ in range(25):
        env.step(np.zeros((n, 19), np.float32))
    z = env.state()["object_pos"][:, 1, 2]
    assert np.all(np.abs(z - 1.05) < 0.02), z.min()


def test_reach_scene_prob_is_for_reaching_only_and_off_by_default():
    assert [o["name"] for o in sb.make("h1_reaching", num_envs=1, seed=0).state()["objects"]] == []
    with np.testing.assert_raises_regex(ValueError, "a skill with a practice scene"):
        sb.make("h1_walking", num_envs=1, seed=0, reach_scene_prob=0.5)
    with np.testing.assert_raises(ValueError):
        sb.make("h1_reaching", num_envs=1, seed=0, reach_scene_prob=2.0)


@pytest.mark.slow
def test_forearms_may_touch_the_table_and_cube_as_in_boxpush():
    # Reaching ends an episode when a forearm ("elbow" link) touches anything; BoxPush does not,
    # and in front of its table reaching would learn to keep off the cube it is meant to push.
    # The shipped reaching, with half of its targets in the cube band: before forearm contacts
    # with the table and cube were let through, 14 of these 32 episodes ended early.
    from skillblender.export import load_policy

    policy = load_policy(ROOT / "assets" / "policies" / "h1_reaching")
    n = 32
    env = sb.make(
        "h1_reaching",
        num_envs=n,
        seed=11,
        threads=2,
        obs_noise=False,
        push_interval_s=0,
        friction_randomization=False,
        reach_scene_prob=1,
        episode_s=6.0,
    )
    ended, fell = np.zeros(n, bool), np.zeros(n, bool)
    for _ in range(env.max_episode_length):
        _, _, _, dones, info = env.step(policy(env.obs.copy()).astype(np.float32))
        dones = dones.astype(bool)
        fell |= dones & ~ended & ~info["time_outs"].astype(bool)
        ended |= dones
    assert fell.sum() <= 4, fell.sum()


def test_wrist_load_pushes_each_wrist_away_from_its_target():
    # `wrist_load_prob`: a constant force on each wrist's link against the way to its target. Same
    # seed, same first targets (drawn before the loads): holding the default pose (zero actions),
    # the loaded wrists end up displaced away from their targets, the unloaded ones do not move so.
    def run(**load):
        env = sb.make(
            "h1_reaching", num_envs=4, seed=3, threads=1, init_q_noise=0, init_yaw_max=0, obs_noise=False, **load
        )
        names = list(env.state()["link_names"])
        idx = [names.index(f"{side}_wrist_link") for side in ("left", "right")]
        start = env.state()["link_pos"][:, idx].copy()
        targets = env.goals().reshape(-1, 2, 3).copy()
        for _ in range(10):
            env.step(np.zeros((4, 19), np.float32))
        return start, targets, env.state()["link_pos"][:, idx]

    start, targets, free = run()
    start_l, targets_l, loaded = run(wrist_load_prob=1.0, wrist_load_n=40.0)
    np.testing.assert_array_equal(targets, targets_l)
    np.testing.assert_array_equal(start, start_l)
    away = (start - targets) / np.linalg.norm(start - targets, axis=-1, keepdims=True)
    shift = ((loaded - free) * away).sum(-1)  # along the load's direction, per env and hand
    assert shift.min() > 0.003, shift  # 0-40 N on a PD-held arm: millimetres to centimetres
    for bad, message in (({"wrist_load_prob": 1.5}, "out of range"), ({"wrist_load_n": 100.0}, "out of range")):
        with np.testing.assert_raises_regex(ValueError, message):
            sb.make("h1_reaching", num_envs=1, seed=0, **bad)
    with np.testing.assert_raises_regex(ValueError, "h1_reaching only"):
        sb.make("h1_walking", num_envs=1, seed=0, wrist_load_prob=0.5)

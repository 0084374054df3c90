"""Walking commands: the widened training distribution (vx, vy, yaw rate, standing), goal periods of
2–4 s, and goals held by the caller through `set_goals`."""

import itertools

import numpy as np
import pytest
import skillblender as sb

QUIET = dict(
    obs_noise=False,
    action_delay=False,
    action_noise=0,
    mass_randomization=0,
    friction_randomization=0,
    push_interval_s=0,
)


def test_sampled_commands_cover_the_widened_range_with_standing():
    env = sb.make("h1_walking", num_envs=2000, seed=3, threads=2)
    g = env.goals()
    moving = np.abs(g[:, :2]).sum(axis=1) > 0
    assert g[:, 0].min() < -0.45 and g[:, 0].max() > 1.45
    assert g[:, 1].min() < -0.45 and g[:, 1].max() > 0.45
    assert g[:, 2].min() < -0.95 and g[:, 2].max() > 0.95
    assert np.all((g[:, 0] >= -0.5) & (g[:, 0] <= 1.5) & (np.abs(g[:, 1]) <= 0.5) & (np.abs(g[:, 2]) <= 1.0))
    # Standing: 15 % explicit zeros (ωz = 0 too) plus the official zeroing of small planar commands.
    standing = np.all(g == 0, axis=1)
    assert 0.11 < standing.mean() < 0.20
    # Every moving command is at least 0.2 m/s (the official zeroing).
    assert np.all(np.linalg.norm(g[moving, :2], axis=1) >= 0.2)


@pytest.mark.slow
def test_edge_prob_draws_the_command_box_corners_and_edges():
    ends = {0: (-0.5, 1.5), 1: (-0.5, 0.5), 2: (-1.0, 1.0)}

    def on_edge(g, k):
        return np.isin(g[:, k], [ends[k][0], 0.0, ends[k][1]])

    # Every moving command: each component at one of its range's ends or 0 (the zeroing of small
    # planar commands and the standing share stay as they are).
    g = sb.make("h1_walking", num_envs=2000, seed=3, threads=2, edge_prob=1.0).goals()
    assert all(on_edge(g, k).all() for k in range(3))
    corners = (np.abs(g[:, 2]) == 1.0) & (np.abs(g[:, 1]) == 0.5)
    assert 0.3 < corners.mean() < 0.5  # 4 of the 9 (vy, ωz) pairs, less standing
    # Half and half: the uniform share keeps the interior.
    g = sb.make("h1_walking", num_envs=2000, seed=3, threads=2, edge_prob=0.5).goals()
    inside = ~on_edge(g, 2)
    assert 0.3 < inside.mean() < 0.5
    # The default draws no exact ends.
    g = sb.make("h1_walking", num_envs=2000, seed=3, threads=2).goals()
    assert not np.isin(g[:, 2], [-1.0, 1.0]).any()
    with pytest.raises(ValueError, match="edge_prob"):
        sb.make("h1_walking", num_envs=1, edge_prob=1.5)


@pytest.mark.slow
def test_commands_change_every_two_to_four_seconds():
    from skillblender.export import load_policy
    from skillblender.paths import policies_dir

    walk = load_policy(policies_dir() / "h1_walking")  # keeps the robot up, so goals switch, not resets
    # No standing commands: two in a row would look like one long goal.
    env = sb.make("h1_walking", num_envs=8, seed=0, threads=2, episode_s=30.0, stand_prob=0.0, **QUIET)
    obs, _ = env.reset()
    last, since, intervals = env.goals(), np.zeros(8, int), []
    clean = np.zeros(8, bool)  # the interval began at a goal switch, not at a reset
    for _ in range(800):  # 16 s
        obs, _, _, dones, _ = env.step(walk(obs))
        g = env.goals()
        since += 1
        changed = np.any(g != last, axis=1)
        for i in range(8):
            if dones[i]:  # a fall: the reset draws a new goal at once
                since[i], clean[i] = 0, False
            elif changed[i]:
                if clean[i]:
                    intervals.append(since[i])
                since[i], clean[i] = 0, True
        last = g
    assert len(intervals) > 8
    assert all(100 <= n <= 200 for n in intervals), sorted(intervals)
    assert max(intervals) - min(intervals) > 30  # drawn per goal, not one fixed period


def test_set_goals_holds_commands_across_switches_and_resets():
    env = sb.make("h1_walking", num_envs=3, seed=1, threads=1, episode_s=2.0, **QUIET)
    cmd = np.array([[0.0, 0.0, 0.0], [1.2, -0.3, 0.5], [-0.4, 0.4, -1.0]], np.float32)
    env.set_goals(cmd)
    obs, _ = env.reset()
    np.testing.assert_array_equal(env.goals(), cmd)
    lo = env.obs_layout["goal"]
    for _ in range(250):  # past several 2-s episodes (resets) and goal periods
        obs, _, _, _, _ = env.step(np.zeros((3, 19), np.float32))
        np.testing.assert_array_equal(env.goals(), cmd)
    # The policy sees (2·vx, 2·vy, ωz), as the goal encoding (policy.json's `goal`) says.
    assert env.goal_encoding["goal_scale"] == [2.0, 2.0, 1.0] and "body frame" in env.goal_encoding["meaning"]
    np.testing.assert_allclose(obs[:, lo], cmd * np.array(env.goal_encoding["goal_scale"], np.float32))
    env.release_goals()
    for _ in range(101):  # one more episode: sampling again
        env.step(np.zeros((3, 19), np.float32))
    assert not np.array_equal(env.goals(), cmd)


def test_set_goals_refuses_bad_input_and_keeps_the_old_goals():
    env = sb.make("h1_reaching", num_envs=2, seed=0, threads=1)
    before = env.goals()
    with pytest.raises(ValueError, match=r"shape \(2, 6\)"):
        env.set_goals(np.zeros((2, 3)))
    bad = before.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        env.set_goals(bad)
    np.testing.assert_array_equal(env.goals(), before)
    task = sb.make("far_reach", num_envs=1, seed=0, threads=1)
    with pytest.raises(ValueError, match="task"):
        task.set_goals(np.zeros((1, 6)))


def test_reaching_targets_can_be_set():
    env = sb.make("h1_reaching", num_envs=1, seed=0, threads=1, **QUIET)
    target = np.array([[0.5, 0.3, 1.3, 0.5, -0.3, 1.3]], np.float32)
    env.set_goals(target)
    env.step(np.zeros((1, 19), np.float32))
    np.testing.assert_array_equal(env.goals(), target)


@pytest.mark.parametrize("order", list(itertools.permutations(["vx_min", "vx_max", "vy_min", "vy_max"])))
def test_overrides_apply_in_any_order(order):
    values = {"vx_min": 1.3, "vx_max": 1.5, "vy_min": 0.6, "vy_max": 0.8}
    env = sb.make("h1_walking", 16, seed=0, threads=1, stand_prob=0.0, **{k: values[k] for k in order})
    g = env.goals()
    assert np.all((g[:, 0] >= 1.3) & (g[:, 0] <= 1.5) & (g[:, 1] >= 0.6) & (g[:, 1] <= 0.8))


def test_inconsistent_ranges_are_refused_whatever_the_order():
    for order in itertools.permutations(["vx_min", "vx_max"]):
        values = {"vx_min": 1.5, "vx_max": 1.3}
        with pytest.raises(ValueError, match="vx_min .* must be ≤ vx_max"):
            sb.make("h1_walking", 1, seed=0, **{k: values[k] for k in order})


def test_walking_starts_at_any_heading_and_other_envs_at_zero():
    # Walking's commands are body-frame, so it is trained from every heading (the yaw it
    # observes must not matter); squatting, stepping and the tasks start at yaw 0.
    yaw = sb.make("h1_walking", num_envs=400, seed=1, threads=2).state()["rpy"][:, 2]
    assert yaw.min() < -3.0 and yaw.max() > 3.0 and abs(yaw.mean()) < 0.3
    assert np.all(np.abs(sb.make("h1_stepping", num_envs=50, seed=1, threads=2).state()["rpy"][:, 2]) < 1e-3)
    assert np.all(
        np.abs(sb.make("h1_walking", num_envs=50, seed=1, threads=2, init_yaw_max=0).state()["rpy"][:, 2]) < 1e-3
    )
    with pytest.raises(ValueError, match="init_yaw_max"):
        sb.make("h1_walking", num_envs=1, init_yaw_max=4.0)


def _gait_reference_run(goals):
    """Two robots held at `goals`, zero actions, 20 steps: per step the gait phase φ, the joint angles
    and what the critic sees of q − q_ref (its last 19 privileged values)."""
    env = sb.make("h1_walking", num_envs=2, seed=0, threads=1, **QUIET)
    env.set_goals(np.array(goals, np.float32))
    env.reset()
    clock = env.obs_layout["clock"]
    steps = []
    for _ in range(20):
        obs, priv, _, _, _ = env.step(np.zeros((2, 19), np.float32))
        sin, cos = obs[0, clock]
        steps.append((np.arctan2(sin, cos), env.state()["q"].copy(), priv[:, -19:].copy()))
    return steps


def test_the_gait_reference_swings_the_hip_yaws_with_the_turn_command():
    # The hip yaws' reference is ∓0.3·ωz·sin φ (left, right), zero without a turn command.
    swings = []
    for phase, q, q_minus_ref in _gait_reference_run([[0.0, 0.0, 1.0], [0.5, 0.0, 0.0]]):
        np.testing.assert_allclose(q_minus_ref[0, 0], q[0, 0] + 0.3 * np.sin(phase), atol=1e-5)
        np.testing.assert_allclose(q_minus_ref[0, 5], q[0, 5] - 0.3 * np.sin(phase), atol=1e-5)
        np.testing.assert_allclose(q_minus_ref[1, [0, 5]], q[1, [0, 5]], atol=1e-5)
        swings.append(abs(np.sin(phase)))
    assert max(swings) > 0.9  # the phase went through a full swing


def test_the_gait_reference_rolls_the_hips_with_the_side_step_command():
    # The hip rolls' reference is ±0.2·vy·cos(φ + π/4) (left, right) around the default pose, zero
    # without a lateral command (the probe behind it: research/bench/walking_turn_probe.py --joint hip_roll).
    swings = []
    for phase, q, q_minus_ref in _gait_reference_run([[0.0, 0.5, 0.0], [0.5, 0.0, 0.0]]):
        default = q[1] - q_minus_ref[1]  # no lateral command: the reference is the default pose there
        side = 0.2 * 0.5 * np.cos(phase + np.pi / 4)
        np.testing.assert_allclose(q_minus_ref[0, 1], q[0, 1] - default[1] - side, atol=1e-5)
        np.testing.assert_allclose(q_minus_ref[0, 6], q[0, 6] - default[6] + side, atol=1e-5)
        swings.append(abs(side))
    assert max(swings) > 0.09  # the phase went through a full swing


def test_walking_starts_from_random_upper_body_postures():
    """Half the walking episodes start with torso and arms in a reaching-like posture (so walking can
    take over from reaching); the others, and every other env, from the default posture."""
    default = np.asarray(sb.make("h1_walking", num_envs=1, init_q_noise=0, init_upper_body_prob=0).state()["q"][0])
    env = sb.make("h1_walking", num_envs=64, seed=1, init_q_noise=0, threads=1)
    env.reset()
    q = env.state()["q"]
    moved = np.abs(q[:, 10:] - default[10:]).max(axis=1) > 1e-4
    assert 20 <= moved.sum() <= 44, moved.sum()  # about half of 64
    assert np.abs(q[:, :10] - default[:10]).max() < 1e-4  # legs untouched
    assert q[moved, 11].min() >= -1.6 - 1e-5 and q[moved, 14].max() <= 1.6 + 1e-5
    # Mirrored ranges: left roll/yaw outwards positive, right negative.
    assert q[moved, 12].max() > 0.3 and q[moved, 16].min() < -0.3
    reach = sb.make("h1_reaching", num_envs=16, seed=1, init_q_noise=0, threads=1)
    reach.reset()
    assert np.abs(reach.state()["q"][:, 10:] - default[10:]).max() < 1e-4
    with pytest.raises(ValueError, match="init_upper_body_prob"):
        sb.make("h1_walking", num_envs=1, init_upper_body_prob=1.5)


def test_reaching_starts_half_its_episodes_as_walking_hands_over():
    """Half the reaching episodes start in a walking stance (feet turned out, knees bent) with the
    base still moving, as the tasks hand over from walking; the others, and walking, standing still."""
    default = np.asarray(sb.make("h1_reaching", num_envs=1, init_q_noise=0, init_walking_prob=0).state()["q"][0])
    env = sb.make("h1_reaching", num_envs=64, seed=2, init_q_noise=0, threads=1)
    env.reset()
    s = env.state()
    legs = s["q"][:, :10] - default[:10]
    moved = np.abs(legs).max(axis=1) > 1e-4
    assert 20 <= moved.sum() <= 44, moved.sum()  # about half of 64
    assert legs[moved, 0].min() >= -1e-5 and legs[moved, 0].max() > 0.3  # left hip yaw turned out
    assert legs[moved, 5].max() <= 1e-5 and legs[moved, 5].min() < -0.3  # right, mirrored
    assert np.abs(s["q"][:, 10:] - default[10:]).max() < 1e-4  # upper body untouched
    speed = np.linalg.norm(s["base_lin_vel_world"][:, :2], axis=1)
    assert speed[~moved].max() < 1e-6 and 0.2 < speed[moved].max() <= 0.4 + 1e-4
    assert tuple(sb.env_spec("h1_reaching")["goal_period_s"]) == (1.0, 4.0)  # targets held up to 4 s
    walk = sb.make("h1_walking", num_envs=16, seed=2, init_q_noise=0, threads=1)
    walk.reset()
    assert np.abs(walk.state()["q"][:, :10] - default[:10]).max() < 1e-4
    with pytest.raises(ValueError, match="init_walking_prob"):
        sb.make("h1_reaching", num_envs=1, init_walking_prob=-0.1)


def test_arm_motion_drives_torso_and_arms_and_ignores_the_policys():
    """With `arm_motion_prob=1` the env moves torso and arms between reaching-like postures on its
    own: what the policy asks of those joints changes nothing, what it asks of the legs does, and
    the arms do travel. Off (the default), the policy's arm actions move the arms."""

    def arm_path(arm_action, leg_action=0.0, **cfg):
        env = sb.make(
            "h1_walking", num_envs=2, seed=4, threads=1, obs_noise=False, action_delay=False, action_noise=0, **cfg
        )
        env.reset()
        a = np.zeros((2, 19), np.float32)
        a[:, 10:] = arm_action
        a[:, :10] = leg_action
        path = []
        for _ in range(50):
            env.step(a)
            path.append(env.state()["q"].copy())
        return np.array(path)

    still, waving = arm_path(0.0, arm_motion_prob=1), arm_path(2.0, arm_motion_prob=1)
    np.testing.assert_allclose(still[:, :, 10:], waving[:, :, 10:], atol=1e-6)
    assert np.abs(still[:, :, 11:] - still[0, :, 11:]).max() > 0.2  # the arms travel
    assert np.abs(arm_path(0.0, 0.3, arm_motion_prob=1)[:, :, :10] - still[:, :, :10]).max() > 1e-3
    assert np.abs(arm_path(0.0)[:, :, 10:] - arm_path(2.0)[:, :, 10:]).max() > 0.1
    with pytest.raises(ValueError, match="arm_motion_prob"):
        sb.make("h1_walking", num_envs=1, arm_motion_prob=-0.1)


def test_arm_motion_episodes_do_not_end_on_contacts_the_moved_arms_make_with_the_robot():
    """The env moves the arms, so an elbow it drives into the torso is not the policy's fall: an
    arm-motion episode ends on contacts with the ground (or an object), never while upright."""
    env = sb.make(
        "h1_walking",
        num_envs=48,
        seed=5,
        threads=1,
        arm_motion_prob=1,
        init_upper_body_prob=0,
        push_interval_s=0,
        obs_noise=False,
    )
    env.reset()
    z_before, upright_ends = env.state()["base_pos"][:, 2].copy(), 0
    for _ in range(100):  # 2 s: the legs hold their default pose, the arms travel
        _, _, _, done, info = env.step(np.zeros((48, 19), np.float32))
        early = done.astype(bool) & ~info["time_outs"].astype(bool)
        upright_ends += int((early & (z_before > 0.85)).sum())
        z_before = env.state()["base_pos"][:, 2].copy()
    assert upright_ends == 0

"""Episodes run in the mirror (skillblender/mirror.py, crates/sb-blend/src/mirror.rs)."""

import numpy as np
import pytest
import skillblender as sb
from skillblender.mirror import MirroredEpisodes


def test_every_push_reads_as_one_to_the_right_and_the_robot_gets_the_mirrored_action():
    raw = sb.make("box_push", 12, seed=2, threads=1)
    env = MirroredEpisodes(sb.make("box_push", 12, seed=2, threads=1), "left_pushes")
    raw.reset()
    obs, _ = env.reset()
    left = raw.obs[:, 1] < 0  # cube − goal y: the goal lies to the left
    assert 0 < left.sum() < 12, "the draw holds pushes both ways"
    assert np.array_equal(env.mirrored, left)
    assert (obs[:, 1] >= 0).all(), "seen in the mirror, every push goes to the right"
    assert np.array_equal(obs[~left], raw.obs[~left]) and np.array_equal(obs[left, 1], -raw.obs[left, 1])
    # Same seed, same world: the wrapped env steps the robot with the mirror image of the actions
    # given for the mirrored envs.
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = rng.uniform(-0.5, 0.5, (12, 19)).astype(np.float32)
        world = a.copy()
        world[left] = sb._native.H1_MIRROR_SIGN * a[left][:, sb._native.H1_MIRROR_PERM]
        raw.step(world)
        env.step(a)
        assert np.array_equal(env.env.obs, raw.obs)
    assert np.array_equal(env.mirrored, left), "an episode keeps its decision"


def test_a_mirror_refuses_other_tasks_and_unknown_rules():
    with pytest.raises(ValueError, match="applies to box_push"):
        MirroredEpisodes(sb.make("far_reach", 2, seed=0, threads=1), "left_pushes")
    with pytest.raises(ValueError, match="unknown mirror"):
        MirroredEpisodes(sb.make("box_push", 2, seed=0, threads=1), "right_pushes")
    m = sb._native.EpisodeMirror("box_push", "left_pushes")
    with pytest.raises(ValueError, match="columns"):
        m.observe(np.zeros((2, 5), np.float32))


def test_a_blender_continues_only_in_the_world_it_was_trained_in(tmp_path, capsys):
    import json

    from skillblender.distill import main as distill_main
    from skillblender.onnx_export import export_onnx
    from skillblender.train import main as train_main

    bc = tmp_path / "bc"  # BoxPush distils in the mirror by default (configs.TASK_SETTINGS)
    distill_main(
        [
            "box_push",
            "--out",
            str(bc),
            "--rounds",
            "1",
            "--steps",
            "5",
            "--num-envs",
            "2",
            "--threads",
            "1",
            "--epochs",
            "1",
        ]
    )
    blender = bc / "policy"
    assert json.loads((blender / "policy.json").read_text())["blend"]["mirror"] == "left_pushes"
    args = [
        "task",
        "box_push",
        "--init-from",
        str(blender),
        "--skills-dir",
        str(blender / "skills"),
        "--iterations",
        "1",
        "--num-envs",
        "4",
        "--threads",
        "1",
        "--torch-threads",
        "1",
    ]
    with pytest.raises(SystemExit) as e:
        train_main([*args, "--out", str(tmp_path / "plain"), "--set", "mirror=none"])
    assert e.value.code != 0 and "mirror" in capsys.readouterr().err
    assert not (tmp_path / "plain" / "checkpoint.pt").exists()
    train_main([*args, "--out", str(tmp_path / "mirrored")])
    assert (
        json.loads((tmp_path / "mirrored" / "policy" / "policy.json").read_text())["blend"]["mirror"] == "left_pushes"
    )
    # One ONNX graph keeps no per-rollout decision: such a blender is refused, nothing written.
    with pytest.raises(ValueError, match="mirror"):
        export_onnx(blender, tmp_path / "b.onnx")
    assert not (tmp_path / "b.onnx").exists()


def test_the_script_labels_a_mirrored_episode_as_it_runs_it_from_its_first_step():
    """Distillation and in-task training label the states of a blender that runs in the mirror with
    `script_labels`: the script is given the world's observation (whose gait clock tells the first
    step) and its outputs come back in the frame it saw. Given the mirrored observation instead,
    it never sees a mirrored episode start: no side-step."""
    from skillblender.mirror import script_labels
    from skillblender.paths import policies_dir

    env = MirroredEpisodes(sb.make("box_push", 16, seed=3, threads=1), "left_pushes")
    env.reset()
    ours, world, before = (sb._native.ScriptedBlender("box_push", str(policies_dir())) for _ in range(3))
    m = env.mirrored
    assert m.any() and (~m).any()
    perm = sb._native.H1_MIRROR_PERM
    for step in range(3):
        actions, w, g = script_labels(ours, env)
        _, w_world, g_world = world.act(np.ascontiguousarray(env.world_obs))
        np.testing.assert_array_equal(w[~m], w_world[~m])
        np.testing.assert_array_equal(g[~m], g_world[~m])
        np.testing.assert_allclose(w[m], w_world[m][:, :, perm])  # the joints swap sides
        np.testing.assert_allclose(g[m, :3], g_world[m, :3] * np.array([1, -1, -1]))  # vy and ωz flip
        if step == 0:
            side_step = m & (w[:, 0] > 0.5).all(axis=1)  # every joint on walking: a side-step first
            assert side_step.any(), "the draw holds mirrored episodes that start with a side-step"
            _, w_before, _ = before.act(np.ascontiguousarray(env.obs))
            assert (w_before[side_step, 1] > 0.5).all(), "the old labels pushed at once"
        env.step(actions)

"""A blender that reads its own previous output (skillblender/feedback.py,
crates/sb-blend/src/feedback.rs)."""
import json

import numpy as np
import pytest
import skillblender as sb
from skillblender import _native
from skillblender.blend import Skill, blend
from skillblender.distill import main as distill_main
from skillblender.export import load_policy
from skillblender.feedback import BlenderFeedback
from skillblender.mirror import MirroredEpisodes


def test_the_observation_ends_with_the_last_output_and_a_new_episode_starts_from_zero():
    env = BlenderFeedback(sb.make("box_push", 3, seed=0, threads=1), subgoal_dim=9, skills=2)
    obs, _ = env.reset()
    d = env.task_obs_dim
    assert obs.shape == (3, d + 9 + 38) and env.obs_layout["feedback"] == slice(d, d + 47)
    assert not obs[:, d:].any()
    w, g = np.full((3, 2, 19), 0.25, np.float32), np.arange(27, dtype=np.float32).reshape(3, 9)
    env.remember(w, g)
    obs, *_ = env.step(np.zeros((3, 19), np.float32))
    np.testing.assert_array_equal(obs[:, d:d + 9], g)
    np.testing.assert_array_equal(obs[:, d + 9:], w.reshape(3, -1))
    np.testing.assert_array_equal(obs[:, :d], env.env.obs)
    env.episode_lengths = np.array([0, 10**6, 0])  # env 1 times out at its next step
    env.remember(w, g)
    obs, _, _, dones, _ = env.step(np.zeros((3, 19), np.float32))
    assert dones.astype(bool).tolist() == [False, True, False]
    assert not obs[1, d:].any() and obs[0, d:].any()
    with pytest.raises(ValueError, match="expected 9 and 38"):
        env.remember(np.zeros((3, 2, 18)), g)


def test_rust_inference_reads_the_same_feedback_as_training(tmp_path):
    """sb-eval's Rust blender (episode starts told by the gait clock) and the training wrapper
    (told by the env's done flags) give the same actions over two episodes, mirror included."""
    out = tmp_path / "bc"
    assert distill_main(["box_push", "--out", str(out), "--rounds", "2", "--steps", "30", "--num-envs", "6",
                         "--threads", "1", "--epochs", "2", "--feedback"]) == 0
    meta = json.loads((out / "policy" / "policy.json").read_text())
    assert meta["blend"]["feedback"] is True and meta["blend"]["mirror"] == "left_pushes"
    net = load_policy(out / "policy")
    skills = [Skill(load_policy(out / "policy" / s["dir"]), s["goal_dim"], s["low"], s["high"])
              for s in meta["blend"]["skills"]]
    for s in skills:
        s.obs_dim = s.policy.obs_dim
    rust = _native.BlendedPolicy(str(out / "policy"))
    env = BlenderFeedback(MirroredEpisodes(sb.make("box_push", 6, seed=1, threads=1), "left_pushes"), 9, 2)
    obs, _ = env.reset()
    world = env.env.env  # the unwrapped env: what sb-eval's blender is given
    assert rust.obs_dim == world.num_obs == env.task_obs_dim
    resets = 0
    for t in range(80):
        if t in (30, 55):  # half the envs time out at the next step: new episodes, mirrored or not
            env.episode_lengths = np.where(np.arange(6) % 2 == t % 2, 10**6, env.episode_lengths)
        ours, w, g = blend(net(obs), obs[:, :env.task_obs_dim], 9, skills, 19)
        theirs, *_ = rust.act(np.ascontiguousarray(world.obs))
        np.testing.assert_allclose(theirs, env.env.mirror.restore(np.ascontiguousarray(ours)), atol=2e-4)
        env.remember(w, g)
        obs, _, _, dones, _ = env.step(ours)
        resets += int(dones.sum())
    assert resets >= 6 and env.env.mirrored.any() and not env.env.mirrored.all()


def test_ppo_and_onnx_refuse_a_blender_with_feedback_and_render_runs_it_in_rust(tmp_path, capsys):
    from skillblender.onnx_export import export_onnx
    from skillblender.render import torch_policy
    from skillblender.train import main as train_main

    out = tmp_path / "bc"
    distill_main(["box_push", "--out", str(out), "--rounds", "1", "--steps", "5", "--num-envs", "2", "--threads", "1",
                  "--epochs", "1", "--feedback", "--mirror", "none"])  # feedback the one reason to refuse
    for extra in (["--init-from", str(out / "policy")], ["--set", "feedback=true"]):
        with pytest.raises(SystemExit) as e:
            train_main(["task", "box_push", "--out", str(tmp_path / "ppo"), "--iterations", "1", "--num-envs", "2",
                        "--threads", "1", *extra])
        assert e.value.code != 0 and "feedback" in capsys.readouterr().err
        assert not (tmp_path / "ppo" / "checkpoint.pt").exists()
    with pytest.raises(ValueError, match="feedback"):
        export_onnx(out / "policy", tmp_path / "b.onnx")
    assert not (tmp_path / "b.onnx").exists()
    act = torch_policy(out / "policy")  # sb-render's policy: Rust inference, which keeps the feedback
    env = sb.make("box_push", 2, seed=0, threads=1)
    obs, _ = env.reset()
    assert act(obs).shape == (2, 19)
    broken = tmp_path / "broken"  # a corrupt sidecar gets a one-line error, not a traceback
    broken.mkdir()
    (broken / "policy.json").write_text("{not json")
    with pytest.raises(SystemExit) as e:
        train_main(["task", "box_push", "--out", str(tmp_path / "ppo2"), "--init-from", str(broken), "--iterations", "1"])
    assert e.value.code != 0 and "not a policy sidecar" in capsys.readouterr().err

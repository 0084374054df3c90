"""A blender that remembers its episode (skillblender/memory.py, crates/sb-blend/src/memory.rs)
and one whose subgoal is gated (skillblender.blend.apply_gate, crates/sb-blend/src/gate.rs)."""

import json

import numpy as np
import pytest
import skillblender as sb
import torch
from skillblender import _native
from skillblender.blend import Skill, apply_gate, blend, gate_dim
from skillblender.distill import main as distill_main
from skillblender.export import load_policy
from skillblender.memory import EpisodeMemory
from skillblender.mirror import MirroredEpisodes


def test_the_observation_ends_with_the_episodes_first_goal_and_its_time():
    env = EpisodeMemory(sb.make("box_push", 3, seed=0, threads=1), horizon_s=0.1)  # 5 policy steps
    obs, _ = env.reset()
    d, goal = env.task_obs_dim, env.obs_layout["goal"]
    assert obs.shape == (3, d + 10) and env.obs_layout["memory"] == slice(d, d + 10)
    first = obs[:, goal].copy()
    np.testing.assert_array_equal(obs[:, d : d + 9], first)
    assert not obs[:, -1].any()
    for t in range(1, 8):
        obs, *_ = env.step(np.zeros((3, 19), np.float32))
        np.testing.assert_allclose(obs[:, -1], min(t, 5) / 5)
    assert np.abs(obs[:, goal] - first).max() > 1e-4, "the goal block moved on"
    np.testing.assert_array_equal(obs[:, d : d + 9], first)  # the memory did not
    np.testing.assert_array_equal(obs[:, :d], env.env.obs)
    env.episode_lengths = np.array([0, 10**6, 0])  # env 1 times out at its next step
    obs, _, _, dones, _ = env.step(np.zeros((3, 19), np.float32))
    assert dones.astype(bool).tolist() == [False, True, False]
    np.testing.assert_array_equal(obs[1, d : d + 9], obs[1, goal])
    assert obs[1, -1] == 0 and obs[0, -1] == 1
    with pytest.raises(ValueError, match="gait clock"):
        EpisodeMemory(sb.make("h1_reaching", 1, threads=1))
    with pytest.raises(ValueError, match="positive"):
        EpisodeMemory(sb.make("box_push", 1, threads=1), horizon_s=0)


def test_the_gate_adds_the_softmax_mix_of_candidates_to_its_skills_subgoal_only():
    skills = [("walk", 1), ("reach", 2)]
    gate = {"skill": "reach", "modes": 2}
    assert gate_dim(skills, gate) == 6 and gate_dim(skills, None) == 0
    # [walk | reach (2) | 2 logits (scalar weighting)], then 2 candidates of 2, then the gate's logits
    net = torch.tensor([[0.5, 1.0, 2.0, 7.0, 8.0, 10.0, 20.0, 30.0, 40.0, float(np.log(3.0)), 0.0]])
    out, logits = apply_gate(net, skills, gate)
    torch.testing.assert_close(out, torch.tensor([[0.5, 1.0 + 7.5 + 7.5, 2.0 + 15.0 + 10.0, 7.0, 8.0]]))
    torch.testing.assert_close(logits, net[:, -2:])
    with pytest.raises(ValueError, match="not run"):
        gate_dim(skills, {"skill": "run", "modes": 2})
    with pytest.raises(ValueError, match="2 modes"):
        gate_dim(skills, {"skill": "reach", "modes": 1})


def test_rust_inference_reads_the_same_memory_and_gates_as_training(tmp_path):
    """sb-eval's Rust blender (episode starts told by the gait clock) and the training side (the
    wrapper's done flags, torch's gate) give the same actions over two episodes, mirror included."""
    out = tmp_path / "bc"
    assert (
        distill_main(
            [
                "box_push",
                "--out",
                str(out),
                "--rounds",
                "2",
                "--steps",
                "30",
                "--num-envs",
                "6",
                "--threads",
                "1",
                "--epochs",
                "2",
                "--memory",
                "--memory-horizon",
                "0.5",
                "--gate",
                "--goal-passthrough",
            ]
        )
        == 0
    )
    meta = json.loads((out / "policy" / "policy.json").read_text())
    blend_meta = meta["blend"]
    assert blend_meta["memory"] == {"horizon_s": 0.5} and blend_meta["mirror"] == "left_pushes"
    assert blend_meta["gate"] == {"skill": "h1_reaching", "modes": _native.ScriptedBlender.push_mode_count}
    net = load_policy(out / "policy")
    skills = [
        Skill(load_policy(out / "policy" / s["dir"]), s["goal_dim"], s["low"], s["high"]) for s in blend_meta["skills"]
    ]
    for s in skills:
        s.obs_dim = s.policy.obs_dim
    goal_dims = [(s["name"], s["goal_dim"]) for s in blend_meta["skills"]]
    rust = _native.BlendedPolicy(str(out / "policy"))
    env = EpisodeMemory(MirroredEpisodes(sb.make("box_push", 6, seed=1, threads=1), "left_pushes"), 0.5)
    obs, _ = env.reset()
    world = env.env.env  # the unwrapped env: what sb-eval's blender is given
    assert rust.obs_dim == world.num_obs == env.task_obs_dim
    resets, gates = 0, []
    for t in range(80):
        if t in (30, 55):  # half the envs time out at the next step: new episodes, mirrored or not
            env.episode_lengths = np.where(np.arange(6) % 2 == t % 2, 10**6, env.episode_lengths)
        y, logits = apply_gate(torch.from_numpy(net(obs)), goal_dims, blend_meta["gate"])
        gates.append(logits.argmax(1).numpy())
        ours, _, _ = blend(y.numpy(), obs[:, : env.task_obs_dim], 9, skills, 19)
        theirs, *_ = rust.act(np.ascontiguousarray(world.obs))
        np.testing.assert_allclose(theirs, env.env.mirror.restore(np.ascontiguousarray(ours)), atol=2e-4)
        obs, _, _, dones, _ = env.step(ours)
        resets += int(dones.sum())
    assert resets >= 6 and env.env.mirrored.any() and not env.env.mirrored.all()


def test_a_gated_blender_needs_its_scripts_modes_ppo_starts_from_it_as_exported_and_onnx_refuses_it(tmp_path, capsys):
    from skillblender.onnx_export import export_onnx
    from skillblender.train import main as train_main

    out = tmp_path / "bc"
    assert (
        distill_main(
            [
                "box_push",
                "--out",
                str(out),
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
                "--save-data",
            ]
        )
        == 0
    )  # no modes in its data
    with pytest.raises(SystemExit, match="gather with --gate"):
        distill_main(
            [
                "box_push",
                "--out",
                str(tmp_path / "fit"),
                "--from-data",
                str(out / "data.npz"),
                "--polish-epochs",
                "1",
                "--gate",
                "--threads",
                "1",
            ]
        )
    with pytest.raises(SystemExit, match="no gated subgoal"):
        distill_main(["far_reach", "--out", str(tmp_path / "fr"), "--gate", "--threads", "1"])
    with pytest.raises(SystemExit, match="give --memory"):
        distill_main(["box_push", "--out", str(tmp_path / "fr"), "--memory-horizon", "1", "--threads", "1"])
    gated = tmp_path / "gated"
    assert (
        distill_main(
            [
                "box_push",
                "--out",
                str(gated),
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
                "--gate",
                "--memory",
                "--hidden-dims",
                "32,32",
                "--mirror",
                "none",
            ]
        )
        == 0
    )  # without the mirror, which ONNX refuses first
    # PPO from it: the run rebuilds the memory and the gate from policy.json; with the actor frozen
    # for the whole run (critic warm-up, its normaliser too), its export acts exactly as the
    # blender it started from.
    ppo = tmp_path / "ppo"
    train_main(
        [
            "task",
            "box_push",
            "--out",
            str(ppo),
            "--iterations",
            "2",
            "--num-envs",
            "2",
            "--threads",
            "1",
            "--init-from",
            str(gated / "policy"),
            "--critic-warmup",
            "2",
            "--set",
            "actor.hidden_dims=[32,32]",
            "--set",
            "mirror=none",
        ]
    )
    meta = json.loads((ppo / "policy" / "policy.json").read_text())["blend"]
    assert meta["memory"] == {"horizon_s": 2.5} and meta["gate"]["skill"] == "h1_reaching"
    env = sb.make("box_push", 3, seed=4, threads=1)
    obs, _ = env.reset()
    before, after = (_native.BlendedPolicy(str(d / "policy")) for d in (gated, ppo))
    for _ in range(3):
        a = before.act(np.ascontiguousarray(env.obs))[0]
        np.testing.assert_array_equal(a, after.act(np.ascontiguousarray(env.obs))[0])
        env.step(a)
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:  # its env blends the outputs without the gate
        train_main(
            [
                "task",
                "box_push",
                "--out",
                str(tmp_path / "ppo2"),
                "--iterations",
                "1",
                "--num-envs",
                "2",
                "--threads",
                "1",
                "--init-from",
                str(gated / "policy"),
                "--set",
                "actor.hidden_dims=[32,32]",
                "--set",
                "mirror=none",
                "--set",
                "actor.class_name=skillblender.hierarchical:BlenderOutputModel",
            ]
        )
    assert e.value.code != 0 and "BlendedModel" in capsys.readouterr().err
    with pytest.raises(ValueError, match="memory"):
        export_onnx(gated / "policy", tmp_path / "b.onnx")
    broken = json.loads((gated / "policy" / "policy.json").read_text())  # a gate over a skill it does not blend
    broken["blend"]["gate"]["skill"] = "h1_squatting"
    (gated / "policy" / "policy.json").write_text(json.dumps(broken))
    with pytest.raises(Exception, match="not blended"):
        _native.BlendedPolicy(str(gated / "policy"))


def test_ppos_actor_over_a_blender_with_memory_and_a_gate_acts_as_its_export(tmp_path):
    """The torch actor PPO trains (`BlendedModel`, warm-started from the export) gives the actions
    sb-eval's Rust blender gives: its skills read the task observation's tails, not the memory
    after it (they read the memory, and the robot fell within 12 steps, before this was fixed)."""
    import torch
    from skillblender.build import build, warm_start
    from skillblender.configs import train_config

    gated = tmp_path / "gated"
    assert (
        distill_main(
            [
                "box_push",
                "--out",
                str(gated),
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
                "--gate",
                "--memory",
                "--hidden-dims",
                "32,32",
                "--mirror",
                "none",
            ]
        )
        == 0
    )
    from skillblender.configs import joint_noise

    cfg = joint_noise(train_config("box_push"))
    cfg.update(num_envs=3, memory={"horizon_s": 2.5})
    cfg.pop("mirror", None)
    cfg["actor"].update(
        hidden_dims=[32, 32], gate=dict(json.loads((gated / "policy" / "policy.json").read_text())["blend"]["gate"])
    )
    env, rsl_env, runner = build("box_push", cfg, 0, 1, gated / "policy" / "skills", run_dir=tmp_path / "run")
    warm_start(runner.alg.actor, gated / "policy", env)
    rust = _native.BlendedPolicy(str(gated / "policy"))
    obs = rsl_env.get_observations()
    for _ in range(5):
        with torch.no_grad():
            ours = runner.alg.actor(obs)
        theirs = rust.act(np.ascontiguousarray(env.env.obs))[0]
        np.testing.assert_allclose(ours.numpy(), theirs, atol=2e-4)
        obs, *_ = rsl_env.step(ours)

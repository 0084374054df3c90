"""A skill trained inside a task's scripted blend (skillblender/in_task.py, `sb-train --in-task`)."""

import json
import shutil

import numpy as np
import pytest
import skillblender as sb
import torch
from skillblender import _native
from skillblender.export import load_policy
from skillblender.in_task import SkillInTaskEnv, task_env_for_script
from skillblender.paths import policies_dir
from skillblender.train import main as sb_train

SKILLS = policies_dir() / "box_push" / "skills"  # the skills BoxPush's script blends


def test_the_frozen_skill_s_own_actions_reproduce_the_script():
    env = task_env_for_script(sb.make("box_push", 8, seed=3, threads=1))
    in_task = SkillInTaskEnv(env, "h1_reaching", SKILLS)
    shadow = _native.ScriptedBlender("box_push", str(SKILLS))  # the same script, run alongside
    reaching = in_task.skills[in_task.k].policy
    mirrored = False
    for _ in range(150):  # past the first episode's end (125 steps): the script restarts with it
        expected, _, _ = shadow.act(np.ascontiguousarray(env.world_obs), frame="seen")
        with torch.no_grad():
            actions = reaching(in_task.get_observations()["policy"])
        np.testing.assert_allclose(in_task.blend(actions).numpy(), expected, atol=1e-5)
        mirrored |= env.mirrored.any()
        in_task.step(actions)
    assert mirrored  # some episodes ran in the script's mirror
    # The trained skill's actions act where the script puts weight on it, and nowhere else.
    w = in_task.weights[:, in_task.k]
    delta = in_task.blend(torch.ones(8, 19)) - in_task.blend(torch.zeros(8, 19))
    np.testing.assert_allclose(delta.numpy(), w.numpy(), atol=1e-6)


def test_a_blender_driver_s_frozen_skill_reproduces_the_blender():
    """--task-driver: the shipped blender in the script's place, through sb-eval's inference."""
    blender = policies_dir() / "box_push"
    env = task_env_for_script(sb.make("box_push", 8, seed=3, threads=1))
    in_task = SkillInTaskEnv(env, "h1_reaching", SKILLS, driver=blender)
    shadow = _native.BlendedPolicy(str(blender))  # the same blender, run alongside in the world's frame
    script = _native.ScriptedBlender("box_push", str(SKILLS))  # and the script it imitates
    reaching = in_task.skills[in_task.k].policy
    mirrored, off_script = False, 0.0
    for _ in range(150):  # past the first episode's end: its memory restarts with the next
        world, _, _ = shadow.act(np.ascontiguousarray(env.world_obs))
        scripted, _, _ = script.act(np.ascontiguousarray(env.world_obs))
        with torch.no_grad():
            actions = reaching(in_task.get_observations()["policy"])
        seen = in_task.blend(actions).numpy()  # in the frame the blender saw: restored by the env
        np.testing.assert_allclose(env.mirror.restore(np.ascontiguousarray(seen)), world, atol=1e-5)
        off_script = max(off_script, float(np.abs(world - scripted).max()))
        mirrored |= env.mirrored.any()
        in_task.step(actions)
    assert mirrored
    assert off_script > 1e-2  # the blender's actions, not the script's


def test_a_blender_frame_is_checked():
    with pytest.raises(ValueError, match='frame must be "world" or "seen"'):
        blender = _native.BlendedPolicy(str(policies_dir() / "box_push"))
        blender.act(np.zeros((1, blender.obs_dim), np.float32), "mirror")


def test_episodes_keep_their_start_for_the_script():
    in_task = SkillInTaskEnv(task_env_for_script(sb.make("box_push", 4, seed=0, threads=1)), "h1_reaching", SKILLS)
    before = in_task.episode_length_buf.clone()
    in_task.episode_length_buf = torch.tensor([50, 60, 70, 80])  # rsl-rl's random initial lengths
    assert torch.equal(in_task.episode_length_buf, before)


def test_bad_in_task_flags_are_refused(tmp_path):
    out = str(tmp_path / "x")
    cases = [
        (["--in-task", "box_push"], "needs --task-skills"),
        (["--task-skills", str(SKILLS)], "needs --in-task"),
        (["--in-task", "h1_walking", "--task-skills", str(SKILLS)], "not a task"),
        (["--in-task", "box_push", "--task-skills", str(tmp_path)], "--task-skills"),
        (
            ["--in-task", "box_push", "--task-skills", str(SKILLS), "--legs-on-walking", str(SKILLS / "h1_walking")],
            "pick one",
        ),
        (["--task-driver", str(policies_dir() / "box_push")], "--task-driver needs --in-task"),
        (
            ["--in-task", "box_push", "--task-skills", str(SKILLS), "--task-driver", str(SKILLS / "h1_reaching")],
            "not a blender",
        ),
        (
            ["--in-task", "box_push", "--task-skills", str(SKILLS), "--task-driver", str(policies_dir() / "far_reach")],
            "blends for far_reach, not box_push",
        ),
        (
            ["--in-task", "box_push", "--task-skills", str(SKILLS), "--task-driver", str(tmp_path)],
            "cannot read the blender",
        ),
    ]
    for flags, message in cases:
        with pytest.raises(SystemExit, match=message):
            sb_train(["skill", "h1_reaching", "--out", out, *flags])
    with pytest.raises(SystemExit, match="not h1_squatting"):
        sb_train(["skill", "h1_squatting", "--out", out, "--in-task", "box_push", "--task-skills", str(SKILLS)])


def test_a_run_driven_by_a_blender_keeps_its_copy_and_resumes(tmp_path):
    run, blender = tmp_path / "a", policies_dir() / "box_push"
    common = ["--threads", "1", "--torch-threads", "1", "--num-envs", "8"]
    sb_train(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(run),
            "--iterations",
            "1",
            "--in-task",
            "box_push",
            "--task-skills",
            str(SKILLS),
            "--task-driver",
            str(blender),
            "--init-from",
            str(SKILLS / "h1_reaching"),
            "--env",
            "episode_s=2.5",
            *common,
        ]
    )
    spec = json.loads((run / "config.json").read_text())["train"]["in_task"]
    assert spec == {"task": "box_push", "skills": "task_skills", "driver": "task_driver"}
    for f in ("policy.safetensors", "skills/h1_reaching/policy.safetensors"):
        assert (run / "task_driver" / f).read_bytes() == (blender / f).read_bytes()
    moved = tmp_path / "b"
    shutil.copytree(run, moved)
    shutil.rmtree(run)  # the run carries its driver
    sb_train(["skill", "h1_reaching", "--out", str(moved), "--resume", str(moved), "--iterations", "1", *common[:4]])
    assert load_policy(moved / "policy").meta["env"] == "h1_reaching"


def test_a_resumed_script_run_switches_to_a_blender(tmp_path):
    run, common = tmp_path / "a", ["--threads", "1", "--torch-threads", "1", "--num-envs", "8"]
    sb_train(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(run),
            "--iterations",
            "1",
            "--in-task",
            "box_push",
            "--task-skills",
            str(SKILLS),
            "--init-from",
            str(SKILLS / "h1_reaching"),
            *common,
        ]
    )
    assert "driver" not in json.loads((run / "config.json").read_text())["train"]["in_task"]
    with pytest.raises(SystemExit, match="blends for far_reach"):
        sb_train(
            [
                "skill",
                "h1_reaching",
                "--out",
                str(run),
                "--resume",
                str(run),
                "--iterations",
                "1",
                "--task-driver",
                str(policies_dir() / "far_reach"),
                *common[:4],
            ]
        )
    switch = [
        "skill",
        "h1_reaching",
        "--out",
        str(run),
        "--resume",
        str(run),
        "--iterations",
        "1",
        "--task-driver",
        str(policies_dir() / "box_push"),
        *common[:4],
    ]
    with pytest.raises(SystemExit, match="in_task.driver = null"):
        sb_train(switch)  # a resumed run continues as it was, unless told to change
    sb_train([*switch, "--change"])
    assert json.loads((run / "config.json").read_text())["train"]["in_task"]["driver"] == "task_driver"
    assert (run / "task_driver" / "policy.json").is_file()


def test_an_in_task_run_starts_from_its_skill_resumes_and_exports_a_skill(tmp_path):
    run = tmp_path / "a"
    common = ["--threads", "1", "--torch-threads", "1", "--num-envs", "8"]
    sb_train(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(run),
            "--iterations",
            "2",
            "--in-task",
            "box_push",
            "--task-skills",
            str(SKILLS),
            "--init-from",
            str(SKILLS / "h1_reaching"),
            "--critic-warmup",
            "2",
            "--env",
            "episode_s=2.5",
            *common,
        ]
    )
    spec = json.loads((run / "config.json").read_text())["train"]["in_task"]
    assert spec == {"task": "box_push", "skills": "task_skills"}
    for skill in ("h1_walking", "h1_reaching"):
        assert (run / "task_skills" / skill / "policy.safetensors").read_bytes() == (
            SKILLS / skill / "policy.safetensors"
        ).read_bytes()
    # A reaching policy (the task's env is only where it trained), and after a critic warm-up
    # alone the very actor it started from.
    exported, start = load_policy(run / "policy"), load_policy(SKILLS / "h1_reaching")
    assert exported.meta["env"] == "h1_reaching" and exported.obs_dim == start.obs_dim
    obs = np.random.default_rng(4).normal(size=(16, start.obs_dim)).astype(np.float32)
    np.testing.assert_array_equal(exported(obs), start(obs))
    moved = tmp_path / "b"
    shutil.copytree(run, moved)
    shutil.rmtree(run)  # the run carries its skills
    sb_train(["skill", "h1_reaching", "--out", str(moved), "--resume", str(moved), "--iterations", "1", *common[:4]])
    sb_train(["export", str(moved), "--to", str(tmp_path / "export")])
    trained = load_policy(tmp_path / "export")
    assert not np.array_equal(trained(obs), start(obs))  # the actor trained
    # with the skill's own observation statistics: the task's do not replace them
    np.testing.assert_array_equal(trained.mean, start.mean)
    np.testing.assert_array_equal(trained.std, start.std)

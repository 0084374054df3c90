"""Tasks declared as data (docs/tasks.md, crates/sb-sim/src/envs/declared.rs): no Rust, no rebuild.
The worked example, examples/tasks/shelf_reach.json, is declared, stepped, trained and evaluated."""

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import skillblender as sb
from conftest import zeros

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "tasks" / "shelf_reach.json"
SPEC = json.loads(EXAMPLE.read_text())


def test_the_example_is_a_task_with_its_scene_goal_and_rewards():
    name = sb.declare_task(EXAMPLE)
    assert name == "shelf_reach" and name in sb.list_envs()
    spec = sb.env_spec(name)
    assert spec["kind"] == "task" and spec["declared"] and spec["skills"] == ["h1_walking", "h1_reaching"]
    assert spec["goal_dim"] == 3 and spec["episode_s"] == 8.0
    env = sb.make(name, num_envs=64, seed=2, threads=1)
    obs, _ = env.reset()
    target = env.goals()[:, :3]
    lo, hi = np.array(SPEC["goal"]["lo"]), np.array(SPEC["goal"]["hi"])
    assert np.all((target >= lo - 1e-6) & (target <= hi + 1e-6)), "targets come from the declared box"
    assert target.std(axis=0).min() > 0.03, "drawn, not fixed"
    state = env.state()
    right_wrist = state["link_pos"][:, state["link_names"].index("right_wrist_link")]
    np.testing.assert_allclose(obs[:, :3], right_wrist - target, atol=1e-4)  # the right hand's goal
    _, _, _, _, info = env.step(zeros(env))
    assert set(info["rewards"]) == set(SPEC["rewards"])
    assert sb.declare_task(EXAMPLE) == name, "the same declaration again is a no-op"


def test_a_box_push_like_task_is_one_file():
    """examples/tasks/cube_nudge.json: a dynamic cube on a table, pushed to a goal, as BoxPush but
    declared: the cube rests on the table, the goal block is BoxPush's, the metric the cube's."""
    cube = json.loads((EXAMPLE.parent / "cube_nudge.json").read_text())
    name = sb.declare_task(EXAMPLE.parent / "cube_nudge.json")
    env = sb.make(name, num_envs=16, seed=1, threads=1)
    env.reset()
    g = env.goals()  # [goal xyz | cube xyz | cube velocity], as BoxPush's
    lo, hi = np.array(cube["goal"]["lo"]), np.array(cube["goal"]["hi"])
    assert np.all((g[:, 3:6] >= lo - 1e-6) & (g[:, 3:6] <= hi + 1e-6))
    offset = g[:, :3] - g[:, 3:6]
    assert np.all(
        (offset >= np.array(cube["goal"]["offset_lo"]) - 1e-6) & (offset <= np.array(cube["goal"]["offset_hi"]) + 1e-6)
    )
    for _ in range(25):
        obs, *_ = env.step(zeros(env))
    g = env.goals()
    np.testing.assert_allclose(g[:, 5], 0.94, atol=0.01)  # resting on the table top
    np.testing.assert_allclose(obs[:, :3], g[:, 3:6] - g[:, :3], atol=1e-4)
    with pytest.raises(ValueError, match="one dynamic object"):
        sb.declare_task({**cube, "name": "no_cube", "scene": cube["scene"][:1]})


def _with(**changes):
    d = copy.deepcopy(SPEC)
    d["name"] = "bad_task"
    for path, value in changes.items():
        node, *keys = path.split("__")
        target = d
        for k in [node, *keys][:-1]:
            target = target[k]
        target[[node, *keys][-1]] = value
    return d


BAD = [
    (_with(rewards={"no_such_term": 1.0}), "unknown term"),
    (_with(rewards={}), "at least one term"),
    (_with(goal__hand="both"), "left"),
    (_with(goal__lo=[1.0, 0.0, 0.0], goal__hi=[0.0, 1.0, 1.0]), "lo must be ≤ hi"),
    (_with(episode_s=-1.0), "episode_s"),
    (_with(eval__metric="whenever"), "eval.metric"),
    (_with(skills=["h1_flying"]), "unknown skill"),
    (_with(name="far_reach"), "compiled env"),
    (_with(name="Bad Name"), "lower-case"),
    (_with(goal_period_s=[2.0, 1.0]), "goal_period_s"),
    (_with(goal_passthrough={"skill": "h1_reaching", "goal": [0, 9]}), "goal_passthrough"),
    (_with(scene=[{"name": "s", "shape": {"sphere": -1.0}, "kind": "static", "position": [0, 0, 0]}]), "positive"),
    ({**SPEC, "name": "bad_task", "rewardz": {}}, "unknown field"),
]


@pytest.mark.parametrize("decl,says", BAD, ids=[s for _, s in BAD])
def test_a_bad_declaration_is_one_line_and_registers_nothing(decl, says):
    before = sb.list_envs()
    with pytest.raises(ValueError) as e:
        sb.declare_task(decl)
    assert says in str(e.value) and "\n" not in str(e.value), str(e.value)
    assert str(e.value).startswith("task declaration: ")
    assert sb.list_envs() == before


def test_a_name_declared_twice_differently_is_refused():
    sb.declare_task(EXAMPLE)
    assert sb.declare_task(SPEC) == "shelf_reach", "the file's declaration as a dict is the same declaration"
    other = {**SPEC, "episode_s": 4.0}
    with pytest.raises(ValueError, match="already declared"):
        sb.declare_task(other)


@pytest.mark.slow
def test_the_example_trains_and_evaluates_with_the_command_line_tools(tmp_path):
    """The worked example of docs/tasks.md, end to end, in fresh processes that learn the task from
    SKILLBLENDER_TASKS: sb-train task, then sb-eval on its policy; sb-eval's scripted blender
    refuses it in one line."""
    from test_sb_eval_mcap import sb_eval_binary

    env = {**os.environ, "SKILLBLENDER_TASKS": str(EXAMPLE.parent)}
    run = tmp_path / "run"
    train = [sys.executable, "-m", "skillblender.train", "task", "shelf_reach", "--out", str(run)]
    fast = ["--iterations", "2", "--num-envs", "8", "--threads", "1", "--torch-threads", "1"]
    p = subprocess.run([*train, *fast, "--set", "eval.interval=0"], env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert json.loads((run / "policy" / "policy.json").read_text())["env"] == "shelf_reach"
    out = tmp_path / "m.json"
    cmd = [sb_eval_binary(), "--task", "shelf_reach", "--rollouts", "4", "--seed", "3", "--threads", "1"]
    p = subprocess.run([*cmd, "--policy", str(run / "policy"), "--json", str(out)], env=env, capture_output=True)
    assert p.returncode == 0, p.stderr
    m = json.loads(out.read_text())
    assert m["env"] == "shelf_reach" and m["rollouts"] == 4 and 0.0 < m["accuracy"] < 1.0
    p = subprocess.run([*cmd, "--policy", "scripted"], env=env, capture_output=True, text=True)
    assert p.returncode == 2 and "no script" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    # The run and its exports carry the declaration (task.json): resume, export and evaluation
    # need no SKILLBLENDER_TASKS.
    bare = {k: v for k, v in os.environ.items() if k != "SKILLBLENDER_TASKS"}
    assert json.loads((run / "task.json").read_text()) == SPEC
    resume = [*train, "--resume", str(run), "--iterations", "1", "--threads", "1", "--torch-threads", "1"]
    p = subprocess.run(resume, env=bare, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    shipped = tmp_path / "shipped"
    export = [sys.executable, "-m", "skillblender.train", "export", str(run), "--to", str(shipped)]
    p = subprocess.run(export, env=bare, capture_output=True, text=True)
    assert p.returncode == 0 and (shipped / "task.json").is_file(), p.stderr
    p = subprocess.run([*cmd, "--policy", str(shipped)], env=bare, capture_output=True, text=True)
    assert p.returncode == 0 and "shelf_reach" in p.stdout, p.stderr


def test_a_declared_task_is_a_gymnasium_env():
    gymnasium = pytest.importorskip("gymnasium")
    import skillblender.gym  # noqa: F401  (registers the envs known now)

    name = sb.declare_task(EXAMPLE.parent / "cube_nudge.json")
    env = gymnasium.make(f"skillblender/{name}-v0")
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape and env.action_space.shape == (19,)
    env.close()


RIGHT_HAND = EXAMPLE.parents[1] / "right_hand"


def test_a_declared_skill_is_a_skill_env_that_trains_with_the_skills_settings():
    """examples/right_hand/right_reach.json: `"kind": "skill"`, the right wrist to targets in a box."""
    from skillblender import configs

    decl = json.loads((RIGHT_HAND / "right_reach.json").read_text())
    name = sb.declare_skill(RIGHT_HAND / "right_reach.json")
    spec = sb.env_spec(name)
    assert spec["kind"] == "skill" and spec["declared"] and spec["goal_dim"] == 3
    assert name in configs.SKILLS and name not in configs.TASKS
    env = sb.make(name, num_envs=32, seed=4, threads=1)
    obs, _ = env.reset()
    target = env.goals()
    lo, hi = np.array(decl["goal"]["lo"]), np.array(decl["goal"]["hi"])
    assert np.all((target >= lo - 1e-6) & (target <= hi + 1e-6))
    state = env.state()
    right_wrist = state["link_pos"][:, state["link_names"].index("right_wrist_link")]
    np.testing.assert_allclose(obs[:, :3], right_wrist - target, atol=1e-4)
    reaching, _ = sb.make("h1_reaching", num_envs=1, seed=0, threads=1).reset()
    assert obs.shape[1] == reaching.shape[1] - 6 + 3, "reaching's observation with a one-wrist goal, no gait clock"
    _, _, _, _, info = env.step(zeros(env))
    assert set(info["rewards"]) == set(decl["rewards"])
    # A task blends it once it is declared; a task declaration is not a skill's.
    task = sb.declare_task(RIGHT_HAND / "shelf_reach_right_hand.json")
    assert sb.env_spec(task)["skills"] == ["h1_walking", name]
    before = sb.list_envs()
    with pytest.raises(ValueError, match='"kind": "skill"'):
        sb.declare_skill({**SPEC, "name": "not_a_skill"})
    with pytest.raises(ValueError, match="blends no skills"):
        sb.declare_skill({**decl, "name": "skill_with_skills", "skills": ["h1_walking"]})
    assert sb.list_envs() == before


@pytest.mark.slow
def test_a_declared_skill_trains_and_a_declared_task_blends_it_with_the_command_line_tools(tmp_path):
    """docs/tasks.md's declared skill end to end in fresh processes: sb-train skill on it, sb-eval on
    its policy, sb-train task over it and walking, and sb-eval on that blender with no
    SKILLBLENDER_TASKS (the blender's folder carries both declarations)."""
    from test_sb_eval_mcap import sb_eval_binary

    env = {**os.environ, "SKILLBLENDER_TASKS": str(RIGHT_HAND)}
    bare = {k: v for k, v in os.environ.items() if k != "SKILLBLENDER_TASKS"}
    train = [sys.executable, "-m", "skillblender.train"]
    fast = [
        "--iterations",
        "2",
        "--num-envs",
        "8",
        "--threads",
        "1",
        "--torch-threads",
        "1",
        "--set",
        "eval.interval=0",
    ]
    skill = tmp_path / "skill"
    p = subprocess.run(
        [*train, "skill", "h1_right_reach", "--out", str(skill), *fast], env=env, capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr
    assert (skill / "policy" / "task.json").is_file()
    ev = [sb_eval_binary(), "--rollouts", "2", "--seed", "3", "--threads", "1"]
    p = subprocess.run(
        [*ev, "--skill", "h1_right_reach", "--policy", str(skill / "policy")], env=bare, capture_output=True
    )
    assert p.returncode == 0, p.stderr
    skills = tmp_path / "skills"
    skills.mkdir()
    (skills / "h1_walking").symlink_to(Path(__file__).resolve().parents[1] / "assets" / "policies" / "h1_walking")
    (skills / "h1_right_reach").symlink_to(skill / "policy")
    task = tmp_path / "task"
    cmd = [*train, "task", "shelf_reach_right_hand", "--skills-dir", str(skills), "--out", str(task), *fast]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert (task / "policy" / "skills" / "h1_right_reach" / "task.json").is_file()
    out = tmp_path / "m.json"
    cmd = [*ev, "--task", "shelf_reach_right_hand", "--policy", str(task / "policy"), "--json", str(out)]
    p = subprocess.run(cmd, env=bare, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert json.loads(out.read_text())["env"] == "shelf_reach_right_hand"

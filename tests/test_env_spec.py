"""The Python side reads env facts from the Rust specs (`skillblender.env_spec`), and they agree
with what a built env reports."""

import pytest
import skillblender as sb


@pytest.mark.parametrize("name", sb.list_envs())
def test_spec_agrees_with_the_built_env(name):
    spec = sb.env_spec(name)
    env = sb.make(name, num_envs=1, seed=0, threads=1)
    lo, hi = env.obs_layout["goal"].start, env.obs_layout["goal"].stop
    assert spec["name"] == name and spec["goal_dim"] == hi - lo
    assert spec["policy_dt"] == env.dt and spec["action_scale"] == 0.25
    assert spec["episode_s"] * 50 == pytest.approx(env.max_episode_length, abs=1)
    if spec["kind"] == "task":
        assert spec["skills"] == env.task_skills and all(sb.env_spec(s)["kind"] == "skill" for s in spec["skills"])
    else:
        assert spec["kind"] == "skill" and env.task_skills == []
        low, high = spec["subgoal_clamp"]
        assert low < 0 < high


def test_the_blender_clamps_subgoals_to_the_skill_spec():
    from skillblender.hierarchical import FrozenSkill
    from skillblender.paths import policies_dir

    for name in ("h1_walking", "h1_reaching"):
        s = FrozenSkill(policies_dir() / name).as_blend_skill()
        assert (s.low, s.high) == sb.env_spec(name)["subgoal_clamp"]


def test_unknown_env_is_a_key_error():
    with pytest.raises(KeyError, match="unknown env `nope`"):
        sb.env_spec("nope")

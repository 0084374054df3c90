"""The Rust inference fixture (crates/sb-blend/tests/data) really is what torch computes."""

import json
from pathlib import Path

import numpy as np
import pytest
from mlp_reference import policy_forward

torch = pytest.importorskip("torch")
DATA = Path(__file__).resolve().parents[1] / "crates" / "sb-blend" / "tests" / "data"


def test_fixture_outputs_are_torchs():
    io = json.loads((DATA / "tiny_io.json").read_text())
    got = policy_forward(DATA / "tiny_policy", np.array(io["obs"], np.float32))
    np.testing.assert_allclose(got, np.array(io["actions"], np.float32), atol=1e-6)


def test_blend_fixture_is_what_todays_python_blend_computes():
    """The Rust blender is pinned to blend_io.json; this pins the fixture to the current Python
    `blend()`, so a change on either side that the other lacks fails a test."""
    from skillblender.blend import Skill, blend
    from skillblender.export import load_policy

    io = json.loads((DATA / "blend_io.json").read_text())
    skills = [Skill(load_policy(DATA / s["dir"]), s["goal_dim"], s["low"], s["high"]) for s in io["skills"]]
    task_obs = np.array(io["task_obs"], np.float32)
    for key, per_joint in (("per_joint", True), ("scalar", False)):
        rec = io[key]
        a, w, g = blend(
            np.array(rec["out"], np.float32), task_obs, io["task_goal_dim"], skills, io["num_joints"], per_joint
        )
        np.testing.assert_allclose(a, rec["actions"], atol=1e-5, err_msg=key)
        np.testing.assert_allclose(w, rec["weights"], atol=1e-6, err_msg=key)
        np.testing.assert_allclose(g, rec["subgoals"], atol=1e-6, err_msg=key)


def test_policy_format_is_the_same_in_python_and_rust():
    from skillblender import _native
    from skillblender.export import FORMAT

    assert FORMAT == _native.POLICY_FORMAT


def test_numpy_loader_matches_torch_on_the_fixture():
    from skillblender.export import load_policy

    io = json.loads((DATA / "tiny_io.json").read_text())
    p = load_policy(DATA / "tiny_policy")
    np.testing.assert_allclose(p(np.array(io["obs"], np.float32)), np.array(io["actions"]), atol=1e-5)

"""The scripted blender through the binding (a teacher for learned blenders) and the DAgger
distillation that turns it into a learned blender policy."""
import json
from pathlib import Path

import numpy as np
import pytest
import skillblender as sb
from skillblender import _native
from skillblender.distill import main as distill_main
from skillblender.export import load_policy
from skillblender.paths import policies_dir
from skillblender.train import main as train_main

ROOT = Path(__file__).resolve().parent.parent


def test_scripted_blender_binding_blends_with_per_joint_weights_and_keeps_state_per_row():
    env = sb.make("far_reach", num_envs=4, seed=0, threads=1)
    obs, _ = env.reset()
    a, b = (_native.ScriptedBlender("far_reach", str(policies_dir())) for _ in range(2))
    assert a.skill_names == ["h1_walking", "h1_reaching"] and a.obs_dim == env.num_obs
    for _ in range(30):
        actions, w, g = a.act(obs)
        actions_b, w_b, g_b = b.act(obs)  # same history, same answers: deterministic
        np.testing.assert_array_equal(actions, actions_b)
        assert actions.shape == (4, 19) and w.shape == (4, 2, 19) and g.shape == (4, 9)
        np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-6)
        obs, *_ = env.step(actions)
    # Far targets: walking drives every joint at first.
    assert np.all(w[:, 0] > 0.99)
    with pytest.raises(ValueError, match="columns"):
        a.act(np.zeros((2, 5), np.float32))
    with pytest.raises(ValueError, match="not finite"):
        a.act(np.full((1, a.obs_dim), np.nan, np.float32))
    with pytest.raises(KeyError):
        _native.ScriptedBlender("h1_walking", str(policies_dir()))


def test_distillation_exports_a_blender_that_learned_the_scripts_weights(tmp_path):
    out = tmp_path / "bc"
    assert distill_main(["far_reach", "--out", str(out), "--rounds", "2", "--steps", "20", "--num-envs", "8",
                         "--threads", "1", "--epochs", "4"]) == 0
    p = load_policy(out / "policy")
    assert p.meta["env"] == "far_reach" and [s["name"] for s in p.meta["blend"]["skills"]] == ["h1_walking",
                                                                                              "h1_reaching"]
    rounds = json.loads((out / "distill.json").read_text())["rounds"]
    assert [r["round"] for r in rounds] == [0, 1] and rounds[0]["script_share"] == 1.0
    # An untrained network's softmax is near uniform (cross-entropy ln 2 against 0/1 targets).
    assert rounds[-1]["weight_ce"] < 0.6
    assert (out / "policy" / "training_curve.png").stat().st_size > 5000
    m = sb.evaluate("far_reach", out / "policy", rollouts=1, seed=0, threads=1)
    assert m["env"] == "far_reach"

    # PPO continues from it over the same skills; over other skills it is refused, nothing written.
    run = tmp_path / "ppo"
    assert train_main(["task", "far_reach", "--out", str(run), "--init-from", str(out / "policy"), "--iterations", "1",
                       "--num-envs", "4", "--threads", "1", "--torch-threads", "1"]) is None
    assert (run / "policy" / "policy.json").is_file()
    other = tmp_path / "ppo_other"
    with pytest.raises(SystemExit) as e:
        train_main(["task", "far_reach", "--out", str(other), "--init-from", str(out / "policy"), "--iterations", "1",
                    "--num-envs", "4", "--threads", "1", "--skills-dir", str(ROOT / "checkpoints" / "candidates")])
    assert e.value.code != 0 and not (other / "checkpoint.pt").exists()

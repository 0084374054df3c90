"""The scripted blender through the binding (a teacher for learned blenders) and the DAgger
distillation that turns it into a learned blender policy."""

import json
import shutil

import numpy as np
import pytest
import skillblender as sb
from skillblender import _native
from skillblender.distill import main as distill_main
from skillblender.export import load_policy
from skillblender.paths import policies_dir
from skillblender.train import main as train_main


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


@pytest.mark.slow
def test_distillation_exports_a_blender_that_learned_the_scripts_weights(tmp_path):
    out = tmp_path / "bc"
    assert (
        distill_main(
            [
                "far_reach",
                "--out",
                str(out),
                "--rounds",
                "2",
                "--steps",
                "20",
                "--num-envs",
                "8",
                "--threads",
                "1",
                "--epochs",
                "4",
            ]
        )
        == 0
    )
    p = load_policy(out / "policy")
    assert p.meta["env"] == "far_reach" and [s["name"] for s in p.meta["blend"]["skills"]] == [
        "h1_walking",
        "h1_reaching",
    ]
    rounds = json.loads((out / "distill.json").read_text())["rounds"]
    assert [r["round"] for r in rounds] == [0, 1] and rounds[0]["script_share"] == 1.0
    # An untrained network's softmax is near uniform (cross-entropy ln 2 against 0/1 targets).
    assert rounds[-1]["weight_ce"] < 0.6
    assert (out / "policy" / "training_curve.png").stat().st_size > 5000
    m = sb.evaluate("far_reach", out / "policy", rollouts=1, seed=0, threads=1)
    assert m["env"] == "far_reach"

    # PPO continues from it over the same skills; over other skills it is refused, nothing written.
    run = tmp_path / "ppo"
    assert (
        train_main(
            [
                "task",
                "far_reach",
                "--out",
                str(run),
                "--init-from",
                str(out / "policy"),
                "--iterations",
                "1",
                "--num-envs",
                "4",
                "--threads",
                "1",
                "--torch-threads",
                "1",
            ]
        )
        is None
    )
    assert (run / "policy" / "policy.json").is_file()
    other, other_skills = tmp_path / "ppo_other", tmp_path / "other_skills"
    shutil.copytree(policies_dir() / "box_push" / "skills", other_skills)  # another walking and reaching
    with pytest.raises(SystemExit) as e:
        train_main(
            [
                "task",
                "far_reach",
                "--out",
                str(other),
                "--init-from",
                str(out / "policy"),
                "--iterations",
                "1",
                "--num-envs",
                "4",
                "--threads",
                "1",
                "--skills-dir",
                str(other_skills),
            ]
        )
    assert e.value.code != 0 and not (other / "checkpoint.pt").exists()


def test_subgoal_weight_trades_the_weights_fit_for_the_subgoals(tmp_path):
    """The same script data (one round, all script-driven), fitted with the subgoal error weighted
    1 and 100: the heavier weight fits the subgoals closer."""
    mse = {}
    for w in (1, 100):
        out = tmp_path / f"w{w}"
        assert (
            distill_main(
                [
                    "far_reach",
                    "--out",
                    str(out),
                    "--rounds",
                    "1",
                    "--steps",
                    "20",
                    "--num-envs",
                    "8",
                    "--threads",
                    "1",
                    "--epochs",
                    "8",
                    "--subgoal-weight",
                    str(w),
                ]
            )
            == 0
        )
        mse[w] = json.loads((out / "distill.json").read_text())["rounds"][0]["subgoal_mse"]
    assert mse[100] < mse[1]
    with pytest.raises(SystemExit, match="must be > 0"):
        distill_main(["far_reach", "--out", str(tmp_path / "bad"), "--subgoal-weight", "0"])


def test_goal_passthrough_starts_the_reaching_subgoal_as_the_task_goal(tmp_path):
    torch = pytest.importorskip("torch")
    from skillblender.hierarchical import BlendedModel, init_goal_passthrough
    from tensordict import TensorDict

    skills = [str(policies_dir() / "far_reach" / "skills" / s) for s in ("h1_walking", "h1_reaching")]
    obs = TensorDict({"policy": torch.zeros(2, 71)}, batch_size=[2])
    actor = BlendedModel(
        obs, {"actor": ["policy"]}, "actor", 19, hidden_dims=(40, 30, 20), skills=skills, task_goal_dim=6
    )
    g = torch.Generator().manual_seed(0)
    norm = actor.obs_normalizer
    norm._mean.copy_(torch.randn(norm._mean.shape, generator=g))
    norm._std.copy_(torch.rand(norm._std.shape, generator=g) + 0.5)
    last = [m for m in actor.mlp if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():  # only the carried values reach the output
        last.weight.zero_()
        last.bias.zero_()
    init_goal_passthrough(actor, "h1_reaching", (0, 6))
    raw = norm._mean + 2.0 * norm._std * torch.randn(64, 71, generator=g)  # above the shift (−10 std)
    out = actor.mlp(actor.obs_normalizer(raw)).detach()
    torch.testing.assert_close(out[:, 3:9], raw[:, 0:6], atol=1e-4, rtol=0)  # reaching's subgoal: the goal
    assert out[:, :3].abs().max() == 0 and out[:, 9:].abs().max() == 0  # walking's and the weights: untouched
    with pytest.raises(ValueError, match="not h1_squatting"):
        init_goal_passthrough(actor, "h1_squatting", (0, 6))
    with pytest.raises(ValueError, match="more than 30 units"):
        init_goal_passthrough(actor, "h1_reaching", (0, 30))

    out = tmp_path / "pt"
    assert (
        distill_main(
            [
                "far_reach",
                "--out",
                str(out),
                "--rounds",
                "1",
                "--steps",
                "5",
                "--num-envs",
                "4",
                "--threads",
                "1",
                "--goal-passthrough",
            ]
        )
        == 0
    )
    assert load_policy(out / "policy").meta["layers"] == [71, 518, 262, 134, 47]


@pytest.mark.slow
def test_polish_epochs_fit_the_gathered_data_closer_and_keep_the_blender_before_them(tmp_path):
    out = tmp_path / "polished"
    assert (
        distill_main(
            [
                "far_reach",
                "--out",
                str(out),
                "--rounds",
                "1",
                "--steps",
                "20",
                "--num-envs",
                "8",
                "--threads",
                "1",
                "--epochs",
                "1",
                "--polish-epochs",
                "30",
                "--save-data",
            ]
        )
        == 0
    )
    data = np.load(out / "data.npz")
    assert data["obs"].shape[0] == data["weights"].shape[0] == data["subgoals"].shape[0] == 160
    log = json.loads((out / "distill.json").read_text())["rounds"]
    assert [r.get("polish_epoch") for r in log[1:]] == list(range(30))

    def subgoal_mse(policy):
        p = load_policy(policy)
        skills = p.meta["blend"]["skills"]
        low = np.concatenate([[s["low"]] * s["goal_dim"] for s in skills])
        high = np.concatenate([[s["high"]] * s["goal_dim"] for s in skills])
        out_net = p(data["obs"])[:, : len(low)]
        return float(((out_net - np.clip(data["subgoals"], low, high)) ** 2).mean())

    assert subgoal_mse(out / "policy") < 0.5 * subgoal_mse(out / "policy_rounds")
    with pytest.raises(SystemExit, match="must be ≥ 0"):
        distill_main(["far_reach", "--out", str(tmp_path / "bad"), "--polish-epochs", "-1"])

    # A fresh network of another shape fitted to the same states, without the simulator: it
    # counts the env steps that gathered them and fits them better than the unpolished blender.
    refit = tmp_path / "refit"
    assert (
        distill_main(
            [
                "far_reach",
                "--out",
                str(refit),
                "--from-data",
                str(out / "data.npz"),
                "--polish-epochs",
                "30",
                "--hidden-dims",
                "256,128",
                "--threads",
                "1",
            ]
        )
        == 0
    )
    meta = load_policy(refit / "policy").meta
    assert meta["layers"] == [71, 256, 128, 47] and meta["training"]["env_steps"] == 160
    assert subgoal_mse(refit / "policy") < 0.5 * subgoal_mse(out / "policy_rounds")
    assert (refit / "policy" / "training_curve.png").stat().st_size > 5000
    with pytest.raises(SystemExit, match="71 observation and 9 subgoal columns, this blender takes 78"):
        distill_main(
            [
                "far_reach",
                "--out",
                str(tmp_path / "mem"),
                "--from-data",
                str(out / "data.npz"),
                "--polish-epochs",
                "1",
                "--memory",
                "--threads",
                "1",
            ]
        )
    with pytest.raises(SystemExit, match="give it more than 0"):
        distill_main(["far_reach", "--out", str(tmp_path / "none"), "--from-data", str(out / "data.npz")])
    with pytest.raises(SystemExit, match="comma-separated"):
        distill_main(["far_reach", "--out", str(tmp_path / "dims"), "--hidden-dims", "256,x"])
    assert not (tmp_path / "dims").exists()

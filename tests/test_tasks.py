"""Task envs (FarReach, BoxPush, ButtonPress) and the blender: scene facts, goal observations, a blender
training smoke run whose export carries its frozen skills and reproduces its actions."""

import json

import numpy as np
import pytest
import skillblender as sb
import torch
from conftest import zeros
from skillblender.train import main as train_main


def test_box_push_goal_observation_matches_the_scene():
    env = sb.make("box_push", num_envs=6, seed=1, threads=1)
    obs, _ = env.reset()
    g = env.goals()  # [goal xyz | box xyz | box velocity]
    target, box = g[:, :3], g[:, 3:6]
    assert np.all((box[:, 0] >= 0.55) & (box[:, 0] <= 0.65) & (np.abs(box[:, 1]) <= 0.3))
    np.testing.assert_allclose(box[:, 2], 1.05, atol=1e-3)  # on the table top
    d = target - box
    assert np.all((d[:, 0] >= 0) & (d[:, 0] <= 0.1) & (np.abs(d[:, 1]) <= 0.5) & (np.abs(d[:, 2]) < 1e-3))
    np.testing.assert_allclose(obs[:, :3], box - target, atol=1e-5)
    for _ in range(25):
        obs, *_ = env.step(zeros(env))
    g = env.goals()
    assert np.all(np.abs(g[:, 5] - 1.05) < 0.01), "the cube rests on the table"
    np.testing.assert_allclose(obs[:, :3], g[:, 3:6] - g[:, :3], atol=1e-4)


def test_the_clock_reads_exactly_0_1_at_an_episodes_first_step_only():
    # The scripted BoxPush restarts its side-step there (scripted/box_push.rs, `box_push`): pin the fact.
    env = sb.make("box_push", 3, seed=0, threads=1, episode_s=0.5)
    env.reset()
    clock = env.obs_layout["clock"]
    starts = []
    for _ in range(2 * env.max_episode_length + 3):
        starts.append(bool(np.all(env.obs[:, clock] == np.array([0.0, 1.0], np.float32))))
        env.step(zeros(env))
    first = [t for t, s in enumerate(starts) if s]
    assert first == [0, env.max_episode_length, 2 * env.max_episode_length], first


def test_scripted_box_push_side_steps_to_a_far_push_on_walking():
    script = sb._native.ScriptedBlender("box_push", str(sb.paths.policies_dir()))
    env = sb.make("box_push", 16, seed=3, threads=1)
    env.reset()
    _, weights, subgoals = script.act(env.obs)
    o = env.obs
    # The push's midpoint relative to the wrists' midpoint (the pelvis), sideways.
    to_go = -0.5 * o[:, 1] - 0.5 * (o[:, 4] + o[:, 7])
    far = np.abs(to_go) > 0.2
    assert far.any() and (~far).any()
    np.testing.assert_array_equal(weights[far, 0], 1.0)  # walking drives every joint
    assert np.all(np.sign(subgoals[far, 1]) == np.sign(to_go[far]))  # stepping towards the push
    np.testing.assert_allclose(weights[~far, 1], 1.0, atol=1e-6)  # near pushes start on reaching


def test_far_reach_targets_are_far_and_left():
    env = sb.make("far_reach", num_envs=32, seed=2, threads=1)
    env.reset()
    t = env.goals().reshape(32, 2, 3)
    lo, hi = t.min(axis=(0, 1)), t.max(axis=(0, 1))
    assert hi[0] > 1.2 and hi[1] > 1.2 and lo[1] > -0.6  # up to ~2 m forward, left only
    assert np.all(t[..., 2] < 1.9)


def test_button_press_goal_is_on_the_wall_and_observed_from_the_left_wrist():
    env = sb.make("button_press", num_envs=16, seed=3, threads=1)
    obs, _ = env.reset()
    button = env.goals()
    np.testing.assert_allclose(button[:, 0], 1.5)  # the wall's centre plane
    assert np.all(np.abs(button[:, 1]) <= 0.5) and np.all(np.abs(button[:, 2] - 1.0) <= 0.5)
    assert np.ptp(button[:, 1]) > 0.3 and np.ptp(button[:, 2]) > 0.3  # drawn per env
    left = obs[:, :3] + button  # the goal block is left wrist − button, world frame (plus obs noise)
    assert np.all((left[:, 0] > 0.0) & (left[:, 0] < 0.6) & (left[:, 1] > 0.05))  # left hand, in front
    for _ in range(10):
        obs, *_ = env.step(zeros(env))
    np.testing.assert_allclose(env.goals(), button), "one button per episode"
    terms = env.reward_names
    assert terms == ["wrist_button_distance", "right_arm_default", "wrist_button_multiscale", "alive"]


def test_blender_smoke_run_exports_its_skills(tmp_path):
    out = tmp_path / "blend"
    train_main(
        [
            "task",
            "box_push",
            "--out",
            str(out),
            "--iterations",
            "2",
            "--num-envs",
            "4",
            "--threads",
            "1",
            "--torch-threads",
            "1",
        ]
    )
    meta = json.loads((out / "policy" / "policy.json").read_text())
    blend = meta["blend"]
    # The run keeps its own copies of the frozen skills, and its config points at them.
    cfg_skills = json.loads((out / "config.json").read_text())["train"]["actor"]["skills"]
    assert cfg_skills == ["skills/h1_walking", "skills/h1_reaching"]  # relative: the run folder can move
    assert [s["name"] for s in blend["skills"]] == ["h1_walking", "h1_reaching"]
    assert meta["action_dim"] == 3 + 6 + 2 * 19 and blend["task_goal_dim"] == 9
    assert blend["mirror"] == "left_pushes", "BoxPush's blender runs left pushes in the mirror (configs.py)"
    for s in blend["skills"]:
        assert (out / "policy" / s["dir"] / "policy.safetensors").is_file()
    # The exported blender composes the same actions as the trained torch model.
    from skillblender.blend import Skill
    from skillblender.blend import blend as compose
    from skillblender.export import load_policy
    from skillblender.hierarchical import BlendedModel

    ckpt = torch.load(out / "checkpoint.pt", weights_only=False)
    cfg = json.loads((out / "config.json").read_text())["train"]
    env = sb.make("box_push", num_envs=3, seed=0, threads=1)
    obs, _ = env.reset()
    from tensordict import TensorDict

    td = TensorDict({"policy": torch.from_numpy(obs.copy())}, batch_size=[3])
    # The recipe's actor (noise on the outputs) has the same network as BlendedModel, which blends in torch.
    actor_cfg = {k: v for k, v in cfg["actor"].items() if k not in ("class_name", "hold", "goal_passthrough")}
    actor_cfg["skills"] = [str(out / s) for s in actor_cfg["skills"]]
    model = BlendedModel(td, {"actor": ["policy"]}, "actor", 19, **actor_cfg)
    # Its exploration std is over the 47 outputs, BlendedModel's over the 19 joints: the rest is the same.
    model.load_state_dict(
        {k: v for k, v in ckpt["actor_state_dict"].items() if not k.startswith("distribution.")}, strict=False
    )
    with torch.no_grad():
        want = model(td).numpy()
    net = load_policy(out / "policy")
    skills = [
        Skill(
            load_policy(out / "policy" / s["dir"]),
            s["goal_dim"],
            s["low"],
            s["high"],
            load_policy(out / "policy" / s["dir"]).obs_dim,
        )
        for s in blend["skills"]
    ]
    got, w, _ = compose(net(obs), obs, 9, skills, 19)
    np.testing.assert_allclose(got, want, atol=1e-5)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-6)


def test_blender_with_noise_on_its_outputs_trains_exports_and_applies_the_blend(tmp_path):
    # BlenderOutputModel: PPO's actions are the 47 blender outputs; the env blends them.
    out = tmp_path / "outputs"
    train_main(
        [
            "task",
            "far_reach",
            "--out",
            str(out),
            "--iterations",
            "2",
            "--num-envs",
            "4",
            "--threads",
            "1",
            "--torch-threads",
            "1",
            "--set",
            "actor.class_name=skillblender.hierarchical:BlenderOutputModel",
            "--set",
            "actor.distribution_cfg.init_std=0.3",
        ]
    )
    meta = json.loads((out / "policy" / "policy.json").read_text())
    assert meta["action_dim"] == 3 + 6 + 2 * 19 and meta["blend"]["task_goal_dim"] == 6
    assert meta["blend"]["hold"] == 5  # the recipe's: one decision per 0.1 s, as sb-eval then runs it
    from skillblender.blend import blend as compose
    from skillblender.export import load_policy
    from skillblender.rsl import BlendingEnv

    cfg = json.loads((out / "config.json").read_text())["train"]["actor"]
    env = sb.make("far_reach", num_envs=3, seed=0, threads=1, obs_noise=False, action_delay=False, action_noise=0)
    skill_dirs = [str(out / s) for s in cfg["skills"]]  # relative to the run
    wrapped = BlendingEnv(env, skill_dirs, cfg["task_goal_dim"])
    assert wrapped.num_actions == 47
    net = load_policy(out / "policy")
    from skillblender.hierarchical import frozen_skills

    skills = [f.as_blend_skill() for f in frozen_skills(skill_dirs)]
    obs = env.obs.copy()
    outputs = net(obs)
    want, _, _ = compose(
        outputs,
        obs,
        6,
        [
            s.__class__(lambda x, p=s.policy: p(torch.from_numpy(x)).numpy(), s.goal_dim, s.low, s.high, s.obs_dim)
            for s in skills
        ],
        19,
    )
    wrapped.step(torch.from_numpy(outputs))
    # The env was stepped with the blended joint actions (the last action it observes).
    np.testing.assert_allclose(env.obs[:, env.obs_layout["last_action"]], want, atol=1e-5)


def test_unknown_task_is_refused():
    with pytest.raises(SystemExit):
        train_main(["task", "cabinet_close", "--out", "/tmp/never"])


def test_sb_eval_on_a_blender_logs_weights_subgoals_and_objects(tmp_path):
    import subprocess

    from test_sb_eval_mcap import read_log, sb_eval_binary

    out = tmp_path / "blend"
    train_main(
        [
            "task",
            "box_push",
            "--out",
            str(out),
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
    log, metrics = tmp_path / "b.mcap", tmp_path / "b.json"
    r = subprocess.run(
        [
            str(sb_eval_binary()),
            "--task",
            "box_push",
            "--policy",
            str(out / "policy"),
            "--rollouts",
            "3",
            "--threads",
            "1",
            "--mcap",
            str(log),
            "--json",
            str(metrics),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    m = json.loads(metrics.read_text())
    assert m["env"] == "box_push" and m["accuracy_samples"] + m["falls"] >= 1 and m["accuracy"] >= 0
    seen, metrics_msgs = {}, []
    for topic, schema, _t, data in read_log(log):
        seen.setdefault(topic, (schema, data))
        if topic == "/metrics":
            metrics_msgs.append(data)
    assert seen["/blend/weights"][0] == "sb.BlendWeights" and seen["/blend/subgoals"][0] == "sb.BlendSubgoals"
    w = seen["/blend/weights"][1]
    assert set(w) == {"h1_walking", "h1_reaching"} and len(w["h1_walking"]) == 19
    assert abs(w["h1_walking"]["left_knee_joint"] + w["h1_reaching"]["left_knee_joint"] - 1) < 1e-5
    g = seen["/blend/subgoals"][1]
    assert len(g["h1_walking"]) == 3 and len(g["h1_reaching"]) == 6
    assert all(-2 <= v <= 2 for v in g["h1_walking"]) and all(-1 <= v <= 1 for v in g["h1_reaching"])
    frames = {t["child_frame_id"] for t in seen["/tf"][1]["transforms"]}
    assert {"object/table", "object/box", "object/goal"} <= frames
    entities = {e["id"] for e in seen["/scene"][1]["entities"]}
    assert {"object/table", "object/box", "object/goal"} <= entities
    # The first message is the state at t = 0 (no step yet); every step then has its task error.
    assert "task_error" not in metrics_msgs[0] and all("task_error" in m for m in metrics_msgs[1:])


def test_the_box_push_script_reports_its_push_mode_per_row():
    # The gate of a learned blender learns these modes (docs/scripted-blenders.md, "Imitating the BoxPush script").
    script = sb._native.ScriptedBlender("box_push", str(sb.paths.policies_dir()))
    none = script.push_mode_count - 1
    assert script.push_mode_count == 7
    env = sb.make("box_push", 16, seed=4, threads=1)
    env.reset()
    seen = []
    for _ in range(100):
        actions, weights, _ = script.act(np.ascontiguousarray(env.obs[:, : script.obs_dim]))
        modes = script.push_modes()
        assert modes.dtype == np.uint8 and modes.shape == (16,) and modes.max() <= none
        # No push (side-step, standstill) exactly where reaching does not drive the arms.
        pushing = weights[:, 1].mean(1) > 0.99
        assert np.all((modes == none) | pushing)
        seen.append(modes)
        env.step(actions)
    seen = np.concatenate(seen)
    # Hands approach, then get behind their cubes and push.
    assert {0, 2} <= set(seen.tolist()) or {3, 5} <= set(seen.tolist())


@pytest.mark.parametrize(
    "variant, skills, outputs",
    [
        ("ppo", None, 19),
        ("scalar", ["h1_walking", "h1_reaching"], 9 + 2),
        ("no_locomotion", ["h1_reaching"], 6 + 19),
        ("no_manipulation", ["h1_walking"], 3 + 19),
        # The tracker is a walking policy (assets/policies/h1_walking_arms): a command, its logit, 9 targets.
        ("exbody", ["h1_walking"], 3 + 1 + 9),
    ],
)
def test_each_tables_variant_trains_exports_and_evaluates(tmp_path, variant, skills, outputs):
    from skillblender.evaluation import evaluate

    out = tmp_path / variant
    train_main(
        [
            "task",
            "far_reach",
            "--variant",
            variant,
            "--out",
            str(out),
            "--iterations",
            "1",
            "--num-envs",
            "4",
            "--threads",
            "1",
            "--torch-threads",
            "1",
            "--set",
            "eval.interval=0",
        ]
    )
    meta = json.loads((out / "policy" / "policy.json").read_text())
    assert json.loads((out / "config.json").read_text())["train"]["variant"] == variant
    assert meta["action_dim"] == outputs
    assert [s["name"] for s in meta.get("blend", {}).get("skills", [])] == (skills or [])
    m = evaluate("far_reach", out / "policy", rollouts=1, seed=1, threads=1)
    assert m["rollouts"] == 1


@pytest.mark.parametrize("variant", ["no_manipulation", "exbody"])
def test_a_box_push_blender_over_one_skill_evaluates_in_its_mirror(tmp_path, variant):
    # BoxPush runs left pushes as mirrored right ones; the mirror restores the weights of the
    # blender's own skills (one here), not of all the task's (sb-eval panicked on it).
    from skillblender.evaluation import evaluate

    out = tmp_path / variant
    argv = ["task", "box_push", "--variant", variant, "--out", str(out), "--iterations", "1", "--num-envs", "4"]
    train_main([*argv, "--threads", "1", "--torch-threads", "1", "--set", "eval.interval=0"])
    assert json.loads((out / "policy" / "policy.json").read_text())["blend"]["mirror"] == "left_pushes"
    m = evaluate("box_push", out / "policy", rollouts=4, seed=1, threads=1)
    assert m["rollouts"] == 4


def test_an_unknown_variant_is_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        train_main(["task", "far_reach", "--variant", "exbodi", "--out", str(tmp_path / "r")])
    assert e.value.code == 2 and "unknown variant" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_a_learning_curve_where_every_rollout_fell_is_written_and_drawn(tmp_path):
    from skillblender.curves import EVAL_COLUMNS, curve_line, plot_eval_curve

    row = {
        "iteration": 49,
        "env_steps": 10,
        "wall_s": "1.0",
        "accuracy": None,
        "accuracy_std": None,
        "falls": 16,
        "rollouts": 16,
        "seed": 1,
    }
    assert "every rollout fell" in curve_line(row)
    (tmp_path / "eval.csv").write_text(",".join(EVAL_COLUMNS) + "\n49,10,1.0,,,16,16,1\n99,20,2.0,0.5,0.1,2,16,1\n")
    plot_eval_curve(tmp_path / "eval.csv", tmp_path / "c.png", "t")
    assert (tmp_path / "c.png").stat().st_size > 0


def test_an_exbody_blender_sets_the_torso_and_arms_itself_within_the_trackers_ranges():
    """The ExBody-style row: the walking's actions on the legs, the network's last values as the
    upper body's targets (offsets from the default pose, clamped to the tracker's trained ranges)."""
    from skillblender import _native
    from skillblender.configs import VARIANTS
    from skillblender.env import make

    pose = VARIANTS["exbody"]["actor"]["posture"]
    walking = ["assets/policies/h1_walking_arms"]
    blend = _native.SkillBlend(walking, 6, "scalar", (pose["joints"], pose["low"], pose["high"]))
    plain = _native.SkillBlend(walking, 6, "scalar")
    assert blend.output_dim == plain.output_dim + 9
    env = make("far_reach", 3, seed=1, threads=1)
    env.reset()
    out = np.zeros((3, blend.output_dim), np.float32)
    out[:, :3] = [0.6, 0.0, 0.0]  # a command: walk at 0.3 m/s
    out[:, 4:] = np.linspace(-5, 5, 27).reshape(3, 9)  # beyond every range, both ways
    a, b = blend.compose(out, env.obs), plain.compose(np.ascontiguousarray(out[:, :4]), env.obs)
    upper = pose["joints"]
    legs = [j for j in range(19) if j not in upper]
    np.testing.assert_array_equal(a[:, legs], b[:, legs])
    scale = _native.env_spec("far_reach")["action_scale"]
    want = np.clip(out[:, 4:], pose["low"], pose["high"]) / scale
    np.testing.assert_allclose(a[:, upper], want, rtol=1e-6)
    with pytest.raises(ValueError, match="once"):
        _native.SkillBlend(walking, 6, "scalar", ([10, 10], [0.0, 0.0], [1.0, 1.0]))
    with pytest.raises(ValueError, match="low ≤ high"):
        _native.SkillBlend(walking, 6, "scalar", ([10], [1.0], [0.0]))

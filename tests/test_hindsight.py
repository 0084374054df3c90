"""The hindsight subgoal correction (skillblender/hindsight.py): its fit, its features, its file,
and the distillation that adds it to the script's reaching subgoal (`distill --teacher-correction`)."""

import json

import numpy as np
import pytest
import skillblender as sb
from skillblender.distill import main as distill_main
from skillblender.hindsight import SubgoalCorrection, fit, gather, target_features
from skillblender.hindsight import main as hindsight_main
from skillblender.paths import policies_dir

SKILLS = str(policies_dir() / "far_reach" / "skills")


def constant(value: float, task: str = "far_reach") -> SubgoalCorrection:
    coef = np.zeros((28, 6))
    coef[0] = value
    return SubgoalCorrection(task, coef, -np.ones(6), np.ones(6), max_m=0.05)


def test_fit_recovers_a_quadratic_error_and_clips_outside_what_it_saw():
    rng = np.random.default_rng(0)
    f = rng.uniform(-0.5, 0.5, (400, 6))
    errors = np.stack([0.01 + 0.02 * f[:, 0] - 0.03 * f[:, 1] * f[:, 2]] * 6, 1)
    c = fit(errors, f, "far_reach", ridge=1e-9)
    np.testing.assert_allclose(c(f), errors, atol=1e-6)
    # Features beyond the fitted range count as its edge; no component goes past max_m.
    far = np.full((1, 6), 3.0)
    np.testing.assert_allclose(c(far), c(np.full((1, 6), f.max(0))), atol=1e-6)
    big = fit(errors * 100, f, "far_reach", ridge=1e-9, max_m=0.05)
    assert np.abs(big(f)).max() == pytest.approx(0.05)
    # A second fit adds to the first (what is left after it was applied).
    twice = fit(errors, f, "far_reach", base=c, ridge=1e-9)
    np.testing.assert_allclose(twice(f), np.clip(2 * errors, -0.05, 0.05), atol=1e-6)


def test_a_correction_file_round_trips_and_a_bad_one_is_refused_in_one_line(tmp_path):
    c = constant(0.01)
    c.save(tmp_path / "c.json")
    back = SubgoalCorrection.load(tmp_path / "c.json")
    np.testing.assert_array_equal(back.coef, c.coef)
    assert back.task == "far_reach" and back.max_m == 0.05
    for text, match in (
        ("{", "cannot read"),
        (json.dumps({"format": "other"}), "format"),
        (json.dumps({**c.to_json(), "coef": [[1.0] * 6] * 3}), "28 × 6"),
        (json.dumps({**c.to_json(), "coef": [[float("nan")] * 6] * 28}), "not finite"),
    ):
        (tmp_path / "bad.json").write_text(text)
        with pytest.raises(ValueError, match=match) as e:
            SubgoalCorrection.load(tmp_path / "bad.json")
        assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="cannot read"):
        SubgoalCorrection.load(tmp_path / "missing.json")


def test_target_features_are_the_targets_relative_to_the_pelvis_in_the_heading_frame():
    """goal block (wrist − target, heading frame) + features (target − pelvis) = the wrist link
    relative to the pelvis in the heading frame, also after the base has turned."""
    env = sb.make("far_reach", 8, seed=3, threads=1, obs_noise=False)
    obs, _ = env.reset()
    for _ in range(60):  # the default pose held for 1.2 s: the base's yaw drifts off 0 (by up to 0.09 rad)
        obs, *_ = env.step(np.zeros((8, env.num_actions), np.float32))
    state = env.state()
    names = list(state["link_names"])
    yaw = state["rpy"][:, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    for k, link in ((0, "left_wrist_link"), (3, "right_wrist_link")):
        d = state["link_pos"][:, names.index(link)] - state["base_pos"]
        heading = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], 1)
        np.testing.assert_allclose(obs[:, k : k + 3] + target_features(env)[:, k : k + 3], heading, atol=1e-4)
    assert np.ptp(env.goals(), axis=0).min() > 0.1  # the targets differ between envs
    assert np.abs(yaw).max() > 0.03


def test_gather_is_deterministic_and_a_zero_correction_changes_nothing():
    a = gather("far_reach", SKILLS, 5, 4, seconds=11.0, progress=False)
    b = gather("far_reach", SKILLS, 5, 4, constant(0.0), seconds=11.0, progress=False)
    assert len(a[0]) >= 4 and a[0].shape[1] == 6 and a[1].shape[1] == 6  # a switch at 5 s and 10 s per env
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, atol=1e-5)
    assert (a[2] > 0.5).any()  # reaching holds the joints before most switches


def test_distillation_adds_the_correction_to_the_scripts_reaching_subgoal(tmp_path):
    subgoals = {}
    for name, c in (("none", None), ("zero", constant(0.0)), ("plus", constant(0.01))):
        args = [
            "far_reach",
            "--out",
            str(tmp_path / name),
            "--rounds",
            "1",
            "--steps",
            "6",
            "--num-envs",
            "4",
            "--threads",
            "1",
            "--skills-dir",
            SKILLS,
            "--save-data",
        ]
        if c is not None:
            c.save(tmp_path / f"{name}.json")
            args += ["--teacher-correction", str(tmp_path / f"{name}.json")]
        assert distill_main(args) == 0
        with np.load(tmp_path / name / "data.npz") as d:
            subgoals[name] = d["subgoals"]
    np.testing.assert_allclose(subgoals["zero"], subgoals["none"], atol=1e-4)
    first = slice(0, 4)  # the first step's rows: the same states in both runs
    np.testing.assert_allclose(subgoals["plus"][first, 3:9] - subgoals["none"][first, 3:9], 0.01, atol=1e-6)
    np.testing.assert_array_equal(subgoals["plus"][first, :3], subgoals["none"][first, :3])  # walking's
    meta = json.loads((tmp_path / "plus" / "policy" / "policy.json").read_text())
    assert "corrected by" in json.dumps(meta)


def test_a_correction_for_another_task_or_an_unfit_task_is_refused(tmp_path):
    constant(0.0).save(tmp_path / "fr.json")
    with pytest.raises(SystemExit, match="corrects far_reach's script, unmirrored; this is button_press"):
        distill_main(["button_press", "--out", str(tmp_path / "d"), "--teacher-correction", str(tmp_path / "fr.json")])
    assert not (tmp_path / "d").exists()  # refused before anything is written
    with pytest.raises(ValueError, match="not 'box_push'"):
        constant(0.0, task="box_push")
    (tmp_path / "junk.json").write_text("[]")
    with pytest.raises(SystemExit, match="cannot read a subgoal correction"):
        distill_main(
            [
                "far_reach",
                "--out",
                str(tmp_path / "d"),
                "--rounds",
                "1",
                "--steps",
                "2",
                "--num-envs",
                "2",
                "--threads",
                "1",
                "--teacher-correction",
                str(tmp_path / "junk.json"),
            ]
        )
    with pytest.raises(SystemExit, match="no goal block"):
        hindsight_main(["box_push", "--out", str(tmp_path / "x.json")])
    with pytest.raises(SystemExit, match="hindsight: missing policy file"):
        hindsight_main(["far_reach", "--out", str(tmp_path / "x.json"), "--skills-dir", str(tmp_path / "none")])
    (tmp_path / "file").write_text("")
    with pytest.raises(SystemExit, match="hindsight: "):
        hindsight_main(["far_reach", "--out", str(tmp_path / "file" / "x.json")])
    with pytest.raises(SystemExit, match="must be ≥ 1"):
        hindsight_main(["far_reach", "--out", str(tmp_path / "x.json"), "--rounds", "0"])

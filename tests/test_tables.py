"""`python -m skillblender.tables` writes both tables from whatever row policies exist, with the
command that trains each missing row, and refuses bad arguments in one line."""

import json

import pytest
from skillblender.paths import policies_dir
from skillblender.tables import aggregate, rows_for
from skillblender.tables import main as tables_main


def test_tables_list_every_row_and_evaluate_the_reference_rows(tmp_path, capsys):
    assert (
        tables_main(
            ["--rollouts", "1", "--seeds", "3", "--tasks", "box_push", "--threads", "1", "--out", str(tmp_path)]
        )
        == 0
    )
    results = json.loads((tmp_path / "results.json").read_text())
    rows = {r["row"]: r for r in results["tasks"]["box_push"]}
    assert {"SkillBlender-RL", "PPO", "Scalar weights", "w/o Locomotion", "w/o Manipulation"} <= set(rows)
    assert rows["PPO"]["train"] == "sb-train task box_push --variant ppo"
    assert rows["scripted blender (reference, not RL)"]["metrics"]["rollouts"] == 1
    md = (tmp_path / "results.md").read_text()
    assert "| PPO | not trained" in md or "| PPO | 0." in md
    assert max(len(line) for line in md.splitlines() if not line.startswith("|")) <= 120
    assert (tmp_path / "results" / "box_push_blend_weights.png").stat().st_size > 10_000
    assert "### Table 1" in md and "### Table 2" in md
    # The markdown is rewritten from results.json alone, the same as the run wrote it.
    (tmp_path / "results.md").unlink()
    assert tables_main(["--markdown-only", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "results.md").read_text() == md


def test_measuring_one_task_again_keeps_the_others_and_refuses_another_protocol(tmp_path, capsys):
    kept = {"seeds": [3], "rollouts_per_seed": 1, "tasks": {"far_reach": []}, "figures": {"far_reach": []}}
    (tmp_path / "results.json").write_text(json.dumps(kept))
    args = ["--rollouts", "1", "--tasks", "box_push", "--threads", "1", "--out", str(tmp_path)]
    # Another protocol would put two protocols in one table: refused, and the file is untouched.
    assert tables_main([*args, "--seeds", "4"]) == 2
    assert "far_reach on seeds [3] × 1 rollouts" in capsys.readouterr().err
    assert json.loads((tmp_path / "results.json").read_text()) == kept
    assert tables_main([*args, "--seeds", "3"]) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert list(results["tasks"]) == ["far_reach", "box_push"] and results["tasks"]["far_reach"] == []
    # A results.json that is not JSON is one line, and stays as it was.
    (tmp_path / "results.json").write_text("{not json")
    capsys.readouterr()
    assert tables_main([*args, "--seeds", "3"]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and (tmp_path / "results.json").read_text() == "{not json"


def test_a_row_gathers_its_training_seeds(tmp_path):
    shipped = policies_dir() / "far_reach-rl"
    for name in ("far_reach-rl", "far_reach-rl-seed7", "far_reach-scalar-seed2", "far_reach-rl-seed8"):
        (tmp_path / name).symlink_to(shipped)
    rows = {r["row"]: r for r in rows_for("far_reach", tmp_path)}
    assert [d.name for d in rows["SkillBlender-RL"]["dirs"]] == [
        "far_reach-rl",
        "far_reach-rl-seed7",
        "far_reach-rl-seed8",
    ]
    assert [d.name for d in rows["Scalar weights"]["dirs"]] == ["far_reach-scalar-seed2"]
    assert rows["PPO"]["dirs"] == []


def test_a_cell_is_the_mean_over_training_seeds_with_its_spread():
    def cell(acc, falls):
        return {
            "accuracy": acc,
            "falls_per_100": falls,
            "base_roll": 0.1,
            "base_pitch": 0.2,
            "root_height": 0.9,
            "dof_torque": 10.0,
            "dof_energy": 20.0,
            "rollouts": 400,
            "seeds": [3, 4],
        }

    m = aggregate([cell(0.1, 2.0), cell(0.3, 4.0)])
    assert m["accuracy"] == pytest.approx(0.2) and m["falls_per_100"] == pytest.approx(3.0)
    assert m["accuracy_sd"] == pytest.approx(0.1414, abs=1e-4)
    assert (m["accuracy_min"], m["accuracy_max"], m["training_seeds"]) == (0.1, 0.3, 2)
    assert aggregate([cell(0.1, 0.0)])["accuracy_sd"] is None


def test_bad_arguments_are_one_line(tmp_path, capsys):
    assert tables_main(["--seeds", "x", "--out", str(tmp_path)]) == 2
    assert tables_main(["--out", str(tmp_path / "missing")]) == 2
    assert tables_main(["--tasks", "button_press", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 3 and err.startswith("tables: error:")


def test_the_budget_line_says_equal_within_an_iteration_and_names_real_differences():
    from skillblender.tables import budget_line

    def rows(*steps):
        return [{"table": 1, "training": [{"env_steps": s}]} for s in steps]

    # BoxPush: 651 blender iterations × 30,720 against 3,256 flat PPO iterations × 6,144.
    assert "every trained row" in budget_line("box_push", rows(19_998_720, 20_004_864))
    assert "rows differ: 10.0 M, 20.0 M" in budget_line("box_push", rows(10_000_000, 20_004_864))

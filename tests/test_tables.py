"""`python -m skillblender.tables` writes both tables from whatever row policies exist, with the
command that trains each missing row, and refuses bad arguments in one line."""
import json

from skillblender.tables import main as tables_main


def test_tables_list_every_row_and_evaluate_the_reference_rows(tmp_path, capsys):
    assert tables_main(["--rollouts", "1", "--seeds", "3", "--tasks", "box_push", "--threads", "1",
                        "--out", str(tmp_path)]) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    rows = {r["row"]: r for r in results["tasks"]["box_push"]}
    assert {"SkillBlender-RL", "PPO", "Scalar weights", "w/o Locomotion", "w/o Manipulation"} <= set(rows)
    assert rows["PPO"]["train"] == "sb-train task box_push --variant ppo"
    assert rows["scripted blender (reference, not RL)"]["metrics"]["rollouts"] == 1
    md = (tmp_path / "results.md").read_text()
    assert "| PPO | not trained" in md or "| PPO | 0." in md
    assert max(len(line) for line in md.splitlines() if not line.startswith("|")) <= 120


def test_bad_arguments_are_one_line(tmp_path, capsys):
    assert tables_main(["--seeds", "x", "--out", str(tmp_path)]) == 2
    assert tables_main(["--out", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and err.startswith("tables: error:")

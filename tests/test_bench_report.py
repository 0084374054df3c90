"""`bench/run.py --only X` re-runs some sections: it replaces those in the existing report and
keeps every other section and headline figure (it used to overwrite the report with the partial
one)."""
import importlib.util
import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _bench_run():
    spec = importlib.util.spec_from_file_location("bench_run", REPO / "bench" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_partial_run_replaces_only_its_sections(tmp_path):
    report = tmp_path / "performance.md"
    report.write_text("# Performance\n\nRun yesterday.\n\n## Physics\n\nold physics\n\n## PPO\n\nold ppo\n")
    (tmp_path / "performance.json").write_text(json.dumps({"physics": 1.0, "ppo": 2.0}))
    sections, headline, head = _bench_run().merge_report(
        str(report), ["## PPO\n\nnew ppo", "## Ray\n\nnew ray"], {"ppo": 3.0, "ray": 4.0}, ["# new head"], ["ppo", "ray"])
    assert sections == ["## Physics\n\nold physics", "## PPO\n\nnew ppo", "## Ray\n\nnew ray"]
    assert headline == {"physics": 1.0, "ppo": 3.0, "ray": 4.0}
    assert head[:3] == ["# Performance", "", "Run yesterday."] and "--only ppo,ray" in head[-1]


def _grid_plot():
    spec = importlib.util.spec_from_file_location("grid_plot", REPO / "bench" / "walking_grid_plot.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _cell(cmd, vel, err):
    return {"command": cmd, "velocity_mean": vel, "vx_error": err[0], "vy_error": err[1], "yaw_rate_error": err[2]}


def test_the_grid_plot_splits_bias_and_error_by_commanded_value(tmp_path):
    # Two vy commands, each over two vx values: the robot reaches 60 % of the commanded vy.
    cells = [_cell([vx, vy, 0.0], [vx, 0.6 * vy, 0.0], [0.01, 0.2 if vy else 0.1, 0.0])
             for vx in (0.0, 1.0) for vy in (0.0, 0.5)]
    path = tmp_path / "grid.json"
    path.write_text(json.dumps({"commands": {"cells": cells}}))
    rows = _grid_plot().by_command(_grid_plot().load_cells(path), 1)
    assert [r[0] for r in rows] == [0.0, 0.5]
    (c0, v0, b0, e0), (c1, v1, b1, e1) = rows
    assert abs(v1 - 0.3) < 1e-9 and abs(b1 + 0.2) < 1e-9 and abs(e1 - 0.2) < 1e-9
    assert b0 == 0.0 and abs(e0 - 0.1) < 1e-9


def test_the_grid_plot_refuses_a_file_that_is_not_a_grid_evaluation(tmp_path):
    path = tmp_path / "reach.json"
    path.write_text(json.dumps({"accuracy": 0.02}))
    with pytest.raises(SystemExit, match="not an `sb-eval --commands grid --json` file"):
        _grid_plot().load_cells(path)

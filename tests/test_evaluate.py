"""One evaluator: `skillblender.evaluate` (the binding) and `sb-eval` run the same Rust protocol and
report the same numbers for the same seed; bad input is a clear Python exception."""

import json
import subprocess

import pytest
import skillblender as sb
from test_sb_eval_mcap import sb_eval_binary


def sb_eval_json(tmp_path, *args):
    out = tmp_path / "m.json"
    r = subprocess.run([str(sb_eval_binary()), *args, "--json", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


@pytest.mark.parametrize("env,extra", [("h1_reaching", {}), ("h1_walking", {"command_grid": True})])
def test_python_and_sb_eval_report_the_same_metrics(tmp_path, env, extra):
    m = sb.evaluate(env, rollouts=3, seed=5, threads=1, **extra)
    cli = sb_eval_json(
        tmp_path,
        "--skill",
        env,
        "--rollouts",
        "3",
        "--seed",
        "5",
        "--threads",
        "1",
        *(["--commands", "grid"] if extra else []),
    )
    for key in (
        "accuracy",
        "accuracy_samples",
        "falls",
        "terminations",
        "env_steps",
        "root_height",
        "commands",
        "regions",
    ):
        assert m.get(key) == cli.get(key), key
    assert m["env"] == env and m["rollouts"] == 3 and not m["partial"]


def test_a_scripted_task_runs_through_the_binding():
    m = sb.evaluate("box_push", "scripted", rollouts=2, seed=0, threads=1)
    assert m["env"] == "box_push" and m["accuracy_samples"] == 2


def test_bad_input_is_a_clear_error(tmp_path):
    with pytest.raises(KeyError, match="unknown env `h1_nope`"):
        sb.evaluate("h1_nope")
    with pytest.raises(ValueError, match="rollouts must be"):
        sb.evaluate("h1_reaching", rollouts=0)
    with pytest.raises(ValueError, match="trained on h1_reaching, not h1_walking"):
        sb.evaluate("h1_walking", sb.paths.policies_dir() / "h1_reaching", rollouts=1)
    with pytest.raises(ValueError, match="the scripted policy applies to tasks"):
        sb.evaluate("h1_walking", "scripted")
    with pytest.raises(ValueError, match="missing policy file"):
        sb.evaluate("h1_walking", tmp_path / "nothing", rollouts=1)


def test_the_command_grid_plot_is_drawn_and_refused_without_a_grid(tmp_path):
    from skillblender.evaluate_skill import main

    png = tmp_path / "grid.png"
    assert main(["h1_walking", "--commands", "grid", "--rollouts", "2", "--threads", "1", "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    with pytest.raises(SystemExit) as e:
        main(["h1_walking", "--plot", str(tmp_path / "x.png")])
    assert e.value.code == 2 and not (tmp_path / "x.png").exists()
    from skillblender.evaluation import plot_command_grid

    with pytest.raises(ValueError, match="no command grid"):
        plot_command_grid(sb.evaluate("h1_reaching", rollouts=1, threads=1), tmp_path / "y.png")


def test_a_task_without_a_shipped_policy_says_what_to_pass():
    r = subprocess.run(
        [str(sb_eval_binary()), "--task", "button_press", "--rollouts", "1"], capture_output=True, text=True
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "--policy scripted" in r.stderr and "sb-train task button_press" in r.stderr

"""`bench/run.py --only X` re-runs some sections: it replaces those in the existing report and
keeps every other section and headline figure (it used to overwrite the report with the partial
one)."""
import importlib.util
import json
from pathlib import Path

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

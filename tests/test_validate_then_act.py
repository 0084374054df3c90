"""Validate, then act (docs/reliability.md): --force replaces a run only once the new one is built,
a diverged checkpoint is refused before anything is written, --set values are checked as a whole,
thread and worker counts are capped by the machine, and task runs name their skills relative to the
run, so a moved run resumes."""

import json
import os
import shutil

import pytest
import torch
from skillblender.train import main as sb_train
from test_reliability import FAST, assert_one_line_error, cli

pytestmark = pytest.mark.slow  # each case trains or resumes a run in a subprocess


def files(d):
    return {p.relative_to(d): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def task_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "far_reach"
    sb_train(
        [
            "task",
            "far_reach",
            "--out",
            str(out),
            "--iterations",
            "1",
            "--num-envs",
            "4",
            "--set",
            "eval.interval=0",
            *FAST,
        ]
    )
    return out


def test_force_with_a_bad_setting_keeps_the_old_run(task_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(task_run, run)
    before = files(run)
    r = cli("task", "far_reach", "--out", run, "--force", "--env", "bogus=1", "--num-envs", "4", *FAST)
    assert_one_line_error(r, "bogus")
    assert files(run) == before


def test_force_with_a_missing_skill_keeps_the_old_run(task_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(task_run, run)
    before = files(run)
    r = cli("task", "far_reach", "--out", run, "--force", "--skills-dir", tmp_path / "none", "--num-envs", "4", *FAST)
    assert_one_line_error(r, "not found")
    assert files(run) == before


def test_a_moved_task_run_resumes_and_exports(task_run, tmp_path):
    moved = tmp_path / "moved"
    shutil.copytree(task_run, moved)
    assert all(
        not os.path.isabs(s) for s in json.loads((moved / "config.json").read_text())["train"]["actor"]["skills"]
    )
    sb_train(["task", "far_reach", "--out", str(moved), "--resume", str(moved), "--iterations", "1", *FAST])
    r = cli("export", moved, "--to", tmp_path / "exported", "--from-checkpoint")
    assert r.returncode == 0, r.stderr


def test_a_run_missing_its_skill_is_one_line(task_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(task_run, run)
    shutil.rmtree(run / "skills" / "h1_walking")
    r = cli("task", "far_reach", "--out", run, "--resume", run, "--iterations", "1", *FAST)
    assert_one_line_error(r, "h1_walking")


def test_a_diverged_checkpoint_is_refused_and_nothing_is_overwritten(task_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(task_run, run)
    ckpt = torch.load(run / "checkpoint.pt", weights_only=False)
    key = next(k for k, v in ckpt["actor_state_dict"].items() if torch.is_floating_point(v) and v.numel() > 1)
    ckpt["actor_state_dict"][key].view(-1)[0] = float("nan")
    torch.save(ckpt, run / "checkpoint.pt")
    before = files(run)
    r = cli("export", run, "--to", run / "policy", "--from-checkpoint")
    assert_one_line_error(r, "not finite")
    r = cli("task", "far_reach", "--out", run, "--resume", run, "--iterations", "1", *FAST)
    assert_one_line_error(r, "not finite")
    assert files(run) == before


@pytest.mark.parametrize(
    "kv, needle",
    [
        ("algorithm.learning_rate=NaN", "learning_rate"),
        ("num_steps_per_env=0", "num_steps_per_env"),
        ("algorithm.num_mini_batches=0", "num_mini_batches"),
        ("save_interval=0", "save_interval"),
        ("algorithm.desired_kl=NaN", "desired_kl"),
        ("algorithm.gamma=1.5", "gamma"),
        ("actor.hold=0", "hold"),
        ("eval.interval=-1", "eval.interval"),
    ],
)
def test_bad_setting_values_are_one_line_and_write_nothing(tmp_path, kv, needle):
    r = cli("task", "far_reach", "--out", tmp_path / "run", "--set", kv, *FAST)
    assert_one_line_error(r, needle)
    assert not (tmp_path / "run").exists()


def test_thread_and_worker_counts_are_capped_by_the_machine(tmp_path):
    r = cli("skill", "h1_reaching", "--out", tmp_path / "run", "--threads", "1", "--torch-threads", "10000")
    assert_one_line_error(r, "cores")
    r = cli("skill", "h1_reaching", "--out", tmp_path / "run", "--workers", "10000", *FAST)
    assert_one_line_error(r, "cores")
    assert not (tmp_path / "run").exists()


def test_export_into_a_foreign_folder_is_refused_and_touches_nothing(task_run, tmp_path):
    foreign = tmp_path / "mine"
    (foreign / "skills").mkdir(parents=True)
    (foreign / "skills" / "notes.txt").write_text("keep")
    (foreign / "training_curve.png").write_text("keep")
    before = files(foreign)
    r = cli("export", task_run, "--to", foreign)
    assert_one_line_error(r, "holds no policy")
    assert files(foreign) == before
    r = cli("export", task_run, "--to", tmp_path / "new")  # a new folder, then the same one again
    assert r.returncode == 0, r.stderr
    (tmp_path / "new" / "MODEL_CARD.md").write_text("card")
    assert cli("export", task_run, "--to", tmp_path / "new").returncode == 0
    assert (tmp_path / "new" / "MODEL_CARD.md").read_text() == "card"
    # An unwritable --to fails in one line before any export work (it was a traceback).
    for to, flags in (
        ("/sys/sb-train-x", ["--from-checkpoint"]),
        (tmp_path / "mine" / "skills" / "notes.txt" / "x", []),
    ):
        assert_one_line_error(cli("export", task_run, "--to", to, *flags), "--to")


@pytest.mark.parametrize(
    "out, extra, needle",
    [
        ("/sys/sb-train-x", [], "cannot create the run folder"),
        ("{tmp}/file/sub", [], "cannot create the run folder"),
        ("{tmp}/run", ["--num-envs", "99999999999999999999999"], "out of range"),
    ],
)
def test_unusable_out_or_huge_counts_are_one_line(tmp_path, out, extra, needle):
    (tmp_path / "file").write_text("x")
    r = cli("skill", "h1_reaching", "--out", out.format(tmp=tmp_path), *extra, "--iterations", "1", *FAST)
    assert_one_line_error(r, needle)
    assert not (tmp_path / "run").exists()


def test_a_task_run_resumes_into_another_folder_with_its_skills(task_run, tmp_path):
    src = tmp_path / "src"
    shutil.copytree(task_run, src)
    sb_train(["task", "far_reach", "--out", str(tmp_path / "next"), "--resume", str(src), "--iterations", "1", *FAST])
    assert (tmp_path / "next" / "skills" / "h1_walking" / "policy.json").is_file()
    assert (tmp_path / "next" / "policy" / "policy.json").is_file()


def test_a_run_record_whose_train_is_not_an_object_is_one_line(task_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(task_run, run)
    meta = json.loads((run / "config.json").read_text())
    (run / "config.json").write_text(json.dumps({**meta, "train": 5}))
    # export --from-checkpoint read it unchecked: a TypeError traceback.
    assert_one_line_error(cli("export", run, "--to", tmp_path / "out", "--from-checkpoint"), "config.json")
    assert_one_line_error(
        cli("task", "far_reach", "--out", run, "--resume", run, "--iterations", "1", *FAST), "config.json"
    )
    assert not (tmp_path / "out" / "policy.json").exists()

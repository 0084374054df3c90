"""Nothing lost, nothing wrong (issue 12; docs/reliability.md): resume keeps the run as it was and
its record whole, bad policies and settings are refused with one line, interrupts leave complete
files and say so in the exit status, and what cannot fit in memory is refused up front."""

import csv
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import skillblender as sb
from skillblender.export import PolicyError, load_policy
from skillblender.train import main as sb_train

REPO = Path(__file__).resolve().parents[1]
NAN_POLICY = REPO / "crates" / "sb-blend" / "tests" / "data" / "nan_policy"
FAST = ["--threads", "1", "--torch-threads", "1"]


def rows(run: Path) -> list[dict]:
    with open(run / "progress.csv", newline="") as f:
        return list(csv.DictReader(f))


def config(run: Path) -> dict:
    return json.loads((run / "config.json").read_text())


def cli(*args, timeout=120):
    """sb-train as a user runs it: its own process, exit status and stderr."""
    return subprocess.run(
        [sys.executable, "-m", "skillblender.train", *map(str, args)], capture_output=True, text=True, timeout=timeout
    )


def assert_one_line_error(r, needle):
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and r.stderr.strip().count("\n") == 0, r.stderr
    assert needle in r.stderr, r.stderr


def wait_for_rows(p, run: Path, ok, what: str, limit=120):
    deadline = time.time() + limit
    while True:
        n = len(rows(run)) if (run / "progress.csv").is_file() else 0
        if ok(n):
            return n
        assert p.poll() is None, f"exited early: {p.communicate()[0]}"
        assert time.time() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


# 1. Resume continues the run as it was, and keeps the record of every session.


@pytest.fixture(scope="module")
def walking_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "walking"
    # Overrides in an order whose one-at-a-time application was invalid (vx_min 1.6 > vx_max 1.5).
    sb_train(
        [
            "skill",
            "h1_walking",
            "--out",
            str(out),
            "--iterations",
            "2",
            "--num-envs",
            "4",
            "--seed",
            "3",
            "--set",
            "algorithm.desired_kl=0.005",
            "--env",
            "vx_min=1.6",
            "--env",
            "vx_max=1.8",
            *FAST,
        ]
    )
    return out


def test_resume_keeps_the_saved_config(walking_run, tmp_path, capsys):
    run = tmp_path / "w"
    shutil.copytree(walking_run, run)
    before = config(run)
    sb_train(["skill", "h1_walking", "--out", str(run), "--resume", str(run), "--iterations", "1", *FAST])
    after = config(run)
    assert after["train"] == before["train"] and after["seed"] == 3
    assert after["train"]["num_envs"] == 4 and after["train"]["algorithm"]["desired_kl"] == 0.005
    assert after["train"]["env_overrides"] == {"vx_min": 1.6, "vx_max": 1.8}
    # Both sessions recorded: how each was started and how far it went.
    first, second = after["sessions"]
    assert first["command"][:2] == ["skill", "h1_walking"] and "--resume" in second["command"]
    assert (first["start_iteration"], first["until_iteration"], first["ended_iteration"]) == (0, 2, 1)
    assert (second["start_iteration"], second["until_iteration"], second["ended_iteration"]) == (2, 3, 2)
    assert [int(r["iteration"]) for r in rows(run)] == [0, 1, 2]
    assert json.loads((run / "policy" / "policy.json").read_text())["training"]["env_steps"] == 3 * 4 * 24
    assert "resuming" in capsys.readouterr().out


def test_resume_refuses_a_contradicting_flag(walking_run, tmp_path):
    run = tmp_path / "w"
    shutil.copytree(walking_run, run)
    files = {f: (run / f).read_bytes() for f in ("config.json", "progress.csv", "checkpoint.pt")}
    for flags, said in (
        (["--num-envs", "16"], "num_envs = 4, asked 16"),
        (["--set", "algorithm.desired_kl=0.01"], "algorithm.desired_kl = 0.005, asked 0.01"),
        (["--env", "vx_max=1.5"], "env_overrides.vx_max = 1.8, asked 1.5"),
        (["--seed", "5"], "seed = 3, asked 5"),
    ):
        with pytest.raises(SystemExit, match=said) as e:
            sb_train(["skill", "h1_walking", "--out", str(run), "--resume", str(run), *flags, *FAST])
        assert e.value.code == 2
    assert {f: (run / f).read_bytes() for f in files} == files, "a refused resume changes nothing"


def test_resume_with_change_records_it(walking_run, tmp_path):
    run = tmp_path / "w"
    shutil.copytree(walking_run, run)
    sb_train(
        [
            "skill",
            "h1_walking",
            "--out",
            str(run),
            "--resume",
            str(run),
            "--iterations",
            "1",
            "--num-envs",
            "6",
            "--change",
            *FAST,
        ]
    )
    c = config(run)
    assert c["train"]["num_envs"] == 6
    assert c["sessions"][1]["changes"] == {"num_envs": [4, 6]}
    assert int(rows(run)[-1]["env_steps"]) == 2 * 4 * 24 + 6 * 24


def test_resume_without_iterations_goes_up_to_the_planned_total(tmp_path, capsys):
    run = tmp_path / "r"
    # --max-hours this small stops after the first iteration, as an interruption would.
    sb_train(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(run),
            "--iterations",
            "3",
            "--num-envs",
            "4",
            "--max-hours",
            "1e-9",
            *FAST,
        ]
    )
    assert len(rows(run)) == 1
    sb_train(["skill", "h1_reaching", "--out", str(run), "--resume", str(run), *FAST])
    assert "2 more iterations, up to 3" in capsys.readouterr().out
    assert [int(r["iteration"]) for r in rows(run)] == [0, 1, 2]
    with pytest.raises(SystemExit, match="has completed the 3 iterations it was started for; pass --iterations"):
        sb_train(["skill", "h1_reaching", "--out", str(run), "--resume", str(run), *FAST])


@pytest.mark.slow  # fresh sb-train processes (torch's import each)
def test_resume_with_the_wrong_skill_is_one_line(walking_run):
    r = cli("skill", "h1_reaching", "--out", walking_run, "--resume", walking_run)
    assert_one_line_error(r, f"{walking_run} is a h1_walking run, not h1_reaching")


# 1 + 5. kill -9, then resume: the saved config stays, and the CSV describes exactly what the
# checkpoint holds (the rows trained after the last checkpoint are gone with the process).


@pytest.mark.slow
def test_kill_9_then_resume_keeps_config_and_truncates_progress(tmp_path):
    import torch

    run = tmp_path / "k"
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "skillblender.train",
            "skill",
            "h1_reaching",
            "--out",
            str(run),
            "--iterations",
            "100000",
            "--num-envs",
            "4",
            "--set",
            "save_interval=3",
            "--env",
            "vx_max=1.2",
            *FAST,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        # Just after a row that follows a save: two iterations until the next one.
        wait_for_rows(p, run, lambda n: n >= 4 and n % 3 == 1, "rows past a checkpoint")
        saved = config(run)
        p.send_signal(signal.SIGKILL)
        p.communicate(timeout=30)
    finally:
        p.kill()
    ckpt_it = torch.load(run / "checkpoint.pt", weights_only=False)["iter"]
    assert len(rows(run)) > ckpt_it + 1, "precondition: the CSV ran ahead of the checkpoint"
    sb_train(["skill", "h1_reaching", "--out", str(run), "--resume", str(run), "--iterations", "2", *FAST])
    its = [int(r["iteration"]) for r in rows(run)]
    steps = [int(r["env_steps"]) for r in rows(run)]
    assert its == list(range(ckpt_it + 3)), "every iteration once, in order"
    assert steps == [(i + 1) * 4 * 24 for i in its], "env steps never go back"
    c = config(run)
    assert c["train"] == saved["train"] and c["train"]["env_overrides"] == {"vx_max": 1.2}
    assert [s["start_iteration"] for s in c["sessions"]] == [0, ckpt_it + 1]
    assert "ended_iteration" not in c["sessions"][0]  # the killed session never got to say how it ended


# 4 + 5. A new run never mixes with a folder's old contents.


@pytest.mark.slow  # fresh sb-train processes (torch's import each)
def test_out_refuses_a_folder_that_is_not_a_run(tmp_path):
    d = tmp_path / "mine"
    d.mkdir()
    (d / "config.json").write_text('{"my": "settings"}')
    (d / "progress.csv").write_text("a,b\n1,2\n")
    r = cli("skill", "h1_reaching", "--out", d, "--iterations", "1", "--num-envs", "2", *FAST)
    assert_one_line_error(r, "is not empty and is not an sb-train run")
    assert (d / "config.json").read_text() == '{"my": "settings"}' and sorted(p.name for p in d.iterdir()) == [
        "config.json",
        "progress.csv",
    ]
    # Exporting a folder that is not a run is a one-line error too, not a traceback.
    (d / "policy").mkdir()
    shutil.copytree(NAN_POLICY, d / "policy", dirs_exist_ok=True)
    assert_one_line_error(cli("export", d, "--to", tmp_path / "x"), "is not an sb-train progress file")


def test_new_run_into_a_killed_runs_folder_is_refused_or_starts_clean(tmp_path):
    run = tmp_path / "r"
    sb_train(["skill", "h1_reaching", "--out", str(run), "--iterations", "2", "--num-envs", "2", *FAST])
    (run / "checkpoint.pt").unlink()  # as if killed before its first checkpoint
    with pytest.raises(SystemExit, match="stopped before its first checkpoint"):
        sb_train(["skill", "h1_reaching", "--out", str(run), "--iterations", "1", "--num-envs", "2", *FAST])
    assert len(rows(run)) == 2
    (run / "notes.txt").write_text("kept")
    sb_train(["skill", "h1_reaching", "--out", str(run), "--iterations", "1", "--num-envs", "2", "--force", *FAST])
    assert [int(r["iteration"]) for r in rows(run)] == [0], "the old rows are gone, not appended to"
    assert len(config(run)["sessions"]) == 1 and (run / "notes.txt").read_text() == "kept"


# 8. Interrupts exit non-zero after saving; bad flags are one line with status 2.


@pytest.mark.slow
def test_sigint_saves_exports_and_exits_130(tmp_path):
    run = tmp_path / "i"
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "skillblender.train",
            "skill",
            "h1_reaching",
            "--out",
            str(run),
            "--iterations",
            "100000",
            "--num-envs",
            "4",
            *FAST,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    wait_for_rows(p, run, lambda n: n >= 2, "two iterations")
    p.send_signal(signal.SIGINT)
    log = p.communicate(timeout=120)[0]
    assert p.returncode == 130, log
    n = len(rows(run))
    assert json.loads((run / "policy" / "policy.json").read_text())["training"]["iterations"] == n
    assert config(run)["sessions"][0]["stopped"] == "interrupted" and "Traceback" not in log


@pytest.mark.parametrize(
    "flags, needle",
    [
        (["--num-envs", "0"], "--num-envs must be ≥ 1, got 0"),
        (["--num-envs", "-1"], "--num-envs must be ≥ 1, got -1"),
        (["--threads", "0"], "--threads must be ≥ 1, got 0"),
        (["--threads", "10000"], "threads = 10000 is more than the maximum"),
        (["--env", "bogus=1"], "unknown override `bogus`"),
        (["--env", "init_q_noise=1e6"], "init_q_noise` = 1000000 is out of range"),
        (["--set", "algorithm.learning_rate=fast"], "algorithm.learning_rate takes a number (default 0.001)"),
        (["--set", "save_interval=1.5"], "save_interval takes an integer"),
        (["--num-envs", "many"], "argument --num-envs: invalid int value: 'many'"),
    ],
)
def test_bad_flags_are_one_line_with_status_2(tmp_path, capsys, flags, needle):
    # In-process, so that any exception other than the one-line exit fails the test as a traceback
    # would (the subprocess tests above check the real exit status).
    out = tmp_path / "never"
    with pytest.raises(SystemExit) as e:
        sb_train(["skill", "h1_reaching", "--out", str(out), "--iterations", "1", "--num-envs", "2", *flags])
    err = capsys.readouterr().err
    assert e.value.code == 2 and needle in err and err.strip().count("\n") == 0, err
    assert not out.exists(), "a refused run leaves nothing behind"


# 2. Non-finite weights are refused by the Python loader too (crates/sb-blend/tests/policy.rs: Rust).


def test_python_loader_refuses_nan_weights_naming_the_tensor():
    with pytest.raises(PolicyError, match=r"(?i)tensor mlp\.0\.bias holds a non-finite value \(nan at index 0\)"):
        load_policy(NAN_POLICY)


# 7 + 8. Settings that cannot work are refused up front, with what to do.


def test_too_many_envs_or_threads_are_refused_up_front():
    with pytest.raises(MemoryError, match=r"10000000 h1_walking envs would need about [\d.]+ GiB .* is available"):
        sb.make("h1_walking", num_envs=10**7)
    with pytest.raises(ValueError, match="threads = 10000 is more than the maximum"):
        sb.make("h1_walking", num_envs=1, threads=10000)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match=r"init_q_noise` = 1000000 is out of range \[0, 0\.5\] rad"):
        sb.make("h1_walking", num_envs=1, init_q_noise=1e6)
    env = sb.make("h1_walking", num_envs=2, init_q_noise=0.5)  # the largest accepted works
    assert np.isfinite(env.reset()[0]).all()
    for seed in (1.5, -1, True, "3"):
        with pytest.raises(ValueError, match="seed must be an integer"):
            sb.make("h1_walking", num_envs=1, seed=seed)
    assert sb.make("h1_walking", num_envs=1, seed=np.int64(7)).seed == 7
    with pytest.raises(ValueError, match="unknown override `kp`") as e:
        sb.make("h1_walking", num_envs=1, kp=float("nan"))
    assert "finite" not in str(e.value)


# 6. Ctrl-C during sb-eval: the MCAP is complete (t = 0 first) and the metrics say partial.


def test_sigint_to_sb_eval_finishes_the_log(tmp_path):
    mcap_reader = pytest.importorskip("mcap.reader")
    from test_sb_eval_mcap import random_policy, sb_eval_binary

    random_policy(tmp_path / "p")
    log, metrics = tmp_path / "out.mcap", tmp_path / "m.json"
    p = subprocess.Popen(
        [
            str(sb_eval_binary()),
            "--skill",
            "h1_reaching",
            "--policy",
            str(tmp_path / "p"),
            "--rollouts",
            "32",
            "--threads",
            "1",
            "--mcap",
            str(log),
            "--json",
            str(metrics),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    seen = ""
    while "%" not in seen:  # the first progress report: it is stepping
        c = p.stderr.read(1)
        assert c, f"sb-eval ended before stepping: {p.communicate()}"
        seen += c
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 130, stderr
    assert "interrupted" in stderr and "partial" in stdout
    m = json.loads(metrics.read_text())
    assert m["partial"] is True and m["env_steps"] < 32 * 400 and 0 <= m["rollouts"] <= 32
    # Without an accuracy (no rollout had ended), no spread of it either (it read -0.0).
    assert (m["accuracy"] is None) == (m["accuracy_std"] is None), (m["accuracy"], m["accuracy_std"])
    assert sorted(f.name for f in tmp_path.iterdir()) == ["m.json", "out.mcap", "p"], "no .part files left"
    with open(log, "rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count > 0
        times = [msg.log_time for _, channel, msg in reader.iter_messages() if channel.topic == "/tf"]
    assert times[0] == 0, "the log starts at t = 0"

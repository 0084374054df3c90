"""sb-train on Ray workers (skillblender/ray_rollouts.py, docs/scaling.md), on a local Ray instance:
one worker reproduces the single-process run bit for bit, two workers' batch is their distinct
worlds side by side, a 2-worker run checkpoints, resumes and exports, and a killed worker stops
the run with an intact checkpoint."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

pytest.importorskip("ray")
from skillblender import make  # noqa: E402
from skillblender.train import main as sb_train  # noqa: E402

pytestmark = pytest.mark.slow  # starts Ray clusters

FAST = ["--threads", "1", "--torch-threads", "1"]


def _weights(run):
    return torch.load(run / "checkpoint.pt", weights_only=False, map_location="cpu")


def test_one_worker_reproduces_the_single_process_run(tmp_path):
    # Walking's config: symmetry loss, observation normalisation, adaptive learning rate.
    args = ["skill", "h1_walking", "--iterations", "3", "--num-envs", "8", *FAST]
    sb_train([*args, "--out", str(tmp_path / "single")])
    sb_train([*args, "--out", str(tmp_path / "ray"), "--workers", "1"])
    a, b = _weights(tmp_path / "single"), _weights(tmp_path / "ray")
    for part in ("actor_state_dict", "critic_state_dict"):
        assert a[part].keys() == b[part].keys()
        for k in a[part]:
            assert torch.equal(a[part][k], b[part][k]), f"{part}.{k} differs"
    rows = [(tmp_path / r / "progress.csv").read_text().splitlines() for r in ("single", "ray")]
    strip = [[",".join(line.split(",")[:2] + line.split(",")[3:5]) for line in r] for r in rows]  # no timings
    assert strip[0] == strip[1] and len(strip[0]) == 4


def test_two_workers_batch_is_their_distinct_worlds_side_by_side():
    from skillblender.configs import train_config
    from skillblender.ray_rollouts import RayEnv

    cfg = train_config("h1_reaching")
    cfg["num_envs"] = 6
    env = RayEnv("h1_reaching", cfg, 7, workers=2, threads=1, address=None)
    try:
        assert env.sizes == [3, 3] and env.num_envs == 6
        obs = env.get_observations()["policy"].numpy()
        parts = []
        for seed in (7, 1007):  # worker k: the run's seed + 1000·k
            e = make("h1_reaching", 3, seed=seed, threads=1, **cfg.get("env_overrides", {}))
            e.reset()
            parts.append(e.obs.copy())
        np.testing.assert_array_equal(obs, np.concatenate(parts))
        assert not np.allclose(parts[0], parts[1]), "the two workers simulate different worlds"
        b = env.collect({k: v for k, v in _actor_state(cfg, env).items()}, 4)
        assert b["actions"].shape == (4, 6, 19) and b["rewards"].shape[:2] == (4, 6)
        assert env.bytes_out > 0 and env.bytes_in > b["actions"].nbytes
    finally:
        env.close()


def _actor_state(cfg, ray_env):
    from skillblender.training_env import new_runner

    return new_runner(ray_env, cfg).alg.actor.state_dict()


def test_two_workers_checkpoint_resume_and_export(tmp_path):
    out = tmp_path / "run"
    base = ["skill", "h1_reaching", "--num-envs", "6", "--workers", "2", *FAST, "--out", str(out)]
    sb_train([*base, "--iterations", "2"])
    assert (out / "policy" / "policy.json").is_file() and _weights(out)["iter"] == 1
    sb_train([*base, "--resume", str(out), "--iterations", "1"])
    meta = json.loads((out / "config.json").read_text())
    assert [s.get("workers") for s in meta["sessions"]] == [2, 2]
    assert _weights(out)["iter"] == 2
    assert len((out / "progress.csv").read_text().splitlines()) == 1 + 3
    policy = json.loads((out / "policy" / "policy.json").read_text())
    assert policy["env"] == "h1_reaching"


def test_a_killed_worker_stops_the_run_with_an_intact_checkpoint(tmp_path):
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-c",
        "import sys; from skillblender.train import main; sys.argv[0] = 'sb-train'; main()",
        "skill",
        "h1_reaching",
        "--num-envs",
        "4",
        "--workers",
        "2",
        "--iterations",
        "100000",
        *FAST,
        "--out",
        str(out),
        "--set",
        "save_interval=1000000",
    ]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        progress = out / "progress.csv"
        deadline = time.time() + 120
        while not (progress.is_file() and len(progress.read_text().splitlines()) >= 4):
            if p.poll() is not None or time.time() > deadline:
                p.kill()  # before reading its output: a run still training would never close it
                raise AssertionError(f"no training within 120 s: {p.communicate()}")
            time.sleep(0.2)
        pids = subprocess.run(["pgrep", "-f", "RolloutWorker"], capture_output=True, text=True).stdout.split()
        assert len(pids) == 2, pids
        os.kill(int(pids[1]), signal.SIGKILL)
        _, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 1, stderr
    assert "Ray worker" in stderr and "died" in stderr and "--resume" in stderr
    done = len(progress.read_text().splitlines()) - 1
    ckpt = _weights(out)
    assert ckpt["iter"] == done - 1, "the checkpoint holds the last completed iteration"
    assert (out / "policy" / "policy.json").is_file()
    # The run goes on from there, here in one process.
    sb_train(["skill", "h1_reaching", *FAST, "--out", str(out), "--resume", str(out), "--iterations", "1"])
    assert _weights(out)["iter"] == done


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--workers", "0"], "--workers must be ≥ 1"),
        (["--ray-address", "auto"], "pass --workers N too"),
        (["--workers", "2", "--num-envs", "1"], "cannot be split over --workers 2"),
    ],
)
def test_bad_worker_flags_are_refused(tmp_path, capsys, flags, message):
    with pytest.raises(SystemExit) as e:
        sb_train(["skill", "h1_reaching", "--out", str(tmp_path / "x"), "--iterations", "1", *flags])
    assert e.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_worker_dying_at_start_up_is_one_line_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    from skillblender import ray_rollouts

    real = ray_rollouts.RayEnv._get

    def dying(self, futures):
        if not hasattr(self, "pids"):  # the start-up call: a worker dies before it answers
            self.ray.kill(self.workers[0])
        return real(self, futures)

    monkeypatch.setattr(ray_rollouts.RayEnv, "_get", dying)
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as e:
        sb_train(
            ["skill", "h1_reaching", "--num-envs", "4", "--workers", "2", "--iterations", "1", *FAST, "--out", str(out)]
        )
    err = capsys.readouterr().err
    assert e.value.code == 2 and "died" in err and "while starting" in err, err
    assert len(err.strip().splitlines()) == 1 and not out.exists()
    import ray

    assert not ray.is_initialized(), "the local Ray instance sb-train started is shut down"

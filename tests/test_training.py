"""A 2-iteration training run end to end, export → reload parity, resume, and bad policy files."""

import contextlib
import io
import json
import shutil

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("rsl_rl")

from skillblender import make  # noqa: E402
from skillblender.export import PolicyError, load_policy  # noqa: E402
from skillblender.train import main as sb_train  # noqa: E402


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "reaching"
    sb_train(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(out),
            "--iterations",
            "2",
            "--num-envs",
            "8",
            "--threads",
            "1",
            "--torch-threads",
            "1",
        ]
    )
    return out


def test_smoke_run_writes_everything(run_dir):
    for f in ["checkpoint.pt", "progress.csv", "config.json", "policy/policy.json", "policy/policy.safetensors"]:
        assert (run_dir / f).is_file(), f
    rows = (run_dir / "progress.csv").read_text().strip().splitlines()
    assert len(rows) == 3  # header + 2 iterations
    meta = json.loads((run_dir / "policy" / "policy.json").read_text())
    assert meta["env"] == "h1_reaching" and meta["obs_dim"] == 69 and meta["action_dim"] == 19
    assert meta["layers"] == [69, 512, 256, 128, 19] and meta["activation"] == "elu"
    assert meta["training"]["iterations"] == 2 and meta["training"]["env_steps"] == 2 * 8 * 24


def test_export_reload_same_actions(run_dir):
    from rsl_rl.runners import OnPolicyRunner
    from skillblender.configs import train_config
    from skillblender.rsl import RslRlEnv

    cfg = train_config("h1_reaching")
    cfg["num_envs"] = 8
    env = make("h1_reaching", 8, seed=0, threads=1)
    runner = OnPolicyRunner(RslRlEnv(env), cfg, log_dir=None, device="cpu")
    runner.load(str(run_dir / "checkpoint.pt"))
    actor = runner.alg.get_policy().eval()
    policy = load_policy(run_dir / "policy")
    obs = np.random.default_rng(0).normal(size=(64, 69)).astype(np.float32)
    with torch.no_grad():
        ref = actor.as_jit()(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(policy(obs), ref, atol=1e-5)
    # The sidecar says how to fill the goal block.
    assert policy.meta["goal"] == env.goal_encoding and policy.meta["goal"]["goal_scale"] == [1.0] * 6


def test_resume_continues(run_dir, tmp_path):
    copy = tmp_path / "resumed"
    shutil.copytree(run_dir, copy)
    sb_train(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(copy),
            "--resume",
            str(copy),
            "--iterations",
            "1",
            "--num-envs",
            "8",
            "--threads",
            "1",
            "--torch-threads",
            "1",
        ]
    )
    rows = (copy / "progress.csv").read_text().strip().splitlines()
    assert rows[-1].split(",")[0] == "2" and len(rows) == 4
    assert json.loads((copy / "policy" / "policy.json").read_text())["training"]["env_steps"] == 3 * 8 * 24


def test_refuses_to_overwrite_a_run(run_dir):
    with pytest.raises(SystemExit, match="already holds a run"):
        sb_train(["skill", "h1_reaching", "--out", str(run_dir), "--iterations", "1"])


def test_bad_policy_files(run_dir, tmp_path):
    with pytest.raises(PolicyError, match="missing policy file"):
        load_policy(tmp_path)
    d = tmp_path / "p"
    shutil.copytree(run_dir / "policy", d)
    (d / "policy.safetensors").write_bytes(b"\x00garbage")
    with pytest.raises(PolicyError, match="corrupted weights"):
        load_policy(d)
    shutil.copy(run_dir / "policy" / "policy.safetensors", d / "policy.safetensors")
    (d / "policy.json").write_text("{not json")
    with pytest.raises(PolicyError, match="corrupted sidecar"):
        load_policy(d)
    meta = json.loads((run_dir / "policy" / "policy.json").read_text())
    meta["layers"][1] = 7
    (d / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(PolicyError, match="shape"):
        load_policy(d)


def test_export_from_checkpoint(run_dir, tmp_path):
    copy = tmp_path / "interrupted"
    shutil.copytree(run_dir, copy)
    shutil.rmtree(copy / "policy")  # as if the run had been killed before its final export
    sb_train(["export", str(copy), "--to", str(tmp_path / "out"), "--from-checkpoint"])
    a, b = load_policy(run_dir / "policy"), load_policy(tmp_path / "out")
    obs = np.random.default_rng(1).normal(size=(8, 69)).astype(np.float32)
    np.testing.assert_array_equal(a(obs), b(obs))
    assert (tmp_path / "out" / "training_curve.png").stat().st_size > 1000


def test_export_averages_kept_checkpoints(run_dir, tmp_path):
    from safetensors.numpy import load_file

    run = tmp_path / "kept"
    shutil.copytree(run_dir, run)
    (run / "checkpoints").mkdir()
    first = torch.load(run / "checkpoint.pt", weights_only=False)
    shifted = {
        **first,
        "iter": first["iter"] + 50,
        "actor_state_dict": {
            k: v + 1.0 if torch.is_floating_point(v) else v for k, v in first["actor_state_dict"].items()
        },
    }
    torch.save(first, run / "checkpoints" / "model_2.pt")
    torch.save(shifted, run / "checkpoints" / "model_52.pt")
    out = tmp_path / "mean"
    sb_train(
        [
            "export",
            str(run),
            "--to",
            str(out),
            "--checkpoint",
            str(run / "checkpoints" / "model_52.pt"),
            "--average",
            "2",
        ]
    )
    w = load_file(str(out / "policy.safetensors"))["mlp.0.weight"]
    np.testing.assert_allclose(w, first["actor_state_dict"]["mlp.0.weight"].numpy() + 0.5, atol=1e-6)
    meta = json.loads((out / "policy.json").read_text())
    assert meta["averaged_iterations"] == [first["iter"], first["iter"] + 50]
    assert meta["training"]["iterations"] == first["iter"] + 51
    for argv, message in [
        (["--checkpoint", str(run / "checkpoints" / "model_52.pt"), "--average", "3"], "holds only 2 kept"),
        (["--checkpoint", str(run / "checkpoint.pt"), "--average", "2"], "model_<iteration>.pt"),
        (["--checkpoint", str(run / "checkpoints" / "model_52.pt"), "--average", "0"], "at least 1"),
        (["--average", "2"], "pass --checkpoint"),
    ]:
        with pytest.raises(SystemExit, match=message):
            sb_train(["export", str(run), "--to", str(tmp_path / "bad"), *argv])


def test_warm_start_from_export(run_dir, tmp_path):
    out = tmp_path / "warm"
    sb_train(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(out),
            "--iterations",
            "1",
            "--num-envs",
            "8",
            "--threads",
            "1",
            "--torch-threads",
            "1",
            "--init-from",
            str(run_dir / "policy"),
        ]
    )
    assert (out / "policy" / "policy.json").is_file()
    with pytest.raises(SystemExit, match="h1_reaching policy"):
        sb_train(
            [
                "skill",
                "h1_walking",
                "--out",
                str(tmp_path / "bad"),
                "--iterations",
                "1",
                "--num-envs",
                "8",
                "--init-from",
                str(run_dir / "policy"),
            ]
        )


@pytest.mark.slow
def test_critic_warmup_leaves_the_actor_alone(run_dir, tmp_path):
    out = tmp_path / "warmup"
    sb_train(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(out),
            "--iterations",
            "2",
            "--num-envs",
            "8",
            "--threads",
            "1",
            "--torch-threads",
            "1",
            "--init-from",
            str(run_dir / "policy"),
            "--critic-warmup",
            "2",
            "--set",
            "save_interval=1",
            "--keep-checkpoints",
        ]
    )
    obs = np.random.default_rng(3).normal(size=(16, 69)).astype(np.float32)
    # Weights and the observation normaliser frozen: the actor acts exactly as the one it copied.
    np.testing.assert_array_equal(load_policy(out / "policy")(obs), load_policy(run_dir / "policy")(obs))
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == ["model_1.pt", "model_2.pt"]
    assert json.loads((out / "config.json").read_text())["train"]["save_interval"] == 1
    # After the warm-up the normaliser refines its statistics again.
    after = tmp_path / "after"
    sb_train(
        [
            "skill",
            "h1_reaching",
            "--out",
            str(after),
            "--iterations",
            "2",
            "--num-envs",
            "8",
            "--threads",
            "1",
            "--torch-threads",
            "1",
            "--init-from",
            str(run_dir / "policy"),
            "--critic-warmup",
            "1",
        ]
    )
    start, end = load_policy(run_dir / "policy"), load_policy(after / "policy")
    assert not np.array_equal(start.mean, end.mean)


def test_set_refuses_unknown_keys(tmp_path):
    with pytest.raises(SystemExit, match="unknown key 'desird_kl'"):
        sb_train(["skill", "h1_reaching", "--out", str(tmp_path / "x"), "--set", "algorithm.desird_kl=0.1"])


def test_warm_start_copies_the_policy(run_dir):
    from rsl_rl.runners import OnPolicyRunner
    from skillblender.build import warm_start
    from skillblender.configs import train_config
    from skillblender.rsl import RslRlEnv

    cfg = train_config("h1_reaching")
    cfg["num_envs"] = 2
    env = make("h1_reaching", 2, seed=0, threads=1)
    runner = OnPolicyRunner(RslRlEnv(env), cfg, log_dir=None, device="cpu")
    actor = runner.alg.get_policy().eval()
    obs = np.random.default_rng(2).normal(size=(16, 69)).astype(np.float32)
    policy = load_policy(run_dir / "policy")
    with torch.no_grad():
        before = actor.as_jit()(torch.from_numpy(obs)).numpy()
    assert np.abs(before - policy(obs)).max() > 1e-3  # a fresh actor differs
    warm_start(runner.alg.actor, run_dir / "policy", env)
    with torch.no_grad():
        after = actor.as_jit()(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(after, policy(obs), atol=1e-5)


@pytest.mark.slow
def test_sigterm_saves_and_exports(tmp_path):
    """`kill` of a background run stops it cleanly: checkpoint and exported policy are written."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "skillblender.train",
            "skill",
            "h1_reaching",
            "--out",
            str(out),
            "--iterations",
            "100000",
            "--num-envs",
            "4",
            "--threads",
            "1",
            "--torch-threads",
            "1",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.time() + 120
    while not (out / "progress.csv").is_file() or len((out / "progress.csv").read_text().splitlines()) < 3:
        assert time.time() < deadline and p.poll() is None, p.stdout.read() if p.poll() is not None else "timeout"
        time.sleep(0.2)
    p.send_signal(signal.SIGTERM)
    log = p.communicate(timeout=120)[0]
    assert p.returncode == 143, log  # 128 + SIGTERM: interrupted, unlike a finished run
    assert "interrupted by SIGTERM" in log
    # Not a terminal: plain progress lines, no bar redrawn with carriage returns.
    assert "\r" not in log and "h1_reaching: iteration 0 (1/100000, 0 %)" in log, log
    assert (out / "checkpoint.pt").is_file() and (out / "policy" / "policy.json").is_file()


@pytest.mark.slow
def test_export_with_onnx(run_dir, tmp_path):
    ort = pytest.importorskip("onnxruntime")
    sb_train(["export", str(run_dir), "--to", str(tmp_path / "o"), "--onnx"])
    obs = np.random.default_rng(2).normal(size=(5, 69)).astype(np.float32)
    got = ort.InferenceSession(str(tmp_path / "o" / "policy.onnx")).run(None, {"obs": obs})[0]
    np.testing.assert_allclose(got, load_policy(tmp_path / "o")(obs), atol=1e-5)


def test_reward_tags_have_no_leading_slash(run_dir):
    from tensorboard.backend.event_processing import event_accumulator

    files = list((run_dir / "tensorboard").rglob("events*"))
    acc = event_accumulator.EventAccumulator(str(files[0]))
    acc.Reload()
    tags = acc.Tags()["scalars"]
    assert "reward/wrist_pos" in tags and not any(t.startswith("/") for t in tags)


def test_logger_choice_is_checked_up_front(tmp_path, monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "wandb" else real(name, *a))
    with pytest.raises(SystemExit) as e:
        sb_train(["skill", "h1_reaching", "--out", str(tmp_path / "w"), "--iterations", "1", "--logger", "wandb"])
    assert e.value.code == 2 and "needs the wandb package" in capsys.readouterr().err
    assert not (tmp_path / "w").exists()


def test_the_loop_updates_as_rsl_rls_learn():
    """ppo_loop is rsl-rl's `OnPolicyRunner.learn()` step for step: from the same seed, two iterations
    of each leave the same actor, critic and optimiser state."""
    from rsl_rl.runners import OnPolicyRunner
    from skillblender.build import build
    from skillblender.configs import train_config
    from skillblender.ppo_loop import ppo_iterations

    def runner():
        cfg = train_config("h1_reaching")
        cfg.update(num_envs=8, num_steps_per_env=4)
        return build("h1_reaching", cfg, 3, 1)[2]

    ours = runner()
    assert [d.it for d in ppo_iterations(ours, 2)] == [0, 1] and ours.current_learning_iteration == 1
    theirs = runner()
    with contextlib.redirect_stdout(io.StringIO()):
        OnPolicyRunner.learn(theirs, 2, init_at_random_ep_len=True)
    a, b = ours.alg.save(), theirs.alg.save()
    for part in ("actor_state_dict", "critic_state_dict"):
        for k, v in a[part].items():
            torch.testing.assert_close(v, b[part][k], rtol=0, atol=0, msg=f"{part}.{k}")


@pytest.mark.slow
def test_a_session_trains_its_iterations_and_saves_only_in_the_run_folder(tmp_path):
    out = tmp_path / "r"
    fast = ["--num-envs", "8", "--threads", "1", "--torch-threads", "1"]
    sb_train(["skill", "h1_reaching", "--out", str(out), "--iterations", "3", *fast, "--set", "save_interval=2"])
    sb_train(["skill", "h1_reaching", "--out", str(out), "--resume", str(out), "--iterations", "2", *fast])
    assert torch.load(out / "checkpoint.pt", weights_only=False)["iter"] == 4
    assert not list((out / "tensorboard").glob("*.pt"))
    assert len((out / "progress.csv").read_text().strip().splitlines()) == 1 + 5


def test_export_a_numbered_checkpoint(tmp_path, capsys):
    run = tmp_path / "run"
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
            "--threads",
            "1",
            "--torch-threads",
            "1",
            "--keep-checkpoints",
            "--set",
            "save_interval=1",
        ]
    )
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["model_1.pt", "model_2.pt", "model_3.pt"]
    final = (run / "policy" / "policy.safetensors").read_bytes()
    sb_train(
        ["export", str(run), "--to", str(tmp_path / "first"), "--checkpoint", str(run / "checkpoints" / "model_1.pt")]
    )
    first = json.loads((tmp_path / "first" / "policy.json").read_text())
    assert first["training"]["iterations"] == 1 and first["training"]["env_steps"] == 4 * 24
    assert (tmp_path / "first" / "training_curve.png").stat().st_size > 1000
    assert (run / "policy" / "policy.safetensors").read_bytes() == final, "the run's own export is left alone"
    obs = np.random.default_rng(2).normal(size=(4, 69)).astype(np.float32)
    assert not np.array_equal(load_policy(tmp_path / "first")(obs), load_policy(run / "policy")(obs))
    with pytest.raises(SystemExit) as e:
        sb_train(["export", str(run), "--to", str(tmp_path / "x"), "--checkpoint", str(run / "nope.pt")])
    assert e.value.code == 2 and "nope.pt" in capsys.readouterr().err

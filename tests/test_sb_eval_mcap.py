"""sb-eval writes an MCAP log that the `mcap` package reads back with the Foxglove topics, schema
names, monotonic times from t = 0 and message counts expected."""
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from skillblender.export import FORMAT

mcap_reader = pytest.importorskip("mcap.reader")
REPO = Path(__file__).resolve().parents[1]


def sb_eval_binary() -> Path:
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "sb-eval"
        if p.is_file():
            return p
    subprocess.run(["cargo", "build", "-q", "-p", "sb-blend", "--bin", "sb-eval"], cwd=REPO, check=True)
    return REPO / "target" / "debug" / "sb-eval"


def random_policy(d: Path, env="h1_reaching", obs_dim=69):
    from safetensors.numpy import save_file

    rng = np.random.default_rng(0)
    layers = [obs_dim, 32, 19]
    t = {"normalizer.mean": np.zeros(obs_dim, np.float32), "normalizer.std": np.ones(obs_dim, np.float32)}
    for i in range(2):
        t[f"mlp.{2 * i}.weight"] = (0.05 * rng.normal(size=(layers[i + 1], layers[i]))).astype(np.float32)
        t[f"mlp.{2 * i}.bias"] = np.zeros(layers[i + 1], np.float32)
    d.mkdir(parents=True, exist_ok=True)
    save_file(t, str(d / "policy.safetensors"))
    (d / "policy.json").write_text(json.dumps({
        "format": FORMAT, "env": env, "obs_dim": obs_dim, "action_dim": 19,
        "obs_layout": {}, "action_scale": 0.25, "policy_dt": 0.02, "layers": layers, "activation": "elu",
        "normalizer_eps": 0.01}))


def test_mcap_topics_schemas_and_times(tmp_path):
    random_policy(tmp_path / "p")
    log, metrics = tmp_path / "out.mcap", tmp_path / "m.json"
    r = subprocess.run([str(sb_eval_binary()), "--skill", "h1_reaching", "--policy", str(tmp_path / "p"),
                        "--rollouts", "2", "--threads", "1", "--mcap", str(log), "--json", str(metrics)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    m = json.loads(metrics.read_text())
    with open(log, "rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: (summary.schemas[c.schema_id].name, summary.statistics.channel_message_counts[c.id])
                  for c in summary.channels.values()}
        # The state after the reset (t = 0), then rollout 0's episode: until it fell or timed out (8 s).
        steps = topics["/tf"][1] - 1
        assert 1 <= steps <= m["env_steps"] // m["rollouts"]
        assert topics == {"/tf": ("foxglove.FrameTransforms", steps + 1), "/scene": ("foxglove.SceneUpdate", 1),
                          "/metrics": ("sb.Metrics", steps + 1)}
        first, last = {}, {}
        for _schema, channel, msg in reader.iter_messages(log_time_order=False):  # as written
            assert msg.log_time >= last.get(channel.topic, 0)
            first.setdefault(channel.topic, msg.log_time)
            last[channel.topic] = msg.log_time
            data = json.loads(msg.data)
            if channel.topic == "/tf":
                names = {t["child_frame_id"] for t in data["transforms"]}
                assert {"pelvis", "torso_link", "left_ankle_link", "right_elbow_link"} <= names
            elif channel.topic == "/scene":
                frames = {e["frame_id"] for e in data["entities"]}
                assert "left_ankle_link" in frames and "world" in frames
                assert all(e["frame_locked"] for e in data["entities"])
            elif msg.log_time == 0:  # the state before any step: no reward yet
                assert {"root_height", "torque_abs_mean"} <= set(data) and "reward" not in data
            else:
                assert {"reward", "wrist_pos", "torque_abs_mean", "power"} <= set(data)
    assert first == {"/tf": 0, "/scene": 0, "/metrics": 0}
    assert last["/tf"] == pytest.approx(steps * 0.02e9, rel=1e-6)

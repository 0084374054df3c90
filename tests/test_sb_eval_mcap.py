"""sb-eval writes an MCAP log that the `mcap` package reads back with the Foxglove topics, schema
names, monotonic times from t = 0 and message counts expected; Foxglove's messages decode with the
standard protobuf decoder from the descriptors in the file, ours as JSON."""

import functools
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from skillblender.export import FORMAT

mcap_reader = pytest.importorskip("mcap.reader")
REPO = Path(__file__).resolve().parents[1]


def read_log(path):
    """Every message as written: (topic, schema name, log time, decoded message as a dict)."""
    from google.protobuf.json_format import MessageToDict
    from mcap_protobuf.decoder import DecoderFactory

    class Json:
        def decoder_for(self, encoding, schema):
            return json.loads if encoding == "json" else None

    out = []
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[DecoderFactory(), Json()])
        for schema, channel, msg, decoded in reader.iter_decoded_messages(log_time_order=False):
            if channel.message_encoding == "protobuf":
                decoded = MessageToDict(
                    decoded, preserving_proto_field_name=True, always_print_fields_with_no_presence=True
                )
            out.append((channel.topic, schema.name, msg.log_time, decoded))
    return out


@functools.cache
def sb_eval_binary() -> Path:
    """target/release/sb-eval, (re)built with scripts/env.sh's flags, as the extension: a binary
    built otherwise computes slightly different numbers (a no-op after scripts/setup.sh)."""
    subprocess.run(
        ["bash", "-c", "source scripts/env.sh && cargo build --release -q -p sb-blend --bin sb-eval"],
        cwd=REPO,
        check=True,
    )
    return REPO / "target" / "release" / "sb-eval"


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
    (d / "policy.json").write_text(
        json.dumps(
            {
                "format": FORMAT,
                "env": env,
                "obs_dim": obs_dim,
                "action_dim": 19,
                "obs_layout": {},
                "action_scale": 0.25,
                "policy_dt": 0.02,
                "layers": layers,
                "activation": "elu",
                "normalizer_eps": 0.01,
            }
        )
    )


def test_mcap_topics_schemas_and_times(tmp_path):
    random_policy(tmp_path / "p")
    log, metrics = tmp_path / "out.mcap", tmp_path / "m.json"
    r = subprocess.run(
        [
            str(sb_eval_binary()),
            "--skill",
            "h1_reaching",
            "--policy",
            str(tmp_path / "p"),
            "--rollouts",
            "2",
            "--threads",
            "1",
            "--mcap",
            str(log),
            "--json",
            str(metrics),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    m = json.loads(metrics.read_text())
    with open(log, "rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        topics = {
            c.topic: (summary.schemas[c.schema_id].name, summary.statistics.channel_message_counts[c.id])
            for c in summary.channels.values()
        }
        # The state after the reset (t = 0), then rollout 0's episode: until it fell or timed out (8 s).
        steps = topics["/tf"][1] - 1
        assert 1 <= steps <= m["env_steps"] // m["rollouts"]
        assert topics == {
            "/tf": ("foxglove.FrameTransforms", steps + 1),
            "/scene": ("foxglove.SceneUpdate", 1),
            "/metrics": ("sb.Metrics", steps + 1),
        }
        channels = {
            c.topic: (c.message_encoding, summary.schemas[c.schema_id].encoding) for c in summary.channels.values()
        }
    assert channels["/tf"] == ("protobuf", "protobuf") and channels["/metrics"] == ("json", "jsonschema")
    first, last = {}, {}
    links = {ln.split('"')[1] for ln in (REPO / "assets/h1/h1.urdf").read_text().splitlines() if "<link name=" in ln}
    assert len(links) == 23
    for topic, _schema, t, data in read_log(log):
        assert t >= last.get(topic, 0)
        first.setdefault(topic, t)
        last[topic] = t
        if topic == "/tf":
            # Every URDF link, the merged wrist and imu frames included.
            assert {tf["child_frame_id"] for tf in data["transforms"]} == links
            assert all(tf["parent_frame_id"] == "world" for tf in data["transforms"])
        elif topic == "/scene":
            entities = {e["id"]: e for e in data["entities"]}
            assert links | {"floor"} <= set(entities) and all(e["frame_locked"] for e in entities.values())
            # The URDF's visual primitives in their materials' colours: the shank is a light cylinder
            # of radius 0.035 m and 0.34 m, the hand an orange sphere.
            shank = entities["left_knee_link"]["cylinders"][1]
            assert shank["size"] == {"x": pytest.approx(0.07), "y": pytest.approx(0.07), "z": pytest.approx(0.34)}
            assert shank["color"]["r"] == pytest.approx(0.78)
            hand = entities["right_wrist_link"]["spheres"][0]
            assert hand["color"] == {
                "r": pytest.approx(0.92),
                "g": pytest.approx(0.55),
                "b": pytest.approx(0.2),
                "a": 1.0,
            }
        elif t == 0:  # the state before any step: no reward yet
            assert {"root_height", "torque_abs_mean"} <= set(data) and "reward" not in data
        else:
            assert {"reward", "wrist_pos", "torque_abs_mean", "power"} <= set(data)
    assert first == {"/tf": 0, "/scene": 0, "/metrics": 0}
    assert last["/tf"] == pytest.approx(steps * 0.02e9, rel=1e-6)


def test_mcap_all_logs_every_rollout_side_by_side(tmp_path):
    random_policy(tmp_path / "p")
    log, metrics = tmp_path / "all.mcap", tmp_path / "m.json"
    r = subprocess.run(
        [
            str(sb_eval_binary()),
            "--skill",
            "h1_reaching",
            "--policy",
            str(tmp_path / "p"),
            "--rollouts",
            "3",
            "--threads",
            "1",
            "--mcap",
            str(log),
            "--mcap-all",
            "--json",
            str(metrics),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    per_topic, origins = {}, {}
    for topic, schema, _t, data in read_log(log):
        per_topic.setdefault(topic, []).append(data)
        if schema == "foxglove.FrameTransforms":
            k = topic.split("/")[1]
            tfs = {tf["child_frame_id"]: tf for tf in data["transforms"]}
            assert tfs[f"{k}/world"]["parent_frame_id"] == "world"
            assert tfs[f"{k}/pelvis"]["parent_frame_id"] == f"{k}/world"
            assert all(name.startswith(f"{k}/") for name in tfs)
            origins[k] = tfs[f"{k}/world"]["translation"]
    assert set(per_topic) == {f"/rollout_{i}/{s}" for i in range(3) for s in ("tf", "scene", "metrics")}
    # Three distinct floor tiles, 4 m apart on a 2-column grid.
    assert origins == {
        "rollout_0": {"x": 0.0, "y": 0.0, "z": 0.0},
        "rollout_1": {"x": 4.0, "y": 0.0, "z": 0.0},
        "rollout_2": {"x": 0.0, "y": 4.0, "z": 0.0},
    }
    scene = per_topic["/rollout_2/scene"][0]
    assert {e["frame_id"] for e in scene["entities"]} >= {"rollout_2/left_knee_link", "rollout_2/world"}
    # Each rollout's episode is logged whole: the same rollouts as a plain run, one message per step.
    steps = json.loads(metrics.read_text())["env_steps"]
    counts = [len(per_topic[f"/rollout_{i}/metrics"]) - 1 for i in range(3)]
    assert all(c >= 1 for c in counts) and sum(counts) <= steps


def test_mcap_all_needs_mcap():
    r = subprocess.run([str(sb_eval_binary()), "--skill", "h1_reaching", "--mcap-all"], capture_output=True, text=True)
    assert r.returncode != 0 and "--mcap" in r.stderr


def test_mcap_view_draws_the_robot_from_the_log(tmp_path):
    pytest.importorskip("mujoco")
    from skillblender.mcap_view import draw_scene, frame_poses, main, read

    random_policy(tmp_path / "p")
    log = tmp_path / "r.mcap"
    r = subprocess.run(
        [
            str(sb_eval_binary()),
            "--skill",
            "h1_reaching",
            "--policy",
            str(tmp_path / "p"),
            "--rollouts",
            "1",
            "--threads",
            "1",
            "--mcap",
            str(log),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    scenes, transforms, _metrics = read(log)
    frames = frame_poses([transforms[""][0][1]])
    # The pelvis starts 0.98 m up (default pose), the soles on the floor.
    assert frames["pelvis"][0][2] == pytest.approx(0.98, abs=0.03)
    with_robot = draw_scene([scenes[""][0][1]], frames, 160, 120)
    # The same scene with every link frame moved 50 m up: only the floor is left in view.
    lifted = {k: (v[0] + [0, 0, 50], v[1]) if k != "world" else v for k, v in frames.items()}
    without = draw_scene([scenes[""][0][1]], lifted, 160, 120, focus=frames["pelvis"][0])
    assert with_robot.shape == (120, 160, 3) and with_robot.std() > 10
    changed = (np.abs(with_robot.astype(int) - without).max(axis=2) > 30).mean()
    assert 0.03 < changed < 0.6, f"the robot covers {changed:.1%} of the picture"
    out = tmp_path / "view.png"
    assert main([str(log), "--out", str(out), "--time", "0.5"]) == 0 and out.stat().st_size > 10_000
    assert main([str(tmp_path / "p" / "policy.json"), "--out", str(out)]) == 2  # not an MCAP file


def test_foxglove_layout_follows_the_robot_and_plots_each_logged_rollout(tmp_path):
    pytest.importorskip("foxglove.layouts")
    from skillblender.foxglove_layout import main

    random_policy(tmp_path / "p")
    log = tmp_path / "all.mcap"
    r = subprocess.run(
        [
            str(sb_eval_binary()),
            "--skill",
            "h1_reaching",
            "--policy",
            str(tmp_path / "p"),
            "--rollouts",
            "2",
            "--threads",
            "1",
            "--mcap",
            str(log),
            "--mcap-all",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    out = tmp_path / "layout.json"
    assert main([str(log), "--out", str(out)]) == 0
    text = out.read_text()
    lay = json.loads(text)
    assert lay["version"] == 1
    three_d = lay["content"]["items"][0]["content"]
    assert three_d["panelType"] == "ThreeDee" and three_d["config"]["followTf"] == "rollout_0/pelvis"
    assert set(three_d["config"]["topics"]) == {"/rollout_0/scene", "/rollout_1/scene"}
    assert "/rollout_1/metrics.task_error" in text and "blend" not in text


def test_log_readers_refuse_a_file_that_is_not_mcap(tmp_path, capsys):
    from skillblender import foxglove_layout, mcap_view

    bad = tmp_path / "x.mcap"
    bad.write_text('{"not": "mcap"}')
    for tool in (mcap_view, foxglove_layout):
        assert tool.main([str(bad), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1


def test_main_sh_evaluates_every_shipped_policy(tmp_path):
    """scripts/eval_shipped.sh (main.sh's job) runs every shipped policy folder under the env its
    policy.json names, whatever the folder is called (h1_walking_arms is a walking)."""
    sb_eval_binary()
    r = subprocess.run(
        ["bash", "scripts/eval_shipped.sh", "1", str(tmp_path)], cwd=REPO, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr[-2000:]
    shipped = sorted(p.parent.name for p in (REPO / "assets" / "policies").glob("*/policy.json"))
    assert sorted(p.stem for p in tmp_path.glob("*.json")) == shipped
    for name in shipped:
        m = json.loads((tmp_path / f"{name}.json").read_text())
        policy = json.loads((REPO / "assets" / "policies" / name / "policy.json").read_text())
        assert m["env"] == policy["env"] and m["rollouts"] == 1

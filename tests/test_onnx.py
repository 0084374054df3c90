"""ONNX export: a skill and a blender (with its frozen skills) as one graph each, equal to the
shipped format's forward pass within 1e-5 under onnxruntime."""

import json

import numpy as np
import pytest
import skillblender as sb
from skillblender.blend import Skill, blend
from skillblender.export import load_policy
from skillblender.onnx_export import export_onnx
from skillblender.onnx_export import main as onnx_main
from skillblender.paths import policies_dir

ort = pytest.importorskip("onnxruntime")


def _observations(name, n=12):
    env = sb.make(name, num_envs=n, seed=4, threads=1)
    rng = np.random.default_rng(0)
    rows = [env.obs.copy()]
    for _ in range(20):
        env.step((0.3 * rng.normal(size=(n, env.num_actions))).astype(np.float32))
    rows.append(env.obs.copy())
    return np.concatenate(rows)


@pytest.mark.slow
def test_skill_onnx_matches_the_exported_policy(tmp_path):
    src = policies_dir() / "h1_walking"
    path = export_onnx(src, tmp_path / "walking.onnx")
    obs = _observations("h1_walking")
    got = ort.InferenceSession(str(path)).run(None, {"obs": obs})
    assert len(got) == 1 and got[0].shape == (len(obs), 19)
    np.testing.assert_allclose(got[0], load_policy(src)(obs), atol=1e-5)
    # Any batch size (the batch axis is dynamic).
    assert ort.InferenceSession(str(path)).run(None, {"obs": obs[:1]})[0].shape == (1, 19)


@pytest.mark.slow
def test_blender_onnx_carries_its_skills_and_matches_the_blend(tmp_path):
    src = policies_dir() / "far_reach"
    path = export_onnx(src, tmp_path / "far_reach.onnx")
    net = load_policy(src)
    meta = net.meta["blend"]
    skills = [
        Skill(load_policy(src / s["dir"]), s["goal_dim"], s["low"], s["high"], load_policy(src / s["dir"]).obs_dim)
        for s in meta["skills"]
    ]
    obs = _observations("far_reach")
    want = blend(net(obs), obs, meta["task_goal_dim"], skills, 19)
    sess = ort.InferenceSession(str(path))
    assert [o.name for o in sess.get_outputs()] == ["actions", "weights", "subgoals"]
    for g, w in zip(sess.run(None, {"obs": obs}), want):
        np.testing.assert_allclose(g, w, atol=1e-5)


@pytest.mark.slow
def test_cli_writes_next_to_the_policy_and_refuses_a_missing_one(tmp_path, capsys):
    d = tmp_path / "reaching"
    d.mkdir()
    for f in ("policy.json", "policy.safetensors"):
        (d / f).write_bytes((policies_dir() / "h1_reaching" / f).read_bytes())
    assert onnx_main([str(d)]) == 0 and (d / "policy.onnx").stat().st_size > 10_000
    assert json.loads((d / "policy.json").read_text())["env"] == "h1_reaching"
    assert onnx_main([str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert "missing policy file" in err and len(err.strip().splitlines()) == 1


def test_a_blender_that_holds_its_output_is_refused(tmp_path):
    import shutil

    src = tmp_path / "held"
    shutil.copytree(policies_dir() / "far_reach", src)
    meta = json.loads((src / "policy.json").read_text())
    meta["blend"]["hold"] = 5
    (src / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="blend.hold"):
        export_onnx(src, tmp_path / "x.onnx")
    # sb-eval and the binding run it, holding each decision for 5 control steps.
    assert sb.evaluate("far_reach", src, rollouts=1, seed=1, threads=1)["rollouts"] == 1


def test_cli_refusal_is_one_line_with_status_2(tmp_path, capsys):
    assert onnx_main([str(policies_dir() / "box_push"), "--out", str(tmp_path / "b.onnx")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("onnx_export: error:") and err.count("\n") == 1

"""`sb-train task --residual-on`: PPO on one skill's subgoal over a frozen blender, folded into one
blender MLP at export (skillblender/residual.py)."""
import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("rsl_rl")

from skillblender.export import load_policy  # noqa: E402
from skillblender.paths import policies_dir  # noqa: E402
from skillblender.residual import BaseBlender, ResidualBlenderModel  # noqa: E402
from skillblender.train import main as sb_train  # noqa: E402
from tensordict import TensorDict  # noqa: E402

BASE = policies_dir() / "far_reach"


def _model(obs_dim: int, skill: str = "h1_reaching") -> ResidualBlenderModel:
    obs = TensorDict({"policy": torch.zeros(2, obs_dim)}, batch_size=[2])
    return ResidualBlenderModel(obs, {"actor": ["policy"]}, "actor", 6, base=str(BASE), residual_skill=skill,
                                distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.02,
                                                  "std_type": "scalar"})


def test_the_fold_into_one_mlp_outputs_the_base_plus_the_residual_on_the_skills_subgoal():
    base = BaseBlender(BASE)
    obs_dim = base.meta["obs_dim"]
    model = _model(obs_dim)
    x = torch.from_numpy(np.random.default_rng(0).normal(size=(32, obs_dim)).astype(np.float32))
    assert torch.equal(model.mlp(model.get_latent(TensorDict({"policy": x}, batch_size=[32]))), torch.zeros(32, 6))
    torch.manual_seed(0)  # the same residual whatever ran before (outputs grow to ~500 for some draws)
    with torch.no_grad():  # a trained residual: anything but zero
        for p in model.mlp.parameters():
            p.copy_(torch.randn_like(p) * 0.3)
    residual = model.mlp(model.get_latent(TensorDict({"policy": x}, batch_size=[32]))).detach()
    want = base(x)
    want[:, 3:9] += residual  # walking's 3 values, then reaching's 6
    view = model.export_view()
    got = (x - view.obs_normalizer._mean) / (view.obs_normalizer._std + view.obs_normalizer.eps)
    for i, layer in enumerate(view.mlp):
        got = layer(got)
        if i < len(view.mlp) - 1:
            got = torch.nn.functional.elu(got)
    np.testing.assert_allclose(got.detach().numpy(), want.numpy(), atol=1e-4, rtol=1e-5)  # float32 rounding
    assert [f.name for f in view.frozen] == ["h1_walking", "h1_reaching"]


def test_a_skill_the_base_does_not_blend_is_refused():
    with pytest.raises(ValueError, match="not h1_squatting"):
        _model(BaseBlender(BASE).meta["obs_dim"], "h1_squatting")


def test_a_residual_run_trains_and_exports_one_blender_equal_to_its_base_before_the_actor_moves(tmp_path):
    out = tmp_path / "res"
    sb_train(["task", "far_reach", "--out", str(out), "--init-from", str(BASE), "--residual-on", "h1_reaching",
              "--iterations", "2", "--critic-warmup", "2", "--num-envs", "4", "--threads", "1",
              "--torch-threads", "1"])
    meta = json.loads((out / "policy" / "policy.json").read_text())
    base = load_policy(BASE).meta["layers"]  # the base's hidden units, then the residual's 128-128-64
    assert meta["layers"] == [71, base[1] + 128, base[2] + 128, base[3] + 64, 47]
    assert [s["name"] for s in meta["blend"]["skills"]] == ["h1_walking", "h1_reaching"]
    obs = np.random.default_rng(1).normal(size=(16, 71)).astype(np.float32)
    np.testing.assert_allclose(load_policy(out / "policy")(obs), load_policy(BASE)(obs), atol=1e-5)
    cfg = json.loads((out / "config.json").read_text())["train"]["actor"]
    assert cfg["residual_skill"] == "h1_reaching" and (out / "base" / "policy.json").is_file()
    assert cfg["base"] == str((out / "base").resolve())  # the run's own copy, not assets/policies
    # It resumes from its own copy, with no --init-from.
    sb_train(["task", "far_reach", "--out", str(out), "--resume", str(out), "--iterations", "1", "--num-envs", "4",
              "--threads", "1", "--torch-threads", "1"])
    assert len((out / "progress.csv").read_text().strip().splitlines()) == 4


@pytest.mark.parametrize("argv, message", [
    ([], "pass it as --init-from"),
    (["--init-from", str(BASE), "--skills-dir", str(policies_dir())], "drop --skills-dir"),
    (["--init-from", str(policies_dir() / "h1_reaching")], "not a blender"),
])
def test_bad_residual_flags_are_one_line_errors(tmp_path, argv, message):
    with pytest.raises(SystemExit, match=message):
        sb_train(["task", "far_reach", "--out", str(tmp_path / "x"), "--residual-on", "h1_reaching", *argv])

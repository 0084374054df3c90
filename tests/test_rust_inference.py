"""Rust inference (crates/sb-blend) against torch on every shipped policy network, at batch sizes
that hit each edge of the kernels (one row, a partial 12-row tile, many blocks over two threads)."""

import subprocess
from pathlib import Path

import numpy as np
import pytest
from mlp_reference import policy_forward

torch = pytest.importorskip("torch")
REPO = Path(__file__).resolve().parents[1]
POLICIES = sorted(p.parent for p in (REPO / "assets" / "policies").glob("*/policy.json"))


@pytest.fixture(scope="module")
def act_exe():
    subprocess.run(["cargo", "build", "-q", "--release", "-p", "sb-blend", "--example", "act"], cwd=REPO, check=True)
    return REPO / "target" / "release" / "examples" / "act"


# box_push's torch reference rebuilds its memory and gate blend: tens of seconds.
@pytest.mark.parametrize(
    "policy",
    [pytest.param(p, marks=pytest.mark.slow) if p.name == "box_push" else p for p in POLICIES],
    ids=[p.name for p in POLICIES],
)
def test_rust_matches_torch_on_shipped_policy(policy, act_exe):
    from skillblender.export import load_policy

    p = load_policy(policy)
    rng = np.random.default_rng(0)
    torch.set_num_threads(1)
    for batch in (1, 13, 1024):
        # Observations spread as the training data was: the normaliser's mean ± 2 std.
        obs = (p.mean + 2.0 * p.std * rng.standard_normal((batch, p.obs_dim))).astype(np.float32)
        out = subprocess.run([act_exe, policy, str(batch), "2"], input=obs.tobytes(), capture_output=True, check=True)
        rust = np.frombuffer(out.stdout, np.float32).reshape(batch, -1)
        exact = policy_forward(policy, obs, dtype=torch.float64)
        # Both float32 passes round, by how much depends on the network: at batch 1024 torch
        # itself strays 3.6e-6 from the float64 pass on far_reach's blender, 1.3e-5 and 2.2e-5 on two
        # BoxPush blenders with goal-passthrough units, so a fixed 1e-5 between Rust and torch was
        # float32's own noise (it failed on the latter). Rust's error against float64 is held to
        # 1e-5 or 10 × torch's own, whichever is larger (Rust was 3 × at batch 13 on BoxPush: its
        # kernel sums in another order); a kernel defect (a wrong tile edge, a missed row) is off by
        # orders more. Relative beyond 1: a blender's saturated weight logits reach ~100.
        scale = np.maximum(1.0, np.abs(exact))
        err = float((np.abs(rust - exact) / scale).max())
        err_torch = float((np.abs(policy_forward(policy, obs) - exact) / scale).max())
        assert err <= max(1e-5, 10.0 * err_torch), (
            f"{policy.name} batch {batch}: max |rust − float64| / max(1, |float64|) = {err:.2e} "
            f"(torch float32: {err_torch:.2e})"
        )


def test_act_refuses_a_short_input(act_exe):
    r = subprocess.run([act_exe, POLICIES[0], "4", "1"], input=b"\0" * 12, capture_output=True)
    assert r.returncode == 2 and b"expected 4" in r.stderr

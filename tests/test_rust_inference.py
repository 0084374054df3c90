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


@pytest.mark.parametrize("policy", POLICIES, ids=[p.name for p in POLICIES])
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
        want = policy_forward(policy, obs)
        # Relative beyond 1: float32 sums of 512 products differ by rounding in proportion to their
        # size, and a blender's saturated weight logits reach ~100.
        err = float((np.abs(rust - want) / np.maximum(1.0, np.abs(want))).max())
        assert err <= 1e-5, f"{policy.name} batch {batch}: max |rust − torch| / max(1, |torch|) = {err:.2e}"


def test_act_refuses_a_short_input(act_exe):
    r = subprocess.run([act_exe, POLICIES[0], "4", "1"], input=b"\0" * 12, capture_output=True)
    assert r.returncode == 2 and b"expected 4" in r.stderr

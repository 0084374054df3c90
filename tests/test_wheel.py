"""A wheel built with the default (portable) flags installs into a fresh virtual environment outside
the checkout and works there with numpy alone: it builds an env, steps it, and loads and runs a
shipped policy (no torch, no safetensors). The assets come from `SKILLBLENDER_ASSETS`."""

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # builds and installs a wheel: minutes

REPO = Path(__file__).resolve().parents[1]

USE = textwrap.dedent("""
    import sys
    import numpy as np
    import skillblender as sb
    from skillblender.export import load_policy
    assert "site-packages" in sb.__file__, sb.__file__
    env = sb.make("h1_walking", num_envs=4, seed=0)
    obs, *_ = env.reset()
    from skillblender.paths import policies_dir
    policy = load_policy(policies_dir() / "h1_walking")
    for _ in range(5):
        obs, priv, rew, done, info = env.step(policy(obs))
    assert np.isfinite(obs).all() and obs.shape == (4, env.num_obs)
    assert "torch" not in sys.modules and "safetensors" not in sys.modules
    for missing in ("torch", "safetensors"):
        try:
            __import__(missing)
        except ImportError:
            pass
        else:
            raise AssertionError(f"{missing} is installed in the fresh venv")
    print("wheel ok")
""")


def test_a_portable_wheel_installs_and_runs_outside_the_checkout(tmp_path):
    maturin = shutil.which("maturin") or str(Path(sys.executable).parent / "maturin")
    if not Path(maturin).exists():
        pytest.skip("maturin not installed")
    # The default flags (.cargo/config.toml), not this machine's (scripts/env.sh); its own target
    # directory, so the checkout's native build is left alone; the light wheel-check profile
    # (Cargo.toml): the packaging is under test here, not the optimiser.
    env = {k: v for k, v in os.environ.items() if k not in ("RUSTFLAGS", "CARGO_BUILD_RUSTFLAGS")}
    dist = tmp_path / "dist"
    subprocess.run(
        [
            maturin,
            "build",
            "--profile",
            "wheel-check",
            "-q",
            "-o",
            str(dist),
            "--target-dir",
            str(REPO / "target" / "wheel"),
        ],
        cwd=REPO,
        check=True,
        env=env,
    )
    (wheel,) = dist.glob("skillblender-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run(
        [str(python), "-m", "pip", "install", "-q", str(wheel)], check=True, env=dict(env, PIP_NO_CACHE_DIR="1")
    )
    out = subprocess.run(
        [str(python), "-c", USE],
        cwd=tmp_path,
        check=True,
        capture_output=True,
        text=True,
        env=dict(env, SKILLBLENDER_ASSETS=str(REPO / "assets"), PYTHONPATH=""),
    )
    assert "wheel ok" in out.stdout

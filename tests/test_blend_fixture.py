"""The Rust inference fixture (crates/sb-blend/tests/data) really is what torch computes."""
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
DATA = Path(__file__).resolve().parents[1] / "crates" / "sb-blend" / "tests" / "data"


def test_fixture_outputs_are_torchs():
    spec = importlib.util.spec_from_file_location("make_fixture", DATA / "make_fixture.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    from safetensors.torch import load_file

    io = json.loads((DATA / "tiny_io.json").read_text())
    t = load_file(str(DATA / "tiny_policy" / "policy.safetensors"))
    got = mod.torch_forward(t, np.array(io["obs"], np.float32), 0.01)
    np.testing.assert_allclose(got, np.array(io["actions"], np.float32), atol=1e-6)


def test_numpy_loader_matches_torch_on_the_fixture():
    from skillblender.export import load_policy

    io = json.loads((DATA / "tiny_io.json").read_text())
    p = load_policy(DATA / "tiny_policy")
    np.testing.assert_allclose(p(np.array(io["obs"], np.float32)), np.array(io["actions"]), atol=1e-5)

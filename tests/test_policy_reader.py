"""Loading a policy needs numpy only: `read_safetensors` reads exactly what the safetensors package
reads, refuses malformed files clearly, and `load_policy` works with safetensors unavailable."""

import glob
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from skillblender.export import PolicyError, load_policy, read_safetensors

REPO = Path(__file__).resolve().parents[1]
FILES = sorted(glob.glob(str(REPO / "assets/policies/**/*.safetensors"), recursive=True))


@pytest.mark.parametrize("path", FILES[:4])
def test_same_tensors_as_the_safetensors_package(path):
    load_file = pytest.importorskip("safetensors.numpy").load_file
    a, b = load_file(path), read_safetensors(path)
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k])


def test_malformed_files_are_refused(tmp_path):
    src = REPO / "assets/policies/h1_reaching"
    for name, data in (
        ("truncated", (src / "policy.safetensors").read_bytes()[:-100]),
        ("tiny", b"\x01\x02"),
        ("bad header", (10**9).to_bytes(8, "little") + b"{}"),
    ):
        d = tmp_path / name.replace(" ", "_")
        d.mkdir()
        (d / "policy.json").write_text((src / "policy.json").read_text())
        (d / "policy.safetensors").write_bytes(data)
        with pytest.raises(PolicyError, match="corrupted weights"):
            load_policy(d)


def test_load_policy_without_the_safetensors_package():
    code = (
        "import sys; sys.modules['safetensors'] = None; sys.modules['torch'] = None\n"
        "import numpy as np; from skillblender.export import load_policy\n"
        f"p = load_policy({str(REPO / 'assets/policies/h1_walking')!r})\n"
        "print(p(np.zeros((2, p.obs_dim), np.float32)).shape)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "(2, 19)"


def test_assets_are_found_through_the_environment_variable(tmp_path):
    """SKILLBLENDER_ASSETS points both Python and sb-eval at an assets folder outside the checkout."""
    import os
    import shutil

    from test_sb_eval_mcap import sb_eval_binary

    assets = tmp_path / "assets"
    shutil.copytree(REPO / "assets" / "h1", assets / "h1")
    shutil.copytree(REPO / "assets" / "policies" / "h1_reaching", assets / "policies" / "h1_reaching")
    env = dict(os.environ, SKILLBLENDER_ASSETS=str(assets))
    code = "from skillblender.paths import default_urdf, policies_dir; print(default_urdf()); print(policies_dir())"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.stdout.split() == [str(assets / "h1" / "h1.urdf"), str(assets / "policies")]
    r = subprocess.run(
        [str(sb_eval_binary()), "--skill", "h1_reaching", "--rollouts", "1"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 0, r.stderr
    (assets / "policies" / "h1_reaching" / "policy.json").unlink()  # sb-eval must read this copy
    r = subprocess.run(
        [str(sb_eval_binary()), "--skill", "h1_reaching", "--rollouts", "1"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 2 and str(assets) in r.stderr


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"activation": "tanh"}, "activation"),
        ({"layers": [69.0, 19]}, "expected usize"),
        ({"normalizer_eps": 1e39}, "normalizer_eps"),
    ],
)
def test_both_loaders_refuse_what_the_rust_loader_refuses(tmp_path, change, needle):
    """One schema: the Python loader applies the Rust loader's rules (tanh would be computed as
    ELU, a float layer width or an infinite eps would load silently otherwise)."""
    import json
    import shutil

    from skillblender.export import PolicyError, load_policy
    from skillblender.paths import policies_dir

    d = tmp_path / "p"
    shutil.copytree(policies_dir() / "h1_reaching", d)
    meta = json.loads((d / "policy.json").read_text())
    meta.update(change)
    (d / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(PolicyError, match=needle):
        load_policy(d)

"""The source distribution builds anywhere: it carries the licences, the README, the robot and the
shipped policies, and the vendored rapier that its `[patch.crates-io]` points at. Every script builds
with the same Rust flags."""

import json
import re
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_sdist_is_complete(tmp_path):
    maturin = shutil.which("maturin") or str(Path(sys.executable).parent / "maturin")
    if not Path(maturin).exists():
        pytest.skip("maturin not installed")
    subprocess.run([maturin, "sdist", "-o", str(tmp_path)], cwd=REPO, check=True, capture_output=True)
    (sdist,) = tmp_path.glob("skillblender-*.tar.gz")
    with tarfile.open(sdist) as t:
        names = {n.split("/", 1)[1] for n in t.getnames() if "/" in n}
        t.extractall(tmp_path / "x", filter="data")
    for f in (
        "LICENSE-MIT",
        "LICENSE-APACHE",
        "README.md",
        "assets/h1/h1.urdf",
        "assets/policies/h1_walking/policy.json",
        "vendor/rapier3d/Cargo.toml",
        "pyproject.toml",
    ):
        assert f in names, f"the sdist lacks {f}"
    root = next((tmp_path / "x").iterdir())
    meta = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--offline"],
        cwd=root,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    rapier = [p["manifest_path"] for p in json.loads(meta)["packages"] if p["name"] == "rapier3d"]
    assert rapier == [str(root / "vendor" / "rapier3d" / "Cargo.toml")]


def test_every_script_that_builds_uses_the_shared_rust_flags():
    """A build made with other flags computes slightly different numbers (and rebuilds the whole
    tree), so every script that runs cargo or maturin sources scripts/env.sh first."""
    scripts = [*sorted((REPO / "scripts").glob("*.sh")), REPO / ".ci" / "run"]
    for path in scripts:
        text = path.read_text()
        lines = [ln.split("#")[0] for ln in text.splitlines()]
        builds = [i for i, ln in enumerate(lines) if re.search(r"\b(cargo|maturin)\b", ln)]
        sources = [i for i, ln in enumerate(lines) if re.search(r"^\s*(source|\.) scripts/env\.sh", ln)]
        if builds:
            assert sources and sources[0] < builds[0], f"{path.name} builds without scripts/env.sh's flags"

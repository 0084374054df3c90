"""Where the shipped assets live (inside a source checkout, or next to an installed package)."""
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def repo_root() -> Path:
    """The source checkout this package was built from (assets, policies)."""
    for p in [_PKG, *_PKG.parents]:
        if (p / "assets" / "h1" / "h1.urdf").is_file():
            return p
    raise FileNotFoundError(
        "cannot find assets/h1/h1.urdf above the skillblender package; "
        "pass urdf=... explicitly or install from a source checkout (pip install -e .)")


def default_urdf() -> Path:
    return repo_root() / "assets" / "h1" / "h1.urdf"


def policies_dir() -> Path:
    return repo_root() / "assets" / "policies"

"""Where the shipped assets live (inside a source checkout, or next to an installed package)."""

import os
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def assets_dir() -> Path:
    """The `assets/` folder (robot, shipped policies): `$SKILLBLENDER_ASSETS` if set, else the one
    above this package (a source checkout or an editable install)."""
    env = os.environ.get("SKILLBLENDER_ASSETS")
    if env:
        return Path(env)
    for p in [_PKG, *_PKG.parents]:
        if (p / "assets" / "h1" / "h1.urdf").is_file():
            return p / "assets"
    raise FileNotFoundError(
        "cannot find assets/h1/h1.urdf above the skillblender package; set SKILLBLENDER_ASSETS to a "
        "checkout's assets/ folder, pass urdf=... explicitly, or install from a source checkout (pip install -e .)"
    )


def default_urdf() -> Path:
    return assets_dir() / "h1" / "h1.urdf"


def policies_dir() -> Path:
    return assets_dir() / "policies"

"""`evaluate()`: the evaluation protocols of `sb-eval` on a frozen policy, through the binding (one
implementation, Rust `sb_blend::eval`), so Python and `sb-eval` report the same numbers for the same
seed. The command line is `python -m skillblender.evaluate_skill`."""

from __future__ import annotations

import json
import numbers
from pathlib import Path

from . import _native
from .env import check_seed
from .paths import default_urdf, policies_dir


def evaluate(
    env: str,
    policy: str | Path | None = None,
    *,
    rollouts: int = 20,
    seed: int = 0,
    threads: int | None = None,
    command: tuple[float, float] | None = None,
    command_grid: bool = False,
    skills_dir: str | Path | None = None,
) -> dict:
    """Metrics of `policy` (a directory; default the shipped one; `"scripted"` for a task's scripted
    blender over the skills in `skills_dir`) on `env`, as `sb-eval --json` writes them.

    `command`: walking (vx, vy) held fixed, heading 0; `command_grid`: walking's command-grid
    protocol. Raises ValueError (bad arguments, a policy trained on another env, a diverged policy),
    KeyError (unknown env) or OSError (unreadable files)."""
    check_seed(seed)
    for name, value, least in (("rollouts", rollouts, 1), ("threads", threads, 1)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least):
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if policy is None:
        policy = policies_dir() / env
    scripted = str(policy) == "scripted"
    if scripted and skills_dir is None:
        skills_dir = policies_dir()
    out = _native.evaluate(
        env,
        str(default_urdf()),
        str(policy),
        rollouts,
        seed,
        threads,
        None if command is None else tuple(float(c) for c in command),
        command_grid,
        None if skills_dir is None else str(skills_dir),
    )
    return json.loads(out)


def plot_command_grid(metrics: dict, path: str | Path) -> Path:
    """Heat maps of a command-grid evaluation (`evaluate(..., command_grid=True)` or `sb-eval
    --commands grid --json`): per grid command, the bias of the tracking, mean(v) − cmd for vx, vy
    (m/s) and ωz (rad/s) (red: above the command, blue: below), one column per commanded ωz, with
    the falls under each command. Needs matplotlib (the `train` extra)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    grid = metrics.get("commands")
    if not grid:
        raise ValueError("these metrics hold no command grid (evaluate walking with command_grid=True)")
    cells = grid["cells"]
    if any("velocity_mean" not in c for c in cells):
        raise ValueError(
            "these metrics have no per-command velocity_mean (written by an older sb-eval): evaluate again"
        )
    vxs = sorted({c["command"][0] for c in cells})
    vys = sorted({c["command"][1] for c in cells})
    wzs = sorted({c["command"][2] for c in cells})
    rows = [(0, "mean vx − cmd (m/s)", 0.4), (1, "mean vy − cmd (m/s)", 0.4), (2, "mean ωz − cmd (rad/s)", 0.4)]
    fig, axes = plt.subplots(len(rows), len(wzs), figsize=(3.2 * len(wzs), 3.0 * len(rows)), squeeze=False)
    for r, (key, label, vmax) in enumerate(rows):
        for col, wz in enumerate(wzs):
            img = np.full((len(vys), len(vxs)), np.nan)
            falls = np.zeros_like(img)
            for c in cells:
                if c["command"][2] == wz:
                    i, j = vys.index(c["command"][1]), vxs.index(c["command"][0])
                    m = c["velocity_mean"][key]
                    img[i, j] = np.nan if m is None else m - c["command"][key]
                    falls[i, j] = c["falls"]
            ax = axes[r][col]
            im = ax.imshow(img, origin="lower", cmap="RdBu_r", vmin=-vmax, vmax=vmax, aspect="auto")
            for i in range(len(vys)):
                for j in range(len(vxs)):
                    text = "–" if np.isnan(img[i, j]) else f"{img[i, j]:+.2f}"
                    if falls[i, j]:
                        text += f"\n{int(falls[i, j])} fell"
                    ax.text(
                        j,
                        i,
                        text,
                        ha="center",
                        va="center",
                        fontsize=7,
                        color="black" if np.isnan(img[i, j]) or abs(img[i, j]) < 0.6 * vmax else "white",
                    )
            ax.set_xticks(range(len(vxs)), [f"{v:g}" for v in vxs])
            ax.set_yticks(range(len(vys)), [f"{v:g}" for v in vys])
            ax.set_xlabel("commanded vx (m/s)")
            if col == 0:
                ax.set_ylabel(f"{label}\ncommanded vy (m/s)")
            ax.set_title(f"ωz = {wz:g} rad/s", fontsize=9)
            if col == len(wzs) - 1:
                fig.colorbar(im, ax=ax, fraction=0.046)
    fig.suptitle(
        f"{metrics.get('env', '')} command grid, {metrics['rollouts']} rollouts: bias per command\nmean errors "
        f"|vx − cmd| {grid['vx_error']:.3f}, |vy − cmd| {grid['vy_error']:.3f} m/s, "
        f"|ωz − cmd| {grid['yaw_rate_error']:.3f} rad/s; {metrics['falls']} fell",
        fontsize=10,
    )
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

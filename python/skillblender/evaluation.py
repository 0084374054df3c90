"""`evaluate()`: the evaluation protocols of `sb-eval` on a frozen policy, through the binding (one
implementation, Rust `sb_blend::eval`), so Python and `sb-eval` report the same numbers for the same
seed. The command line is `python -m skillblender.evaluate_skill`."""
from __future__ import annotations

import json
from pathlib import Path

from . import _native
from .paths import default_urdf, policies_dir


def evaluate(env: str, policy: str | Path | None = None, *, rollouts: int = 20, seed: int = 0,
             threads: int | None = None, command: tuple[float, float] | None = None, command_grid: bool = False,
             skills_dir: str | Path | None = None) -> dict:
    """Metrics of `policy` (a directory; default the shipped one; `"scripted"` for a task's scripted
    blender over the skills in `skills_dir`) on `env`, as `sb-eval --json` writes them.

    `command`: walking (vx, vy) held fixed, heading 0; `command_grid`: walking's command-grid
    protocol. Raises ValueError (bad arguments, a policy trained on another env, a diverged policy),
    KeyError (unknown env) or OSError (unreadable files)."""
    if policy is None:
        policy = policies_dir() / env
    scripted = str(policy) == "scripted"
    if scripted and skills_dir is None:
        skills_dir = policies_dir()
    out = _native.evaluate(env, str(default_urdf()), str(policy), rollouts, seed, threads,
                           None if command is None else tuple(float(c) for c in command), command_grid,
                           None if skills_dir is None else str(skills_dir))
    return json.loads(out)

"""Tasks and skills declared as data, without Rust or a rebuild (docs/tasks.md): a JSON spec that the
Rust core checks whole and registers (crates/sb-sim/src/envs/declared.rs). Once declared, a task is known by
its name to `make`, `evaluate`, the training configs and `gymnasium.make("skillblender/<name>-v0")`. For
the command-line tools (`sb-train task`, `sb-eval --task`), list its file in `SKILLBLENDER_TASKS`.

    import skillblender as sb
    name = sb.declare_task("examples/tasks/shelf_reach.json")
    env = sb.make(name, num_envs=16)
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from . import _native, configs


def declare_task(spec: dict | str | os.PathLike) -> str:
    """Declares a task (or, with `"kind": "skill"`, a skill) from a dict, JSON text, or the path of a
    .json file, and returns its name. ValueError (one line: what is wrong) if the declaration is
    refused; nothing is registered then. Declaring the same name again with the same spec is a no-op."""
    name = _native.declare_task(_text(spec))
    configs.add_declared(name)
    gym = sys.modules.get("skillblender.gym")  # registered with gymnasium too, if it is in use
    if gym is not None:
        gym.register_envs()
    return name


def declare_skill(spec: dict | str | os.PathLike) -> str:
    """Declares a skill (a declaration with `"kind": "skill"`, docs/tasks.md) as `declare_task` does;
    a declaration of another kind is refused before anything is registered."""
    text = _text(spec)
    try:
        kind = json.loads(text).get("kind", "task")
    except (json.JSONDecodeError, AttributeError):
        kind = None  # the Rust check says what is wrong with it
    if kind not in ("skill", None):
        raise ValueError(f'task declaration: a skill declaration says "kind": "skill", this one {kind!r}')
    return declare_task(text)


def _text(spec: dict | str | os.PathLike) -> str:
    if isinstance(spec, dict):
        text = json.dumps(spec)
    elif isinstance(spec, os.PathLike) or (isinstance(spec, str) and not spec.lstrip().startswith("{")):
        try:
            text = Path(spec).read_text()
        except OSError as e:
            raise ValueError(f"task declaration {spec}: {e.strerror or e}") from None
    elif isinstance(spec, str):
        text = spec
    else:
        raise TypeError(f"a task declaration is a dict, JSON text or a path, got {type(spec).__name__}")
    return text


def declare_beside(folder: str | os.PathLike) -> str | None:
    """Declares the task of a run or policy folder from its `task.json` (sb-train writes one beside
    a declared task's run and exports, so they need no SKILLBLENDER_TASKS); None if it has none."""
    f = Path(folder) / "task.json"
    return declare_task(f) if f.is_file() else None

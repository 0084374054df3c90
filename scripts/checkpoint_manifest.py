"""The manifest of checkpoints/ (name, iteration, env steps, size, sha256, resume command), written
between the markers of checkpoints/README.md. `--check` (scripts/lint.sh) fails if the README's
manifest is not the one the files give, so a replaced checkpoint cannot leave a stale entry.

    python scripts/checkpoint_manifest.py [--check]
"""

from __future__ import annotations

import csv
import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "checkpoints"
README = ROOT / "README.md"
BEGIN, END = "<!-- manifest: begin (scripts/checkpoint_manifest.py) -->", "<!-- manifest: end -->"


def rows() -> list[str]:
    out = [
        "| run | iteration | env steps | checkpoint.pt | sha256 (first 16) | resume |",
        "|---|---|---|---|---|---|",
    ]
    for ckpt in sorted(ROOT.glob("*/checkpoint.pt")):
        run = ckpt.parent
        meta = json.loads((run / "config.json").read_text())
        with open(run / "progress.csv") as f:
            last = list(csv.DictReader(f))[-1]
        # A task run: a blender actor, or a Tables row of a task (`variant`, e.g. flat PPO).
        task = meta["train"]["actor"]["class_name"].startswith("skillblender.") or "variant" in meta["train"]
        kind = "task" if task else "skill"
        digest = hashlib.sha256(ckpt.read_bytes()).hexdigest()[:16]
        resume = (
            f"`cp -r checkpoints/{run.name} runs/{run.name} && sb-train {kind} {meta['skill']} "
            f"--out runs/{run.name} --resume runs/{run.name} --iterations N`"
        )
        out.append(
            f"| `{run.name}` | {int(last['iteration']):,} | {int(last['env_steps']) / 1e6:.2f} M "
            f"| {ckpt.stat().st_size / 2**20:.1f} MiB | `{digest}` | {resume} |"
        )
    return out


def main(argv: list[str]) -> int:
    text = README.read_text()
    if BEGIN not in text or END not in text:
        print(f"checkpoint_manifest: error: {README} has no manifest markers", file=sys.stderr)
        return 2
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = head + BEGIN + "\n" + "\n".join(rows()) + "\n" + END + tail
    if "--check" in argv:
        if new != text:
            print(
                "checkpoint_manifest: checkpoints/README.md is stale: run python scripts/checkpoint_manifest.py",
                file=sys.stderr,
            )
            return 1
        return 0
    README.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

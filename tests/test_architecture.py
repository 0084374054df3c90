"""ARCHITECTURE.md stays true: every repository path it names exists, and every symbol it quotes
from a Rust or Python file is defined there."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TEXT = (ROOT / "ARCHITECTURE.md").read_text()


def test_every_path_it_names_exists():
    paths = set(re.findall(r"`((?:crates|python|vendor|bench|assets|docs|tests)/[^`\s]+?)/?`", TEXT))
    paths = {p for p in paths if "<" not in p}  # placeholders such as assets/policies/<name>
    assert len(paths) > 30
    missing = [p for p in sorted(paths) if not (ROOT / p).exists()]
    assert not missing, f"ARCHITECTURE.md names paths that do not exist: {missing}"


def test_the_types_and_functions_it_names_exist():
    symbols = {
        "crates/sb-sim/src/envs/goals.rs": ["pub struct GoalEncoding"],
        "crates/sb-sim/src/envs/kind.rs": ["pub enum EnvKind"],
        "crates/sb-sim/src/envs/skills.rs": ["pub enum Skill", "pub fn spec("],
        "crates/sb-sim/src/envs/tasks.rs": ["pub enum Task", "pub fn spec("],
        "crates/sb-sim/src/envs/spec.rs": [
            "pub struct EnvSpec",
            "pub struct SkillSpec",
            "pub struct TaskSpec",
            "const fn term(",
        ],
        "crates/sb-sim/src/envs/skills/walking.rs": ["pub const SPEC: SkillSpec"],
        "crates/sb-sim/src/envs/tasks/box_push.rs": ["pub const SPEC: TaskSpec"],
        "crates/sb-sim/src/envs/env.rs": ["pub fn step(", "pub fn reset("],
        "crates/sb-sim/src/world.rs": ["pub fn set_action(", "pub fn step_control("],
        "python/skillblender/rsl.py": ["class RslRlEnv", "class BlendingEnv"],
        "python/skillblender/configs.py": ["SKILLS", "TASKS"],
    }
    for path, needles in symbols.items():
        src = (ROOT / path).read_text()
        for n in needles:
            assert n in src, f"{path} has no {n!r}, which ARCHITECTURE.md relies on"


def test_reference_citations_name_sections_that_exist():
    """The code cites the official implementation's facts as `docs/reference.md §N`: each cited
    section is a heading there, and nothing cites the private notes it was written from."""
    ref = (ROOT / "docs" / "reference.md").read_text()
    headings = set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)[. ]", ref, flags=re.M))
    cited, private = set(), []
    for path in [
        *ROOT.glob("crates/*/src/**/*.rs"),
        *ROOT.glob("python/skillblender/*.py"),
        *ROOT.glob("docs/*.md"),
        *ROOT.glob("tests/*.py"),
        ROOT / "README.md",
        ROOT / "assets/h1/README.md",
    ]:
        text = path.read_text()
        for m in re.finditer(r"docs/reference\.md §(\d+(?:\.\d+)?)", text):
            cited.add((m.group(1), path.name))
        if "reference-spec" in text and path.name != "test_architecture.py":
            private.append(str(path.relative_to(ROOT)))
    assert len(cited) > 15
    missing = sorted(c for c in cited if c[0] not in headings)
    assert not missing, f"cited sections missing from docs/reference.md: {missing}"
    assert not private, f"these cite the private spec file: {private}"

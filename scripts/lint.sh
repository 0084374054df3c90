#!/usr/bin/env bash
# The house style, checked: rustfmt (rustfmt.toml), clippy with warnings as errors
# ([workspace.lints] in Cargo.toml), ruff's lint and format ([tool.ruff] in pyproject.toml).
# CI runs it before the tests.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -q -- -D warnings
.venv/bin/python -m ruff check python tests bench scripts
.venv/bin/python -m ruff format --check python tests bench scripts
.venv/bin/python scripts/checkpoint_manifest.py --check

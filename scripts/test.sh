#!/usr/bin/env bash
# The test suite: Rust (simulator, physics facts, envs) and Python (binding, training, export).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
cargo test --workspace
.venv/bin/python -m pytest -q tests

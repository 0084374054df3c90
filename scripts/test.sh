#!/usr/bin/env bash
# The test suite: Rust (simulator, physics facts, envs) and Python (binding, training, export).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
cargo test --workspace
# Test files spread over up to four worker processes (pytest-xdist), a file's tests in one worker:
# the minutes-long ones (the wheel build, Ray clusters, subprocess training) overlap.
.venv/bin/python -m pytest -q --numprocesses "$(( $(nproc) < 4 ? $(nproc) : 4 ))" --dist loadfile tests

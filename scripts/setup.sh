#!/usr/bin/env bash
# Sets up a fresh machine: a virtual environment in .venv with the skillblender package (Rust core
# built by maturin, release mode) and its training, test, rendering and Ray dependencies. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
PY=${PYTHON:-python3}
# pip's wheel cache would hold a second copy of torch's CUDA wheel set (~3 GB) that is never reused
# on a fresh machine; .ci/run then peaks at 8.2 GB of disk (measured).
export PIP_NO_CACHE_DIR=1
if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q maturin
# `pip install .` builds the pyo3 extension with maturin (release) and installs the package.
.venv/bin/python -m pip install -q -e ".[train,test,render,ray]"
# sb-eval and sb-stand with the extension's flags (env.sh), on PATH once the venv is active. One
# cargo call: both binaries link in parallel over one feature resolution (a separate
# `cargo run -p sb-sim` resolves sb-sim's features alone and recompiles part of the tree).
cargo build --release -q -p sb-blend --bin sb-eval -p sb-sim --bin sb-stand
ln -sf "$PWD/target/release/sb-eval" .venv/bin/sb-eval
ln -sf "$PWD/target/release/sb-stand" .venv/bin/sb-stand
echo "setup done: activate with 'source .venv/bin/activate'"

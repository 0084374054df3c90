#!/usr/bin/env bash
# Fresh machine → results: sets everything up, then runs the main job, an evaluation of every
# shipped skill policy (assets/policies/*) with the protocol of docs/deviations.md, followed by the
# 10-s standing demo of the simulator.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
for dir in assets/policies/h1_*/; do
    [ -f "$dir/policy.json" ] || continue
    skill=$(basename "$dir")
    echo "== evaluating the shipped $skill policy (20 episodes)"
    .venv/bin/python -m skillblender.evaluate_skill "$skill" --episodes 20
done
echo "== standing demo (stiff gains, no policy)"
cargo run --release -q --bin sb-stand

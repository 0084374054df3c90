#!/usr/bin/env bash
# Fresh machine → results: sets everything up, then runs the main job: `sb-eval` on every shipped
# policy (scripts/eval_shipped.sh: skills and task blenders, assets/policies/*), which prints the
# paper's metrics table and writes a JSON file and an MCAP log under runs/eval/. Ends with the 10-s
# standing demo of the simulator.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh  # the same Rust flags as every script
bash scripts/setup.sh  # also builds target/release/sb-eval and sb-stand with the extension's flags
bash scripts/eval_shipped.sh 20 runs/eval
echo "== standing demo (stiff gains, no policy)"
target/release/sb-stand

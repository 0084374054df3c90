#!/usr/bin/env bash
# `sb-eval` on every shipped policy folder (assets/policies/*/): skills, blenders and the Tables'
# rows alike, each under the env its policy.json names. Prints the paper's metrics table per policy
# and writes a JSON file and an MCAP log (open it in Foxglove, docs/foxglove.md) per policy.
# Usage: scripts/eval_shipped.sh [ROLLOUTS (20)] [OUT (runs/eval)]
set -euo pipefail
cd "$(dirname "$0")/.."
rollouts=${1:-20}
out=${2:-runs/eval}
mkdir -p "$out"
for dir in assets/policies/*/; do
    [ -f "$dir/policy.json" ] || continue
    name=$(basename "$dir")
    # The env and its kind (skill or task) come from the policy, not from the folder's name.
    read -r kind env < <(.venv/bin/python -c 'import json, sys
from skillblender import env_spec
env = json.load(open(sys.argv[1]))["env"]
print(env_spec(env)["kind"], env)' "$dir/policy.json")
    extra=()
    [ "$env" = h1_walking ] && extra=(--command 1,0)
    echo "== sb-eval: shipped $name ($kind $env), $rollouts rollouts"
    ./target/release/sb-eval "--$kind" "$env" --policy "$dir" --rollouts "$rollouts" --seed 0 "${extra[@]}" \
        --json "$out/$name.json" --mcap "$out/$name.mcap"
done

#!/usr/bin/env bash
# Fresh machine → results: sets everything up, then runs the main job: `sb-eval` on every shipped
# skill policy and every shipped task blender (assets/policies/*), which prints the paper's metrics
# table and writes a JSON file and an MCAP log (open it in Foxglove, docs/foxglove.md) under
# runs/eval/. Ends with the 10-s standing demo of the simulator.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh  # builds target/release/sb-eval with scripts/env.sh's flags, as the extension
mkdir -p runs/eval
for dir in assets/policies/h1_*/; do
    [ -f "$dir/policy.json" ] || continue
    skill=$(basename "$dir")
    extra=()
    [ "$skill" = h1_walking ] && extra=(--command 1,0)
    echo "== sb-eval: shipped $skill policy, 20 rollouts"
    ./target/release/sb-eval --skill "$skill" --rollouts 20 --seed 0 "${extra[@]}" \
        --json "runs/eval/$skill.json" --mcap "runs/eval/$skill.mcap"
done
for dir in assets/policies/*/; do
    name=$(basename "$dir")
    case "$name" in h1_*) continue ;; esac
    [ -f "$dir/policy.json" ] || continue
    # <task>/ is the shipped (distilled) blender, <task>-rl/ the one trained by PPO from the reward.
    task=$(.venv/bin/python -c 'import json, sys; print(json.load(open(sys.argv[1]))["env"])' "$dir/policy.json")
    echo "== sb-eval: shipped $name blender over its frozen skills, 20 rollouts"
    ./target/release/sb-eval --task "$task" --policy "$dir" --rollouts 20 --seed 0 \
        --json "runs/eval/$name.json" --mcap "runs/eval/$name.mcap"
done
echo "== standing demo (stiff gains, no policy)"
cargo run --release -q -p sb-sim --bin sb-stand

#!/usr/bin/env bash
# The committed runs of results/runs/: the oracle, and the noop and random floors, on every
# task at the default preset, 10 episodes per split (seeds 0-9). The oracle run computes
# and caches the references that the two floors reuse. Wall times go to runs/timings.tsv.
#
#   bash results/make_runs.sh            # all tasks
#   bash results/make_runs.sh corner     # one task
set -euo pipefail
cd "$(dirname "$0")/.."
tasks=("${@:-corner triangle half tshirt trousers}")
for task in ${tasks[@]}; do
  for method in oracle noop random; do
    out="results/runs/$method-$task-default"
    start=$(date +%s)
    harness eval --method "$method" --task "$task" --episodes 10 --workers 2 \
      --out "$out" --no-progress
    printf '%s\t%s\t%s\n' "$method" "$task" "$(( $(date +%s) - start ))" \
      >> results/runs/timings.tsv
  done
done

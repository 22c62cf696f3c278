#!/usr/bin/env bash
# The committed runs of results/runs/: the noop and random floors and the oracle on every
# task at the default preset (seeds 0-9: 10 episodes per split for the floors; the oracle
# replaying itself, which only proves the references reproduce, ORACLE_EPISODES per split,
# default 10). The first run of a task computes and caches its oracle references, which
# the others reuse. Wall times go to runs/timings.tsv.
#
#   bash results/make_runs.sh                        # every task
#   ORACLE_EPISODES=3 bash results/make_runs.sh half # one task, a shorter oracle run
set -euo pipefail
cd "$(dirname "$0")/.."
tasks=("${@:-corner triangle half tshirt trousers}")
for method in noop oracle random; do
  episodes=10
  [ "$method" = oracle ] && episodes="${ORACLE_EPISODES:-10}"
  for task in ${tasks[@]}; do
    out="results/runs/$method-$task-default"
    start=$(date +%s)
    harness eval --method "$method" --task "$task" --episodes "$episodes" --workers 2 \
      --out "$out" --no-progress
    printf '%s\t%s\t%s\t%s\n' "$method" "$task" "$episodes" "$(( $(date +%s) - start ))" \
      >> results/runs/timings.tsv
  done
done

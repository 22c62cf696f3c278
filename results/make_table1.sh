#!/usr/bin/env bash
# Table I at the paper's protocol, re-made from nothing or continued from where it stopped:
# every method on every task and split, 50 episodes per split (seeds 0-49, the official
# evaluations' count), at the default cloth preset, on one dataset (the 500 demonstrations
# of `harness demos --task all --episodes 100`, seeds 0-99 of each task's train split) and
# one code revision. Every stage skips what is done: the demonstrations resume from their
# finished rollouts, a training from its last epoch, an evaluation from its records, and a
# finished stage costs seconds.
#
# Order, so that the cheapest complete rows land first: the floors (noop, random), then the
# oracle, then the learned methods: each one's checkpoint (its tuning trials on held-out
# demonstrations, benchmarks/tune_small.py, the chosen one exported to
# results/checkpoints/), then their evaluations split by split, si first. Every run is one
# method on one task and split, in results/table1/<method>-<task>-<split>/. Wall times go
# to results/table1/timings.tsv.
#
#   bash results/make_table1.sh                     # everything, in that order
#   STAGES="floors oracle" bash results/make_table1.sh
#   METHODS="deng" STAGES="learned" bash results/make_table1.sh
#   STAGES="train" bash results/make_table1.sh     # every checkpoint first, no evaluation
#   WORKERS=16 bash results/make_table1.sh          # on a bigger machine (docs/ray.md)
#   harness table results/table1 --ci               # the table, with intervals
#   PRESET=tiny EPISODES=1 DEMOS=2 TASKS=corner METHODS=deng CACHE=/tmp/t1/cache \
#     TUNE_ARGS='--method-preset tiny --method-config {"val_fraction":0.5}' \
#     OUT=/tmp/t1/table1 bash results/make_table1.sh   # a 4-minute smoke run of every stage
set -euo pipefail
cd "$(dirname "$0")/.."

EPISODES="${EPISODES:-50}"
DEMOS="${DEMOS:-100}"
WORKERS="${WORKERS:-2}"
CACHE="${CACHE:-.cache/fold-harness}"
PRESET="${PRESET:-default}"  # the cloth preset; tiny for a smoke run of this script
TUNE_ARGS="${TUNE_ARGS:-}"   # e.g. --method-preset tiny, for a smoke run
STAGES="${STAGES:-demos floors oracle learned}"
METHODS="${METHODS:-deng foldsformer cliport bifold_no_context bifold}"
TASKS="${TASKS:-corner triangle half tshirt trousers}"
SPLITS="${SPLITS:-si usi ut}"
OUT="${OUT:-results/table1}"
mkdir -p "$OUT"

# the configurations each method tries beyond the recipe (at most 3; README.md, "How the
# `small` presets are trained"), each NAME={json} with no spaces, given to
# benchmarks/tune_small.py as --trial.
# Every method tries the same one: the recipe at lr 3e-4, the one knob all five share (and
# the lr BiFold's and Foldsformer's `small` had before the recipe), after BiFold's recipe
# run stalled near the uniform map's loss with a spike at epoch 6 (results/README.md,
# "Tuning the `small` presets").
LOWER_LR='lr3e-4={"lr":0.0003}'
declare -A TRIALS=(
  [deng]="$LOWER_LR"
  [foldsformer]="$LOWER_LR"
  [cliport]="$LOWER_LR"
  [bifold_no_context]="$LOWER_LR"
  [bifold]="$LOWER_LR"
)

timed() {  # timed LABEL COMMAND...: run it, append its wall seconds to timings.tsv
  local label=$1 start
  shift
  start=$(date +%s)
  "$@"
  printf '%s\t%s\n' "$label" "$(( $(date +%s) - start ))" >> "$OUT/timings.tsv"
}

dataset() {  # the 500 demonstrations' directory (generated, or found in the cache)
  harness demos --task all --episodes "$DEMOS" --workers "$WORKERS" --cache "$CACHE" \
    --preset "$PRESET" \
    | sed -n 's/^dataset: //p'
}

evaluate() {  # evaluate METHOD TASK SPLIT [harness eval options...]: one run per split
  local method=$1 task=$2 split=$3
  shift 3
  timed "eval $method $task $split" harness eval --method "$method" --task "$task" \
    --split "$split" --episodes "$EPISODES" --workers "$WORKERS" --cache "$CACHE" \
    --preset "$PRESET" --no-progress --out "$OUT/$method-$task-$split" "$@"
}

train() {  # train METHOD DATASET: its tuning trials, then the chosen one exported
  local method=$1 data=$2 chosen trial
  local trials=()
  for trial in ${TRIALS[$method]}; do trials+=(--trial "$trial"); done
  # shellcheck disable=SC2086  # TUNE_ARGS holds separate arguments
  timed "tune $method" python benchmarks/tune_small.py --method "$method" \
    --dataset "$data" --work "$CACHE/tuning" --out "$OUT/../tuning" $TUNE_ARGS \
    "${trials[@]}"
  chosen=$(python -c "import json,sys; print(json.load(open(sys.argv[1]))['chosen'])" \
    "$OUT/../tuning/$method.json")
  harness export --checkpoint "$CACHE/tuning/$method/$chosen" \
    --out "$OUT/../checkpoints/$method-small"
}

for stage in $STAGES; do
  case $stage in
    demos)
      timed "demos all $DEMOS" dataset > /dev/null ;;
    floors)
      for split in $SPLITS; do
        for method in noop random; do
          for task in $TASKS; do evaluate "$method" "$task" "$split"; done
        done
      done ;;
    oracle)
      for split in $SPLITS; do
        for task in $TASKS; do evaluate oracle "$task" "$split"; done
      done ;;
    train)
      data=$(dataset)
      for method in $METHODS; do train "$method" "$data"; done ;;
    learned)  # every checkpoint first, then split by split: the si rows land first
      data=$(dataset)
      for method in $METHODS; do train "$method" "$data"; done
      for split in $SPLITS; do
        for method in $METHODS; do
          for task in $TASKS; do
            evaluate "$method" "$task" "$split" --checkpoint "$OUT/../checkpoints/$method-small"
          done
        done
      done ;;
    *)
      echo "make_table1: unknown stage $stage; valid stages: demos floors oracle train learned" >&2
      exit 2 ;;
  esac
done

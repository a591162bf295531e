#!/usr/bin/env bash
# PPO on a cheaper physics step: the experiment's generalist (examples/experiment-panda-20.toml:
# 20 faucets, 300k steps, 20 evaluation episodes per faucet in both modes) for seeds 0-2 with
# [task] substeps / solver_iterations / pgs_iterations set (a fourth argument `step` also sets
# mass_matrix_per_step = true), each run stopped once its evaluation is written. Compare with the
# experiment's generalist records (the default physics). SEEDS picks the seeds (default "0 1 2"),
# so two invocations can share a machine's cores.
#   bash docs/results/physics-fidelity/ppo-generalists.sh 10 1 25    # -> runs/physics-10x1x25/
#   SEEDS="0 2" bash ... 25 4 1 step & SEEDS=1 bash ... 25 4 1 step  # -> runs/physics-25x4x1-step/
# The committed ppo-*/ folders are these runs' phases/eval/table.csv and generalist metrics.csv.
# ppo-10x1x25/ and ppo-25x1x25/ were made by an equivalent script in /tmp (same config, seeds and
# stopping rule); ppo-10x4x1/ by this one (`bash ... 10 4 1`, 2026-12-18, about 9 min a seed);
# ppo-25x4x1-step/ by this one too (`SEEDS="0 2" ... 25 4 1 step` beside `SEEDS=1 ...`, 2026-12-21,
# binary d3b515e, 27-28 min a seed with generalist and evaluation, two seeds at a time beside a niced
# pipeline on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/../../.."
substeps=$1 solver=$2 pgs=$3 rate=${4:-}
case $rate in
  "") per_step=false suffix= ;;
  step) per_step=true suffix=-step ;;
  *) echo "ppo-generalists.sh: the fourth argument is 'step' or nothing, not '$rate'" >&2; exit 2 ;;
esac
out=runs/physics-${substeps}x${solver}x${pgs}${suffix}
mkdir -p "$out"
# The example's own [task] (the physics of its records) gives way to this run's.
{ awk '/^\[/ { skip = ($0 == "[task]") } !skip' examples/experiment-panda-20.toml
  printf '\n[task]\nsubsteps = %s\nsolver_iterations = %s\npgs_iterations = %s\nmass_matrix_per_step = %s\n' \
    "$substeps" "$solver" "$pgs" "$per_step"; } > "$out/config.toml.$$"
# Two invocations sharing the folder write the same text; each renames its own copy into place.
mv "$out/config.toml.$$" "$out/config.toml"
gsl=${GSL:-target/release/gsl}
for s in ${SEEDS:-0 1 2}; do
  d=$out/seed-$s
  RAYON_NUM_THREADS=${THREADS:-1} "$gsl" run --preset paper --config "$out/config.toml" --seed "$s" --run-dir "$d" --jobs 1 > "$out/log-seed-$s.txt" 2>&1 &
  pid=$!
  while kill -0 "$pid" 2>/dev/null; do
    if [ -e "$d/phases/partition" ]; then kill "$pid"; break; fi
    sleep 5
  done
  wait "$pid" || true
  grep "^eval (" "$out/log-seed-$s.txt"
done

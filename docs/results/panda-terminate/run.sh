#!/bin/bash
# [task] terminate_on_success on the Panda task: PPO (paper hyper-parameters), 8 lever and
# rotating-spout faucets, 150k steps, seed 0, both settings side by side; then each evaluated
# (20 episodes per faucet; the JSON has the mean-action and sampled-action columns).
# Run from the repository root: bash docs/results/panda-terminate/run.sh
set -euo pipefail
G=${GSL:-target/release/gsl}
OUT=${OUT:-/tmp/gsl-terminate}
HERE=docs/results/panda-terminate
V=0,2,3,4,5,10,13,14
mkdir -p "$OUT"
for c in term noterm; do
  ( "$G" train --env faucet --variations $V --steps 150000 --seed 0 --config $HERE/$c.toml \
      --out "$OUT/$c" --quiet --json > "$OUT/$c.train.json"
    "$G" eval --checkpoint "$OUT/$c" --variations $V --episodes 20 --json > "$OUT/$c-eval.json" ) &
done
wait

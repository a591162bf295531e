#!/usr/bin/env bash
# One sitting: the build before issue 36 (gsl-before), the session's start (gsl-s6), and the new default (gsl-s7), alternated.
set -u
cd /work/runs/sitting
B=/work/bin
for r in 1 2 3; do
  for b in gsl-before gsl-s6 gsl-s7; do
    echo "== bench $b round $r" ; $B/$b bench env --agent panda --steps 2000 2>&1 | grep -E "single env|one control step" ; done
done
for r in 1 2; do
  for b in gsl-before gsl-s7; do
    rm -rf train-$b; s=$(date +%s.%N)
    $B/$b train --env faucet --agent panda --steps 16000 --seed 3 --out train-$b >/dev/null 2>&1; echo "== train $b round $r rc $? wall $(echo "$(date +%s.%N) - $s" | bc)"
  done
done
for r in 1 2; do
  for pair in "gsl-before evalold" "gsl-s7 evalnew"; do
    set -- $pair; s=$(date +%s.%N)
    $B/$1 eval --checkpoint /work/runs/$2 --suite-version 2 --episodes 3 --json > eval-$1-$r.json 2>eval-$1-$r.err; echo "== eval $1 $2 round $r rc $? wall $(echo "$(date +%s.%N) - $s" | bc)"
  done
done

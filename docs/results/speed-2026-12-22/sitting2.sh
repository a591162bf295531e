#!/usr/bin/env bash
# Second sitting: the generalist's and Table 1's work, the build before issue 36 against the new default, alternated.
set -u
cd /work/runs/sitting
B=/work/bin
for r in 1 2; do
  for b in gsl-before gsl-s7; do
    rm -rf train40-$b; s=$(date +%s.%N)
    $B/$b train --env faucet --agent panda --steps 40000 --seed 3 --out train40-$b >/dev/null 2>&1; echo "== train40k $b round $r rc $? wall $(echo "$(date +%s.%N) - $s" | bc)"
  done
  for pair in "gsl-before evalold" "gsl-s7 evalnew"; do
    set -- $pair; s=$(date +%s.%N)
    $B/$1 eval --checkpoint /work/runs/$2 --suite-version 2 --episodes 3 --json > eval2-$1-$r.json 2>/dev/null; echo "== eval $1 $2 round $r rc $? wall $(echo "$(date +%s.%N) - $s" | bc)"
  done
done

#!/usr/bin/env bash
# Fifth sitting (2026-12-22, after the ground patch): the build before issue 36 (gsl-before)
# against every part of issue 36 so far (gsl-s10 = b30f6ab: the per-step default, the unit
# columns, the ground patch), alternated. Table 1's work is a 40k-step checkpoint of gsl-s10
# (the same bytes as gsl-s9's in sitting4.sh: it turns 11.7% of the faucets with its mean
# action), evaluated by both; gsl-before reads it with the one key it predates removed.
set -u
cd /work/runs/sitting5
B=/work/bin
for r in 1 2 3; do
  for b in gsl-before gsl-s10; do
    echo "== bench $b round $r" ; $B/$b bench env --agent panda --steps 2000 2>&1 | grep -E "single env|one control step" ; done
done
for r in 1 2; do
  for b in gsl-before gsl-s10; do
    rm -rf train40-$b; s=$(date +%s.%N)
    /usr/bin/time -f "user %U sys %S" -o time-train-$b-$r $B/$b train --env faucet --agent panda --steps 40000 --seed 3 --out train40-$b >/dev/null 2>&1; echo "== train40k $b round $r rc $? wall $(echo "$(date +%s.%N) - $s" | bc) $(cat time-train-$b-$r)"
  done
  if [ ! -d evalnew ]; then
    cp -r train40-gsl-s10 evalnew && cp -r train40-gsl-s10 evalold && sed -i '/^mass_matrix_per_step/d' evalold/config.toml
  fi
  for pair in "gsl-before evalold" "gsl-s10 evalnew"; do
    set -- $pair; s=$(date +%s.%N)
    /usr/bin/time -f "user %U sys %S" -o time-eval-$1-$r $B/$1 eval --checkpoint /work/runs/sitting5/$2 --suite-version 2 --episodes 3 --json > eval5-$1-$r.json 2>eval5-$1-$r.err; echo "== eval $1 $2 round $r rc $? wall $(echo "$(date +%s.%N) - $s" | bc) $(cat time-eval-$1-$r)"
  done
done

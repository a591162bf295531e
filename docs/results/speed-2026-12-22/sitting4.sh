#!/usr/bin/env bash
# Fourth sitting (2026-12-22 07:28 UTC, the next session): the build before issue 36 (gsl-before)
# against the build that has every part of issue 36 so far (gsl-s9 = e4aca59: the per-step
# default and the unit columns), alternated. Table 1's work is a 40k-step checkpoint of gsl-s9,
# evaluated by both (it turns 11.7% of faucets with its mean action on both builds, 4.4 against
# 6.7% sampled); gsl-before reads the same checkpoint with the one key it predates removed.
# NEW (the build against gsl-before), DIR (the sitting's folder) and TAG (the evaluations' file
# prefix) default to this sitting's; sitting5.sh runs it again with its own.
set -u
NEW=${NEW:-gsl-s9}
DIR=${DIR:-/work/runs/sitting}
TAG=${TAG:-eval4}
cd "$DIR"
B=/work/bin
for r in 1 2 3; do
  for b in gsl-before $NEW; do
    echo "== bench $b round $r" ; $B/$b bench env --agent panda --steps 2000 2>&1 | grep -E "single env|one control step" ; done
done
for r in 1 2; do
  for b in gsl-before $NEW; do
    rm -rf train40-$b; s=$(date +%s.%N)
    /usr/bin/time -f "user %U sys %S" -o time-train-$b-$r $B/$b train --env faucet --agent panda --steps 40000 --seed 3 --out train40-$b >/dev/null 2>&1; echo "== train40k $b round $r rc $? wall $(echo "$(date +%s.%N) - $s" | bc) $(cat time-train-$b-$r)"
  done
  if [ ! -d evalnew ]; then
    cp -r train40-$NEW evalnew && cp -r train40-$NEW evalold && sed -i '/^mass_matrix_per_step/d' evalold/config.toml
  fi
  for pair in "gsl-before evalold" "$NEW evalnew"; do
    set -- $pair; s=$(date +%s.%N)
    /usr/bin/time -f "user %U sys %S" -o time-eval-$1-$r $B/$1 eval --checkpoint $DIR/$2 --suite-version 2 --episodes 3 --json > $TAG-$1-$r.json 2>$TAG-$1-$r.err; echo "== eval $1 $2 round $r rc $? wall $(echo "$(date +%s.%N) - $s" | bc) $(cat time-eval-$1-$r)"
  done
done

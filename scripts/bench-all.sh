#!/usr/bin/env bash
# Regenerates every figure of the README's benchmark table in one sitting, each gsl command
# beside its peer and the two alternated ROUNDS times (a speed claim compares numbers from the
# same sitting). Nothing else should run meanwhile.
#
#   bash scripts/bench-all.sh                 # gsl and the Python peers (SB3, PyTorch)
#   NO_PEERS=1 ROUNDS=1 bash scripts/bench-all.sh
#   QUICK=1 NO_PEERS=1 ROUNDS=1 bash scripts/bench-all.sh   # a smoke check: tiny budgets, figures meaningless
#
# Peers: Stable-Baselines3 and PyTorch install into bench/peers/.venv (bench/peers/run_sb3.sh;
# needs the package index). k-means-constrained's and ManiSkill2's figures are quoted in
# docs/benchmarks.md from runs on the same kind of machine; they are not re-run here.
# Output: one line per measurement, and bench-all.json (every row) in OUT (default runs/bench).
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-3}
OUT=${OUT:-runs/bench}
mkdir -p "$OUT"
cargo build --release -p gsl -q
GSL=target/release/gsl
PPO_STEPS=200000 ENV_STEPS=20000 PART=""
[ -z "${QUICK:-}" ] || { PPO_STEPS=8000; ENV_STEPS=400; PART="--quick"; }
PY=bench/peers/.venv/bin/python
if [ -z "${NO_PEERS:-}" ] && [ ! -x "$PY" ]; then
    bash bench/peers/run_sb3.sh --steps 4000 >/dev/null
fi
rows="$OUT/bench-all.jsonl"
: > "$rows"
say() { echo "$1" | tee -a "$rows"; }
for r in $(seq 1 "$ROUNDS"); do
    echo "# round $r of $ROUNDS" >&2
    say "{\"round\":$r,\"what\":\"gsl bench ppo\",\"result\":$($GSL bench ppo --steps $PPO_STEPS --json | jq -c .)}"
    [ -n "${NO_PEERS:-}" ] || say "{\"round\":$r,\"what\":\"sb3 ppo pendulum\",\"result\":$($PY bench/peers/sb3_pendulum.py --steps $PPO_STEPS | tail -1 | jq -c .)}"
    say "{\"round\":$r,\"what\":\"gsl bench ppo-step\",\"result\":$($GSL bench ppo-step --json | jq -c .)}"
    [ -n "${NO_PEERS:-}" ] || say "{\"round\":$r,\"what\":\"torch ppo step\",\"result\":$($PY bench/peers/torch_update_step.py | tail -1 | jq -c .)}"
    for agent in panda fingertip; do
        say "{\"round\":$r,\"what\":\"gsl bench env --agent $agent\",\"result\":$($GSL bench env --agent $agent --steps $ENV_STEPS --json | jq -c .)}"
    done
    t0=$(date +%s.%N)
    $GSL render --policy random --variation faucet-0002 --size 256 --every 1 --out "$OUT/render.gif" >/dev/null
    say "{\"round\":$r,\"what\":\"gsl render, 200-step Panda episode at 256^2\",\"result\":{\"seconds\":$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN{printf "%.3f", b-a}')}}"
    say "{\"round\":$r,\"what\":\"gsl bench partition\",\"result\":$($GSL bench partition $PART --json | jq -c .)}"
done
jq -s . "$rows" > "$OUT/bench-all.json"
echo "wrote $OUT/bench-all.json" >&2

#!/usr/bin/env bash
# The test command (README, CI): a one-node Slurm for the Slurm executor's tests, then every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/slurm-up.sh
cargo test --workspace

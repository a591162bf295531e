#!/usr/bin/env bash
# The test command (README, CI): a one-node Slurm for the Slurm executor's tests, every Rust test,
# then the Python package built from the clone (maturin) and its pytest suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/slurm-up.sh
cargo test --workspace
python3 -m pip install --quiet --disable-pip-version-check "maturin>=1.7,<2" "gymnasium>=1.1" numpy pytest tensorboard
python3 -m pip install --quiet --disable-pip-version-check ./python
# target/debug/gsl (built by cargo test above) is the CLI the Python results are compared with.
GSL_BIN="$PWD/target/debug/gsl" python3 -m pytest -q python/tests

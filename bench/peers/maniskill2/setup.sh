#!/usr/bin/env bash
# ManiSkill2 0.5.3's own TurnFaucet-v0 on gsl's faucets, beside gsl (docs/fidelity.md).
# Usage: bench/peers/maniskill2/setup.sh DIR [--learning]
#   DIR/venv        mani-skill2 0.5.3 (SAPIEN 2.2.2, CPU PhysX) and gsl's Python package;
#                   with --learning also Stable-Baselines3 and torch (several GB from PyPI)
#   DIR/export      `gsl env export` of the default suite (the Panda's: version 2)
#   DIR/ms2assets   the same faucets in ManiSkill2's layout (convert.py)
# Then a smoke test: one faucet loaded and stepped in each simulator.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd); ROOT=$(cd "$HERE/../../.." && pwd)
DIR=${1:?usage: setup.sh DIR [--learning]}; mkdir -p "$DIR"; DIR=$(cd "$DIR" && pwd)
# SAPIEN loads libvulkan at import even when nothing is rendered.
if command -v apt-get >/dev/null && ! dpkg -s libvulkan1 >/dev/null 2>&1; then
    apt-get update -qq && apt-get install -y -qq libvulkan1
fi
[ -x "$DIR/venv/bin/python" ] || python3 -m venv "$DIR/venv"
# SAPIEN 2.2.2 needs numpy < 1.24 and pkg_resources (setuptools < 70).
"$DIR/venv/bin/pip" install -q "mani-skill2==0.5.3" "numpy==1.23.5" "setuptools<70"
"$DIR/venv/bin/pip" install -q "$ROOT/python"
if [ "${2:-}" = "--learning" ]; then
    "$DIR/venv/bin/pip" install -q stable-baselines3 "numpy==1.23.5"
    # torch pulls a setuptools without pkg_resources, which SAPIEN imports: pin it back (torch
    # needs setuptools only to build C++ extensions, which nothing here does).
    "$DIR/venv/bin/pip" install -q "setuptools<70"
fi
(cd "$ROOT" && cargo build --release -q -p gsl)
rm -rf "$DIR/export" "$DIR/ms2assets"
"$ROOT/target/release/gsl" env export --out "$DIR/export"
"$DIR/venv/bin/python" "$HERE/convert.py" "$DIR/export" "$DIR/ms2assets"
cd "$DIR" && "$DIR/venv/bin/python" "$HERE/response.py" "$DIR/ms2assets" smoke

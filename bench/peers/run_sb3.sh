#!/usr/bin/env bash
# Installs Stable-Baselines3, Gymnasium and torch into bench/peers/.venv and runs the peer.
set -euo pipefail
cd "$(dirname "$0")"
[ -d .venv ] || python3 -m venv .venv
.venv/bin/pip install -q stable-baselines3 gymnasium torch
.venv/bin/python sb3_pendulum.py "$@"

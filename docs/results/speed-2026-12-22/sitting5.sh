#!/usr/bin/env bash
# Fifth sitting (2026-12-22 08:04 UTC, after the ground patch): sitting4.sh again, the build
# before issue 36 (gsl-before) against every part of issue 36 so far (gsl-s10 = b30f6ab: the
# per-step default, the unit columns, the ground patch). Its 40k-step checkpoint has the same
# bytes as gsl-s9's (it turns 11.7% of the faucets with its mean action).
NEW=gsl-s10 DIR=/work/runs/sitting5 TAG=eval5 exec bash "$(dirname "$0")/sitting4.sh"

#!/usr/bin/env bash
# Stops the one-node Slurm that slurm-up.sh started.
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
for d in slurmd slurmctld slurmdbd munged; do
  $SUDO pkill -x "$d" 2>/dev/null || true
done
for _ in $(seq 1 20); do
  pgrep -x slurmd >/dev/null || pgrep -x slurmctld >/dev/null || pgrep -x slurmdbd >/dev/null || pgrep -x munged >/dev/null || exit 0
  sleep 0.5
done
exit 0
# MariaDB only if we started it for slurmdbd.
if [ "${1:-}" = "--all" ]; then mysqladmin shutdown 2>/dev/null || true; fi

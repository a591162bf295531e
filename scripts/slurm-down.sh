#!/usr/bin/env bash
# Stops the daemons that slurm-up.sh started, and only those: each by the PID slurm-up.sh
# recorded, and only if that PID still runs the same command (a PID reused by another process
# is left alone). Daemons it found already running (a cluster's munged or MariaDB) are not
# touched. Newest first: slurmd, slurmctld, slurmdbd, MariaDB, munged.
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
RECORD=/run/gsl-slurm.started
[ -f "$RECORD" ] || exit 0
tac "$RECORD" | while read -r pid comm name; do
  if [ -d "/proc/$pid" ] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$comm" ]; then
    $SUDO kill "$pid" 2>/dev/null || true
    for _ in $(seq 1 40); do [ -d "/proc/$pid" ] || break; sleep 0.25; done
    [ -d "/proc/$pid" ] && echo "warning: $name ($pid) did not stop" >&2
  fi
done
$SUDO rm -f "$RECORD"
exit 0

#!/usr/bin/env bash
# A one-node Slurm on this machine for gsl's Slurm executor tests: installs Debian's slurm-wlm
# and munge (and, for sacct, slurmdbd with MariaDB) if missing, writes a slurm.conf for
# localhost, creates a munge key, and starts mariadbd, munged, slurmdbd, slurmctld and slurmd
# as background processes (no systemd). Stop with slurm-down.sh, which stops exactly the
# daemons this script started (recorded with their PIDs in $RECORD), nothing else: on a real
# cluster node a munged or MariaDB that was already running is used, not restarted or stopped.
# Needs root (or sudo). Idempotent: a second run restarts the daemons it started before.
set -euo pipefail
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null || ! command -v slurmdbd >/dev/null || ! command -v mariadbd >/dev/null; then
  $SUDO apt-get update -q >/dev/null || true
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q slurm-wlm slurmdbd munge mariadb-server >/dev/null
fi
"$(dirname "$0")/slurm-down.sh" >/dev/null 2>&1 || true
RECORD=/run/gsl-slurm.started
$SUDO rm -f "$RECORD"
# record NAME PIDFILE: the daemon we just started, by its pid file; its PID and command name
# are written down once it is up, so slurm-down.sh kills that process and no other.
record() {
  local pid=""
  for _ in $(seq 1 40); do
    pid=$($SUDO cat "$2" 2>/dev/null || true)
    [ -n "$pid" ] && [ -d "/proc/$pid" ] && break
    sleep 0.25
  done
  if [ -n "$pid" ] && [ -d "/proc/$pid" ]; then
    echo "$pid $(cat "/proc/$pid/comm") $1" | $SUDO tee -a "$RECORD" >/dev/null
  else
    echo "warning: $1 did not write $2; slurm-down.sh will not stop it" >&2
  fi
}

HOST=$(hostname -s)
CPUS=$(nproc)
MEM=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
STATE=/var/spool/slurmctld
$SUDO mkdir -p /etc/slurm "$STATE" /var/spool/slurmd /var/log/slurm /run/munge /var/lib/munge /var/log/munge /etc/munge
$SUDO chown munge:munge /run/munge /var/lib/munge /var/log/munge /etc/munge 2>/dev/null || true

if [ ! -s /etc/munge/munge.key ]; then
  $SUDO dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
$SUDO chown munge:munge /etc/munge/munge.key 2>/dev/null || true
$SUDO chmod 400 /etc/munge/munge.key

$SUDO tee /etc/slurm/slurm.conf >/dev/null <<CONF
# Written by gsl's scripts/slurm-up.sh: one node, this machine.
ClusterName=gsl-local
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$STATE
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
JobAcctGatherType=jobacct_gather/linux
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
MinJobAge=300
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$HOST CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF

$SUDO chown -R munge:munge /var/log/munge 2>/dev/null || true
if ! pgrep -x munged >/dev/null; then
  $SUDO /usr/sbin/munged --force 2>/dev/null
  record munged /run/munge/munged.pid
fi

# Accounting (sacct): MariaDB and slurmdbd.
$SUDO mkdir -p /run/mysqld && $SUDO chown mysql:mysql /run/mysqld
if ! mysqladmin ping >/dev/null 2>&1; then
  ( $SUDO mysqld_safe --user=mysql --pid-file=/run/mysqld/mysqld.pid >/var/log/slurm/mysqld.log 2>&1 & )
  for _ in $(seq 1 60); do mysqladmin ping >/dev/null 2>&1 && break; sleep 0.5; done
  record mariadb /run/mysqld/mysqld.pid
fi
$SUDO mysql -e "CREATE DATABASE IF NOT EXISTS slurm_acct_db; CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY 'gsl-local'; ALTER USER 'slurm'@'localhost' IDENTIFIED BY 'gsl-local'; GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost'; FLUSH PRIVILEGES;"
$SUDO tee /etc/slurm/slurmdbd.conf >/dev/null <<CONF
AuthType=auth/munge
DbdHost=localhost
SlurmUser=root
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageUser=slurm
StoragePass=gsl-local
StorageLoc=slurm_acct_db
LogFile=/var/log/slurm/slurmdbd.log
PidFile=/run/slurmdbd.pid
CONF
$SUDO chmod 600 /etc/slurm/slurmdbd.conf
$SUDO /usr/sbin/slurmdbd
record slurmdbd /run/slurmdbd.pid
for _ in $(seq 1 40); do sacctmgr -n list cluster >/dev/null 2>&1 && break; sleep 0.5; done
sacctmgr -i add cluster gsl-local >/dev/null 2>&1 || true

$SUDO /usr/sbin/slurmctld
record slurmctld /run/slurmctld.pid
$SUDO /usr/sbin/slurmd
record slurmd /run/slurmd.pid
for _ in $(seq 1 60); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
    echo "slurm is up: $(sinfo -h -o '%P %D %T %c CPUs' | head -1)"
    exit 0
  fi
  sleep 1
done
echo "slurm did not come up; logs in /var/log/slurm" >&2
sinfo >&2 || true
tail -20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
exit 1

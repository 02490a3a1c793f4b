#!/usr/bin/env bash
# A single-node Slurm cluster on localhost, for testing `kappa batch --slurm --submit`
# (docs/batch.md, "localhost Slurm"). Run as root on Debian 12 with the packages
#   slurmctld slurmd slurm-client munge
# installed. No systemd needed: the daemons are started directly.
#
#   scripts/slurm-localhost.sh start   # exit 0: the node is idle; 2: already running (left alone);
#                                      # 1: could not start (the reason on stderr)
#   scripts/slurm-localhost.sh stop    # stops only the daemons `start` started
#   scripts/slurm-localhost.sh status
#
# State, spool, logs and pid files live under $KAPPA_SLURM_DIR (default /tmp/kappa-slurm).
# The configuration is written to /etc/slurm/slurm.conf (where Debian's Slurm reads it),
# unless a slurm.conf not written by this script is there: then nothing is touched.
set -uo pipefail

dir=${KAPPA_SLURM_DIR:-/tmp/kappa-slurm}
conf=/etc/slurm/slurm.conf
marker="# Written by kappa scripts/slurm-localhost.sh"
sbin=/usr/sbin

die() { echo "slurm-localhost: $*" >&2; exit 1; }
log() { echo "slurm-localhost: $*"; }

node_state() { sinfo -h -n localhost -o %t 2>/dev/null | head -n 1; }

pid_alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

write_conf() {
  # Memory: what the node has, less a margin (slurmd drains a node that reports less).
  local mem_kb mem_mb cpus
  mem_kb=$(awk '/^MemTotal:/ {print $2}' /proc/meminfo)
  mem_mb=$(( mem_kb / 1024 * 9 / 10 ))
  cpus=$(nproc)
  [ "$cpus" -gt 2 ] && cpus=2
  mkdir -p /etc/slurm
  cat > "$conf.tmp" <<EOF
$marker (single-node test cluster; see docs/batch.md)
ClusterName=kappa-localhost
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
  mv "$conf.tmp" "$conf"
}

start_munge() {
  if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    log "munged already running"
    return 0
  fi
  id munge >/dev/null 2>&1 || die "no user munge (is the munge package installed?)"
  mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
  if [ ! -s /etc/munge/munge.key ]; then
    log "generating /etc/munge/munge.key"
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none || die "cannot write /etc/munge/munge.key"
  fi
  chown munge:munge /etc/munge /etc/munge/munge.key /run/munge /var/lib/munge /var/log/munge
  chmod 0700 /etc/munge
  chmod 0400 /etc/munge/munge.key
  chmod 0755 /run/munge
  runuser -u munge -- "$sbin/munged" || die "munged did not start (see /var/log/munge/munged.log)"
  touch "$dir/started-munged"
  for _ in $(seq 50); do
    munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  die "munged does not answer"
}

start() {
  [ "$(id -u)" -eq 0 ] || die "must run as root"
  for c in "$sbin/slurmctld" "$sbin/slurmd" "$sbin/munged" sinfo sbatch squeue scontrol munge unmunge; do
    command -v "$c" >/dev/null 2>&1 || die "$c not found (apt-get install slurmctld slurmd slurm-client munge)"
  done
  if scontrol ping 2>/dev/null | grep -q UP; then
    log "a Slurm controller is already running; left alone (node: $(node_state))"
    exit 2
  fi
  if [ -f "$conf" ] && ! head -n 1 "$conf" | grep -qF "$marker"; then
    die "$conf was not written by this script; not touching it"
  fi
  rm -rf "$dir"
  mkdir -p "$dir/state" "$dir/spool" "$dir/log"
  write_conf
  start_munge
  # -c: a clean start (no jobs or node states from an earlier run).
  "$sbin/slurmctld" -c || die "slurmctld did not start: $(tail -n 5 "$dir/log/slurmctld.log" 2>/dev/null)"
  for _ in $(seq 100); do
    scontrol ping 2>/dev/null | grep -q UP && break
    sleep 0.1
  done
  scontrol ping 2>/dev/null | grep -q UP || die "slurmctld does not answer: $(tail -n 5 "$dir/log/slurmctld.log" 2>/dev/null)"
  # -N: this machine is node "localhost" whatever its host name.
  "$sbin/slurmd" -N localhost || die "slurmd did not start: $(tail -n 5 "$dir/log/slurmd.log" 2>/dev/null)"
  local s=""
  for _ in $(seq 150); do
    s=$(node_state)
    case "$s" in
      idle) log "node localhost idle ($(sinfo -h -o '%c CPUs, %m MB' -n localhost))"; return 0 ;;
      down*|drain*|unk*) ;;
    esac
    sleep 0.2
  done
  echo "slurm-localhost: node state '$s' after 30 s: $(sinfo -h -R 2>/dev/null)" >&2
  tail -n 5 "$dir/log/slurmd.log" >&2 2>/dev/null
  stop >/dev/null 2>&1
  exit 1
}

stop_pidfile() {
  local name=$1 f=$2
  if pid_alive "$f"; then
    local pid
    pid=$(cat "$f")
    kill "$pid" 2>/dev/null
    for _ in $(seq 100); do
      kill -0 "$pid" 2>/dev/null || { log "stopped $name ($pid)"; return 0; }
      sleep 0.1
    done
    kill -9 "$pid" 2>/dev/null
    log "killed $name ($pid)"
  fi
}

stop() {
  stop_pidfile slurmd "$dir/slurmd.pid"
  stop_pidfile slurmctld "$dir/slurmctld.pid"
  if [ -f "$dir/started-munged" ]; then
    stop_pidfile munged /run/munge/munged.pid
    rm -f "$dir/started-munged"
  fi
}

status() {
  scontrol ping 2>/dev/null || { echo "no controller"; return 1; }
  sinfo
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status) status ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 64 ;;
esac

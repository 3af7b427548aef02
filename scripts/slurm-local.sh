#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, for capfilm's SLURM tests
# (tests/slurm.rs) and for trying `capfilm sweep --engine slurm` locally.
#
#   scripts/slurm-local.sh start    install slurm-wlm and munge (apt-get) when absent,
#                                   write /etc/slurm/slurm.conf, start munged, slurmctld, slurmd,
#                                   wait until the node is idle
#   scripts/slurm-local.sh stop     stop the three daemons this script started (by their pid files)
#   scripts/slurm-local.sh status   daemons and sinfo
#
# No systemd needed; run as root. The node is `hostname -s` with CPUs = nproc,
# SlurmUser = root, proctrack/linuxproc, task/none, select/cons_tres, no
# accounting (no sacct: capfilm reads squeue and the run folders).
set -euo pipefail

CONF=/etc/slurm/slurm.conf
MARK="# written by capfilm scripts/slurm-local.sh"
RUN=/run/capfilm-slurm
SPOOL_CTL=/var/spool/slurmctld
SPOOL_D=/var/spool/slurmd
LOG=/var/log/slurm
HOST=$(hostname -s)

die() { echo "slurm-local.sh: $*" >&2; exit 1; }

alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

install_packages() {
    local need=()
    command -v slurmctld >/dev/null 2>&1 || need+=(slurm-wlm)
    command -v munged >/dev/null 2>&1 || need+=(munge)
    if [ ${#need[@]} -gt 0 ]; then
        [ "$(id -u)" = 0 ] || die "packages ${need[*]} are missing and installing them needs root"
        echo "slurm-local.sh: installing ${need[*]}" >&2
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
    fi
}

write_conf() {
    if [ -f "$CONF" ] && ! grep -qF "$MARK" "$CONF"; then
        die "$CONF exists and was not written by this script; stop that cluster or move the file away"
    fi
    local cpus mem
    cpus=$(nproc)
    mem=$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
    mkdir -p /etc/slurm "$SPOOL_CTL" "$SPOOL_D" "$LOG" "$RUN"
    cat > "$CONF" <<CONFEOF
$MARK
ClusterName=capfilm-local
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
StateSaveLocation=$SPOOL_CTL
SlurmdSpoolDir=$SPOOL_D
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmdPidFile=$RUN/slurmd.pid
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdLogFile=$LOG/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MinJobAge=600
KillWait=10
DefMemPerCPU=$((mem / cpus))
NodeName=$HOST CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONFEOF
}

start_munge() {
    if alive "$RUN/munged.pid"; then return; fi
    install -d -o munge -g munge -m 700 /etc/munge /var/lib/munge /var/log/munge
    install -d -o munge -g munge -m 755 /run/munge
    if [ ! -s /etc/munge/munge.key ]; then
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
    runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
    for _ in $(seq 50); do [ -s /run/munge/munged.pid ] && break; sleep 0.1; done
    cp /run/munge/munged.pid "$RUN/munged.pid"
    munge -n | unmunge >/dev/null || die "munge does not work (see /var/log/munge/munged.log)"
}

start() {
    install_packages
    write_conf
    start_munge
    if ! alive "$RUN/slurmctld.pid"; then
        # -c: start from a clean state (no jobs of an earlier cluster)
        /usr/sbin/slurmctld -c
    fi
    if ! alive "$RUN/slurmd.pid"; then
        /usr/sbin/slurmd
    fi
    local state=""
    for _ in $(seq 60); do
        state=$(sinfo -h -n "$HOST" -o %T 2>/dev/null | head -n1 || true)
        case "$state" in
            idle|mixed|allocated) echo "slurm-local.sh: node $HOST is $state"; sinfo; return 0 ;;
            down*|drain*) scontrol update nodename="$HOST" state=resume 2>/dev/null || true ;;
        esac
        sleep 0.5
    done
    die "node $HOST did not become idle within 30 s (state '$state'; see $LOG/slurmctld.log and $LOG/slurmd.log)"
}

stop_one() {
    local name=$1 pidfile=$2
    if alive "$pidfile"; then
        local pid
        pid=$(cat "$pidfile")
        kill "$pid"
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        if kill -0 "$pid" 2>/dev/null; then kill -9 "$pid"; fi
        echo "slurm-local.sh: stopped $name ($pid)"
    fi
    rm -f "$pidfile"
}

stop() {
    stop_one slurmd "$RUN/slurmd.pid"
    stop_one slurmctld "$RUN/slurmctld.pid"
    stop_one munged "$RUN/munged.pid"
}

status() {
    local ok=0
    for d in munged slurmctld slurmd; do
        if alive "$RUN/$d.pid"; then echo "$d: running ($(cat "$RUN/$d.pid"))"; else echo "$d: not running"; ok=1; fi
    done
    if [ $ok = 0 ]; then sinfo; fi
    return $ok
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    status) status ;;
    *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac

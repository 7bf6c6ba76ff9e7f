#!/usr/bin/env bash
# A single-node Slurm for CI: `start` installs slurmctld, slurmd, slurm-client and munge from
# the distribution's packages when missing, writes a minimal slurm.conf (no accounting, a
# job-completion log, the node at 127.0.0.1 with this machine's CPUs), starts munged,
# slurmctld and slurmd by hand (no init system is assumed) and waits for the node to be idle;
# `stop` ends those three daemons by the PIDs `start` recorded. `env` prints the SLURM_CONF
# line for the shell. Everything lives in $FEEDTWIN_SLURM_DIR (default /tmp/feedtwin-slurm).
set -euo pipefail
D=${FEEDTWIN_SLURM_DIR:-/tmp/feedtwin-slurm}
CONF=$D/slurm.conf

install() {
    local missing=()
    command -v slurmctld >/dev/null || missing+=(slurmctld)
    command -v slurmd >/dev/null || missing+=(slurmd)
    command -v sbatch >/dev/null || missing+=(slurm-client)
    command -v munged >/dev/null || missing+=(munge)
    if ((${#missing[@]})); then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
    fi
}

write_conf() {
    mkdir -p "$D/state" "$D/spool" "$D/munge"
    cat >"$CONF" <<CONF
ClusterName=feedtwin
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=$(id -un)
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$D/munge/munge.socket
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$D/slurmctld.pid
SlurmdPidFile=$D/slurmd.pid
SlurmctldLogFile=$D/slurmctld.log
SlurmdLogFile=$D/slurmd.log
SlurmctldPort=${FEEDTWIN_SLURM_PORT:-6817}
SlurmdPort=$((${FEEDTWIN_SLURM_PORT:-6817} + 1))
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$D/jobcomp.log
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
MinJobAge=30
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
}

start() {
    install
    export SLURM_CONF=$CONF
    if [ -s "$D/slurmctld.pid" ] && kill -0 "$(cat "$D/slurmctld.pid")" 2>/dev/null \
        && sinfo -h >/dev/null 2>&1; then
        echo "slurm: already running; SLURM_CONF=$CONF"
        return
    fi
    write_conf
    if [ ! -s "$D/munge/munge.key" ]; then
        if [ -s /etc/munge/munge.key ]; then
            cp /etc/munge/munge.key "$D/munge/munge.key"
        else
            dd if=/dev/urandom of="$D/munge/munge.key" bs=1024 count=1 status=none
        fi
        chmod 600 "$D/munge/munge.key"
    fi
    chmod 700 "$D/munge"
    munged --force --key-file="$D/munge/munge.key" --socket="$D/munge/munge.socket" \
        --pid-file="$D/munge/munged.pid" --log-file="$D/munge/munged.log" \
        --seed-file="$D/munge/munged.seed"
    slurmctld -f "$CONF"
    slurmd -f "$CONF"
    local t=0
    until sinfo -h -n localhost -o %t 2>/dev/null | grep -qx idle; do
        t=$((t + 1))
        if ((t > 60)); then
            echo "slurm: the node did not become idle in 30 s" >&2
            sinfo -N -l >&2 || true
            tail -n 20 "$D/slurmctld.log" "$D/slurmd.log" >&2 || true
            exit 1
        fi
        sleep 0.5
    done
    echo "slurm: node localhost idle ($(nproc) CPUs); SLURM_CONF=$CONF"
}

stop() {
    for f in "$D/slurmd.pid" "$D/slurmctld.pid" "$D/munge/munged.pid"; do
        [ -s "$f" ] || continue
        local pid
        pid=$(cat "$f")
        if kill "$pid" 2>/dev/null; then
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        fi
        rm -f "$f"
    done
}

case "${1:-}" in
start) start ;;
stop) stop ;;
env) echo "export SLURM_CONF=$CONF" ;;
*)
    echo "usage: $0 start|stop|env" >&2
    exit 2
    ;;
esac

#!/bin/bash
# Bring up a one-node SLURM cluster on this machine (Debian 12: slurm-wlm 22.05 and munge), for
# running scripts/slurm_sweep.sh for real without a site cluster. Run as root; no systemd needed.
#
#   apt-get install -y slurm-wlm munge     # once
#   scripts/slurm_cluster.sh               # start munged, slurmctld, slurmd; wait for the node
#   scripts/slurm_cluster.sh --stop        # stop the daemons this script started
#
# The node is described from `slurmd -C` (its real CPU count and memory), in one partition
# `debug`. Cores are allocated (select/cons_tres, CR_Core), memory is not tracked; processes are
# tracked by parent (proctrack/linuxproc), no cgroups (task/none). There is no accounting
# database: follow jobs with squeue. Running it again while the node answers does nothing.
set -euo pipefail

CONF=/etc/slurm/slurm.conf
LOG=/var/log/slurm
STATE=/var/lib/slurm

die() { echo "slurm_cluster.sh: $*" >&2; exit 1; }

if [ "${1:-}" = "--stop" ]; then
    for p in /run/slurmd.pid /run/slurmctld.pid; do
        [ -s "$p" ] && kill "$(cat "$p")" 2>/dev/null || true
    done
    [ -s /run/munge/munged.pid ] && kill "$(cat /run/munge/munged.pid)" 2>/dev/null || true
    exit 0
fi

[ "$(id -u)" -eq 0 ] || die "run as root (it writes $CONF and starts daemons)"
for c in munged slurmctld slurmd sinfo; do
    command -v "$c" >/dev/null || die "$c not found: apt-get install -y slurm-wlm munge"
done

node_state() { sinfo -h -N -o '%T' 2>/dev/null | head -1; }
case "$(node_state)" in
    idle | mixed | allocated) echo "SLURM node already up ($(node_state))"; exit 0 ;;
esac

# munge: a key readable by munge only, a socket directory, the daemon as user munge
mkdir -p /run/munge /var/log/munge /var/lib/munge
if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
fi
chown -R munge:munge /etc/munge /run/munge /var/log/munge /var/lib/munge
chmod 0700 /etc/munge; chmod 0400 /etc/munge/munge.key; chmod 0755 /run/munge
if ! munge -n >/dev/null 2>&1; then
    runuser -u munge -- munged --force
    for _ in $(seq 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
    munge -n >/dev/null 2>&1 || die "munged does not answer (see /var/log/munge/munged.log)"
fi

# slurm.conf: this node as slurmd sees it
NODE_LINE=$(slurmd -C | head -1)
case "$NODE_LINE" in NodeName=*) ;; *) die "slurmd -C printed no NodeName line: $NODE_LINE" ;; esac
HOST=$(echo "$NODE_LINE" | sed 's/^NodeName=\([^ ]*\).*/\1/')
mkdir -p /etc/slurm "$LOG" "$STATE/slurmctld" "$STATE/slurmd"
cat > "$CONF" <<EOF
# written by scripts/slurm_cluster.sh: a one-node cluster on $HOST
ClusterName=shallowbox
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$STATE/slurmctld
SlurmdSpoolDir=$STATE/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdLogFile=$LOG/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SlurmdTimeout=60
$NODE_LINE State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
# a cgroup.conf is read by slurmd even with task/none on some builds: keep it inert
[ -e /etc/slurm/cgroup.conf ] || echo "CgroupPlugin=autodetect" > /etc/slurm/cgroup.conf

pgrep -x slurmctld >/dev/null || slurmctld
pgrep -x slurmd >/dev/null || slurmd

for _ in $(seq 60); do
    case "$(node_state)" in
        idle | mixed | allocated) echo "SLURM node $HOST up: $(sinfo -h -N -o '%N %T %c CPUs %m MB')"; exit 0 ;;
        down* | drain*) scontrol update nodename="$HOST" state=resume 2>/dev/null || true ;;
    esac
    sleep 1
done
die "node $HOST not idle after 60 s: $(sinfo -N 2>&1 | tail -1); see $LOG/slurmctld.log and $LOG/slurmd.log"

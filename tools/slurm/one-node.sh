#!/usr/bin/env bash
# A one-node Slurm on this machine (Debian's slurm-wlm), for trying the
# job array of study-array.sbatch without a cluster. Needs root. Starts
# munged, slurmctld and slurmd in the background and prints their pids;
# stop them with `kill PID` when done. Not part of `cargo xtask test`.
set -euo pipefail
command -v slurmctld >/dev/null || DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm
host="$(hostname)"
cpus="$(nproc)"
mkdir -p /var/lib/slurm/slurmd /var/lib/slurm/slurmctld /var/log/slurm /run/munge
chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
pgrep -x munged >/dev/null || su -s /bin/sh munge -c munged
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=rsddpg-local
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
ReturnToService=2
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmdSpoolDir=/var/lib/slurm/slurmd
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
pgrep -x slurmctld >/dev/null || slurmctld
sleep 1
pgrep -x slurmd >/dev/null || slurmd
sleep 2
sinfo
echo "munged $(pgrep -x munged) slurmctld $(pgrep -x slurmctld) slurmd $(pgrep -x slurmd)"

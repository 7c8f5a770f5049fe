#!/usr/bin/env bash
# Stop the cluster that start-cluster.sh started in DIR: cancel its jobs and wait for them to
# end (so that no job outlives slurmd), then stop slurmd, slurmctld and munged by their pid
# files. DIR itself is left, with the logs.
#
#   sudo deploy/slurm/stop-cluster.sh DIR
set -uo pipefail
me=$(basename "$0")
if [[ $# -ne 1 ]]; then
    echo "usage: $me DIR" >&2
    exit 2
fi
dir=$(cd "$1" && pwd) || exit 1
export PATH="$PATH:/usr/sbin:/sbin"
export SLURM_CONF=$dir/slurm.conf

# The pid in FILE if that process is alive (not a zombie) and is PROGRAM (a pid file may
# outlive its process).
alive() {
    local pid
    pid=$(cat "$1" 2>/dev/null) || return 1
    [[ $pid =~ ^[0-9]+$ ]] && [[ $(cat "/proc/$pid/comm" 2>/dev/null) == "$2" ]] &&
        ! grep -q '^State:[[:space:]]*Z' "/proc/$pid/status" 2>/dev/null && echo "$pid"
}

if [[ -f $SLURM_CONF ]] && alive "$dir/slurmctld.pid" slurmctld >/dev/null; then
    jobs=$(squeue -h -o %A 2>/dev/null)
    if [[ -n $jobs ]]; then
        # shellcheck disable=SC2086
        scancel $jobs
        for _ in $(seq 60); do
            [[ -z $(squeue -h -o %A 2>/dev/null) ]] && break
            sleep 0.5
        done
    fi
fi

status=0
for daemon in slurmd:slurmd.pid slurmctld:slurmctld.pid munged:munge/munged.pid; do
    name=${daemon%%:*}
    file=$dir/${daemon#*:}
    pid=$(alive "$file" "$name") || continue
    kill -TERM "$pid"
    for _ in $(seq 50); do
        alive "$file" "$name" >/dev/null || break
        sleep 0.2
    done
    if alive "$file" "$name" >/dev/null; then
        echo "$me: $name ($pid) still running after 10 s: SIGKILL" >&2
        kill -KILL "$pid"
        status=1
    fi
done
echo "cluster in $dir stopped"
exit $status

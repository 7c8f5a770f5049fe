#!/usr/bin/env bash
# Start a one-node Slurm cluster on this machine: munged, slurmctld and slurmd, run directly
# as root (no systemd needed), every file of theirs in DIR (the configuration from
# slurm.conf.in, a fresh MUNGE key, state, spool, logs, pid files, the MUNGE socket).
#
#   sudo deploy/slurm/start-cluster.sh DIR
#   export SLURM_CONF=DIR/slurm.conf        # what the script prints last: sbatch, squeue ...
#   sudo deploy/slurm/stop-cluster.sh DIR
#
# The ports are $SLURMCTLD_PORT (default 6817) and $SLURMD_PORT (default 6818), on loopback.
# Packages (Debian, Ubuntu): apt-get install slurmctld slurmd munge.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
me=$(basename "$0")

if [[ $# -ne 1 ]]; then
    echo "usage: $me DIR" >&2
    exit 2
fi
if [[ $(id -u) -ne 0 ]]; then
    echo "$me: slurmd runs as root (it starts each job as its user): run this with sudo" >&2
    exit 1
fi
export PATH="$PATH:/usr/sbin:/sbin"
for tool in munged munge unmunge slurmctld slurmd sinfo; do
    if ! command -v "$tool" >/dev/null; then
        echo "$me: $tool not found (Debian, Ubuntu: apt-get install slurmctld slurmd munge)" >&2
        exit 1
    fi
done

mkdir -p "$1"
dir=$(cd "$1" && pwd)
if [[ -e $dir/slurm.conf ]]; then
    echo "$me: $dir already holds a cluster: stop it with stop-cluster.sh $dir, or choose another DIR" >&2
    exit 1
fi
# munged refuses a key, log or socket folder that others may write to.
mkdir -p "$dir"/{munge,state,spool,log}
chmod 755 "$dir" "$dir/munge" "$dir/log"
chmod 700 "$dir/state" "$dir/spool"

# If anything below fails, stop what was started.
trap 'echo "$me: failed; the logs are in $dir/log" >&2; "$here/stop-cluster.sh" "$dir" >&2 || true' ERR

# MUNGE: a fresh key, and a munged of our own on its own socket.
dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$dir/munge/munge.key"
munged --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" \
    --seed-file="$dir/munge/munged.seed"
munge -n -S "$dir/munge/munge.socket" | unmunge -S "$dir/munge/munge.socket" >/dev/null

# The node as slurmd sees it: "NodeName=HOST CPUs=.. Boards=.. ... RealMemory=..".
node=$(slurmd -C | head -n 1)
node=${node#NodeName=}
host=${node%% *}
sed -e "s|@DIR@|$dir|g" -e "s|@HOST@|$host|g" -e "s|@NODE@|$node|g" \
    -e "s|@CTLD_PORT@|${SLURMCTLD_PORT:-6817}|g" -e "s|@SLURMD_PORT@|${SLURMD_PORT:-6818}|g" \
    "$here/slurm.conf.in" >"$dir/slurm.conf"
chmod 644 "$dir/slurm.conf"
export SLURM_CONF=$dir/slurm.conf

slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"

# Ready when the node is idle (about 2 s).
for _ in $(seq 60); do
    state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
    if [[ $state == idle ]]; then
        echo "cluster up: node $node"
        echo "export SLURM_CONF=$SLURM_CONF"
        exit 0
    fi
    sleep 0.5
done
echo "$me: node $host not idle after 30 s (state: '${state:-none}')" >&2
tail -n 20 "$dir"/log/*.log >&2
false

#!/usr/bin/env bash
# A one-node Slurm on this machine, for CI and for trying the cluster path
# (docs/cluster.md) on a laptop. Needs root (it installs Debian packages
# and starts daemons) and no systemd or cgroups.
#
#   bash scripts/local-slurm.sh start    # install if missing, configure, start, wait for the node
#   bash scripts/local-slurm.sh status
#   bash scripts/local-slurm.sh stop     # stops exactly the daemons start started
#
# Everything lives in $TRILIMB_SLURM_DIR (default /tmp/trilimb-slurm): the
# slurm.conf written from this machine's hostname, cores and memory, the
# daemons' pid files, logs and spool. Clients (sbatch, squeue, a new shell)
# find it at Slurm's default path, /etc/slurm/slurm.conf, which start links
# to it when no file is there (and stop removes that link again); where a
# slurm.conf of someone else's is there, it is left alone and start prints
# the `export SLURM_CONF=…` line a shell needs instead. munged is started
# only if none is running, and stopped only if this script started it.
set -euo pipefail
readonly STATE=${TRILIMB_SLURM_DIR:-/tmp/trilimb-slurm}
readonly CONF=$STATE/slurm.conf
readonly STARTED=$STATE/started      # one "name pid" line per daemon we started
readonly TIMEOUT=${TRILIMB_SLURM_TIMEOUT:-60}
# Slurm's compiled-in default configuration path (Debian's packages).
readonly DEFAULT_CONF=${TRILIMB_SLURM_DEFAULT_CONF:-/etc/slurm/slurm.conf}
readonly LINKED=$STATE/linked          # holds DEFAULT_CONF if start linked it
export SLURM_CONF=$CONF

say() { echo "local-slurm: $*" >&2; }
fail() {
    say "$*"
    exit 1
}

alive() { [ -n "${1:-}" ] && kill -0 "$1" 2>/dev/null; }

pid_of() { # the pid we recorded for daemon $1, if it is still alive
    local pid
    pid=$(awk -v d="$1" '$1 == d { print $2 }' "$STARTED" 2>/dev/null | tail -n 1)
    alive "$pid" && echo "$pid"
    return 0
}

install_packages() {
    local need=()
    for cmd in slurmctld slurmd sbatch munged; do
        command -v "$cmd" >/dev/null || need+=("$cmd")
    done
    [ ${#need[@]} -eq 0 ] && return 0
    [ "$(id -u)" -eq 0 ] || fail "missing ${need[*]}, and installing Debian's slurm packages needs root"
    command -v apt-get >/dev/null || fail "missing ${need[*]}, and there is no apt-get to install them"
    local pkgs=(slurmctld slurmd slurm-client munge)
    say "installing ${pkgs[*]}"
    if ! DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${pkgs[@]}" >"$STATE/apt.log" 2>&1; then
        DEBIAN_FRONTEND=noninteractive apt-get update -q >>"$STATE/apt.log" 2>&1 || true
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${pkgs[@]}" >>"$STATE/apt.log" 2>&1 \
            || fail "apt-get could not install ${pkgs[*]} (see $STATE/apt.log)"
    fi
}

write_conf() {
    local host cpus mem
    host=$(hostname -s)
    cpus=$(nproc)
    # Below what `free -m` reports, or slurmd refuses to register the node.
    mem=$(awk '/^Mem:/ { printf "%d", $2 * 0.9 }' < <(free -m))
    mkdir -p "$STATE/ctld" "$STATE/spool"
    chown slurm:slurm "$STATE" "$STATE/ctld"
    cat >"$CONF" <<CONF
# Written by scripts/local-slurm.sh for $host: one node, $cpus CPUs.
ClusterName=trilimb
SlurmctldHost=$host
SlurmUser=slurm
SlurmdUser=root
AuthType=auth/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerParameters=sched_interval=1
# A job whose dependency can never be met is cancelled, not left pending.
DependencyParameters=kill_invalid_depend
ReturnToService=2
MailProg=/bin/true
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/slurmctld.log
SlurmdLogFile=$STATE/slurmd.log
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/spool
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    chmod 644 "$CONF"
}

munge_works() { command -v munge >/dev/null && munge -n 2>/dev/null | unmunge >/dev/null 2>&1; }

start_munge() {
    munge_works && return 0
    mkdir -p /run/munge
    chown munge:munge /run/munge
    runuser -u munge -- /usr/sbin/munged || fail "munged did not start"
    local pid=""
    for _ in $(seq 50); do
        pid=$(cat /run/munge/munged.pid 2>/dev/null || true)
        munge_works && break
        sleep 0.1
    done
    munge_works || fail "munged started but munge -n | unmunge fails"
    echo "munged $pid" >>"$STARTED"
}

start_daemon() { # name, pid file, command...
    local name=$1 pidfile=$2
    shift 2
    if [ -n "$(pid_of "$name")" ]; then
        return 0
    fi
    "$@" || fail "$name did not start (see $STATE/$name.log)"
    local pid=""
    for _ in $(seq 50); do
        pid=$(cat "$pidfile" 2>/dev/null || true)
        alive "$pid" && break
        sleep 0.1
    done
    alive "$pid" || fail "$name exited at start (see $STATE/$name.log)"
    echo "$name $pid" >>"$STARTED"
}

wait_idle() {
    local state=""
    for _ in $(seq $((TIMEOUT * 5))); do
        state=$(sinfo -h -N -o %t 2>/dev/null | head -n 1 || true)
        # Exactly `idle`: `idle*` is a node that does not respond.
        [ "$state" = idle ] && return 0
        sleep 0.2
    done
    fail "the node is '${state:-not listed}' after ${TIMEOUT} s, not idle (see $STATE/slurmctld.log and slurmd.log)"
}

# Links Slurm's default configuration path to ours, so that clients in any
# shell find the cluster without SLURM_CONF; leaves someone else's file be.
link_default_conf() {
    if [ -L "$DEFAULT_CONF" ] && [ "$(readlink "$DEFAULT_CONF")" = "$CONF" ]; then
        return 0
    fi
    if [ -e "$DEFAULT_CONF" ] || [ -L "$DEFAULT_CONF" ]; then
        say "$DEFAULT_CONF exists and is not ours: left alone; clients need the export line below"
        return 1
    fi
    mkdir -p "$(dirname "$DEFAULT_CONF")"
    ln -s "$CONF" "$DEFAULT_CONF"
    echo "$DEFAULT_CONF" >"$LINKED"
}

# Removes the link start made, if it is still ours.
unlink_default_conf() {
    [ -f "$LINKED" ] || return 0
    if [ -L "$DEFAULT_CONF" ] && [ "$(readlink "$DEFAULT_CONF")" = "$CONF" ]; then
        rm -f "$DEFAULT_CONF"
    fi
    rm -f "$LINKED"
}

start() {
    [ "$(id -u)" -eq 0 ] || fail "start needs root (it starts munged, slurmctld and slurmd)"
    mkdir -p "$STATE"
    install_packages
    if [ -n "$(pid_of slurmctld)" ] && [ -n "$(pid_of slurmd)" ]; then
        wait_idle
        say "already running"
    else
        write_conf
        start_munge
        start_daemon slurmctld "$STATE/slurmctld.pid" slurmctld -c -i -f "$CONF"
        start_daemon slurmd "$STATE/slurmd.pid" slurmd -f "$CONF"
        wait_idle
        say "one node ($(hostname -s), $(nproc) CPUs) idle"
    fi
    if link_default_conf; then
        say "clients find it at $DEFAULT_CONF (-> $CONF): sbatch works in any shell"
    else
        echo "export SLURM_CONF=$CONF"
    fi
}

stop() {
    [ -f "$STARTED" ] || {
        say "nothing to stop (no $STARTED)"
        return 0
    }
    local name pid
    # The reverse of the start order: slurmd, slurmctld, then munged.
    tac "$STARTED" | while read -r name pid; do
        alive "$pid" || continue
        kill -TERM "$pid" 2>/dev/null || true
        for _ in $(seq 100); do
            alive "$pid" || break
            sleep 0.1
        done
        alive "$pid" && kill -KILL "$pid" 2>/dev/null || true
        say "stopped $name ($pid)"
    done
    rm -f "$STARTED"
    unlink_default_conf
}

status() {
    local any=0 name pid
    if [ -f "$STARTED" ]; then
        while read -r name pid; do
            if alive "$pid"; then
                echo "$name running ($pid)"
                any=1
            else
                echo "$name not running (was $pid)"
            fi
        done <"$STARTED"
    fi
    if [ "$any" -eq 1 ]; then
        echo "node: $(sinfo -h -N -o '%N %t %c CPUs' 2>/dev/null || echo 'sinfo failed')"
        echo "export SLURM_CONF=$CONF"
    else
        echo "not running"
        return 3
    fi
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    status) status ;;
    *)
        sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//' >&2
        exit 2
        ;;
esac

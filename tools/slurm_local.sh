#!/usr/bin/env bash
# A throwaway single-node Slurm cluster from Debian's slurm-wlm packages, unpacked (not installed) into an ignored
# folder and run as the current (root) user without systemd or munge: auth/none + cred/none, proctrack/pgid,
# no cgroups, no accounting. For testing deploy/slurm_eval.sbatch as a real array job here; not a real cluster.
#
#   tools/slurm_local.sh start [RUN_DIR]   # prints RUN_DIR (last line); RUN_DIR/env.sh puts sbatch & co. on PATH
#   tools/slurm_local.sh stop RUN_DIR      # stops both daemons (by their pid files) and removes RUN_DIR
#
# Packages go to SLURM_LOCAL_PKGS (default target/slurm-wlm): `apt-get download` of the names below, then
# `dpkg-deb -x`; the daemons find their libraries and plugins there through wrappers in RUN_DIR/bin.
# Needs: apt-get (with lists; run `apt-get update` once), dpkg-deb, python3 (to pick two free ports).
# auth/none trusts every local connection: the daemons listen on free ports of this machine only for the test.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PKGS=${SLURM_LOCAL_PKGS:-$ROOT/target/slurm-wlm}
DEBS=(slurmctld slurmd slurm-client slurm-wlm-basic-plugins libhwloc15)
SYS=$PKGS/root
LIB=$SYS/usr/lib/x86_64-linux-gnu/slurm-wlm

unpack() {
  if [[ -f $SYS/.unpacked ]]; then return; fi
  mkdir -p "$PKGS/debs"
  # apt-get download writes into the current directory; as root it warns that _apt cannot write there (harmless).
  (cd "$PKGS/debs" && apt-get download "${DEBS[@]}") >&2 || {
    echo "slurm_local: apt-get download ${DEBS[*]} failed (apt-get update first?)" >&2
    exit 1
  }
  rm -rf "$SYS" && mkdir -p "$SYS"
  for d in "$PKGS"/debs/*.deb; do dpkg-deb -x "$d" "$SYS"; done
  local missing
  missing=$(for f in "$SYS"/usr/sbin/slurm{ctld,d,stepd}-wlm "$SYS"/usr/bin/sbatch "$LIB"/libslurmfull.so; do
    LD_LIBRARY_PATH=$LIB:$SYS/usr/lib/x86_64-linux-gnu ldd "$f" | grep 'not found' || true
  done | sort -u)
  if [[ -n "$missing" ]]; then
    echo "slurm_local: libraries missing for the unpacked slurm:" >&2
    echo "$missing" >&2
    exit 1
  fi
  ls "$PKGS"/debs >"$SYS/.unpacked"
}

start() {
  unpack
  local run=${1:-}
  if [[ -z "$run" ]]; then run=$(mktemp -d /tmp/probeact-slurm.XXXXXX); fi
  mkdir -p "$run"/{bin,log,spool/ctld,spool/d}
  run=$(cd "$run" && pwd)
  local ld=$LIB:$SYS/usr/lib/x86_64-linux-gnu host node ports
  host=$(hostname -s)
  # slurmd -C reads this machine's CPUs, sockets and memory; the node line is that plus its loopback address.
  node=$(LD_LIBRARY_PATH=$ld "$SYS/usr/sbin/slurmd-wlm" -C | head -1)
  ports=$(python3 -c 'import socket
s=[socket.socket() for _ in range(2)]
[x.bind(("127.0.0.1", 0)) for x in s]
print(*[x.getsockname()[1] for x in s])')
  read -r pctld pd <<<"$ports"
  cat >"$run/slurm.conf" <<EOF
ClusterName=probeact-local
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$pctld
SlurmdPort=$pd
SlurmUser=$(id -un)
SlurmdUser=$(id -un)
AuthType=auth/none
CredType=cred/none
PluginDir=$LIB
StateSaveLocation=$run/spool/ctld
SlurmdSpoolDir=$run/spool/d
SlurmctldPidFile=$run/slurmctld.pid
SlurmdPidFile=$run/slurmd.pid
SlurmctldLogFile=$run/log/slurmctld.log
SlurmdLogFile=$run/log/slurmd.log
ProctrackType=proctrack/pgid
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
MpiDefault=none
ReturnToService=2
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  local c
  for c in sbatch squeue sinfo scontrol scancel srun salloc; do
    printf '#!/bin/sh\nLD_LIBRARY_PATH=%s SLURM_CONF=%s exec %s "$@"\n' "$ld" "$run/slurm.conf" \
      "$SYS/usr/bin/$c" >"$run/bin/$c"
    chmod +x "$run/bin/$c"
  done
  printf 'export PATH=%s:"$PATH"\nexport SLURM_CONF=%s\n' "$run/bin" "$run/slurm.conf" >"$run/env.sh"
  LD_LIBRARY_PATH=$ld "$SYS/usr/sbin/slurmctld-wlm" -f "$run/slurm.conf" -i
  LD_LIBRARY_PATH=$ld "$SYS/usr/sbin/slurmd-wlm" -f "$run/slurm.conf" -d "$SYS/usr/sbin/slurmstepd-wlm"
  local i state=""
  for i in $(seq 60); do
    state=$("$run/bin/sinfo" -h -o %t 2>/dev/null || true)
    if [[ "$state" == idle ]]; then
      echo "$run"
      return
    fi
    sleep 0.5
  done
  echo "slurm_local: node not idle after 30 s (state '${state}'); logs in $run/log" >&2
  stop "$run" keep
  exit 1
}

stop() {
  local run=${1:?RUN_DIR} d pid
  for d in slurmd slurmctld; do
    if [[ -f $run/$d.pid ]]; then
      pid=$(cat "$run/$d.pid")
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    fi
  done
  if [[ "${2:-}" != keep ]]; then rm -rf "$run"; fi
}

case "${1:-}" in
  start) start "${2:-}" ;;
  stop) stop "${2:-}" ;;
  *)
    echo "usage: $0 start [RUN_DIR] | stop RUN_DIR" >&2
    exit 2
    ;;
esac

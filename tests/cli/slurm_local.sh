# A one-node Slurm cluster on localhost for the tests (sourced): slurm_local_start DIR starts a
# private munged (its own key and socket) and slurmctld + slurmd on free ports with DIR's
# slurm.conf, exports SLURM_CONF and waits until the node is idle; slurm_local_stop stops them.
# Returns 77 (skip) with a message when Slurm or munge is missing or we are not root (slurmd
# runs jobs as their user and needs root for that).
slurm_local_missing() {
  local p
  for p in munged slurmctld slurmd srun sinfo; do
    command -v "$p" >/dev/null 2>&1 || [ -x "/usr/sbin/$p" ] || { echo "$p"; return 0; }
  done
  return 1
}

slurm_local_start() {
  local d=$1 miss
  if miss=$(slurm_local_missing); then
    echo "SKIP: $miss not installed (Debian: slurm-wlm munge; scripts/install-deps.sh installs them)"
    return 77
  fi
  [ "$(id -u)" -eq 0 ] || { echo "SKIP: the local Slurm cluster needs root (slurmd)"; return 77; }
  export PATH="$PATH:/usr/sbin"
  mkdir -p "$d/state" "$d/spool" "$d/log" "$d/munge"
  chmod 700 "$d/munge"
  head -c 1024 /dev/urandom >"$d/munge/munge.key"
  chmod 600 "$d/munge/munge.key"
  munged --key-file="$d/munge/munge.key" --socket="$d/munge/munge.sock" \
    --pid-file="$d/munge/munged.pid" --log-file="$d/munge/munged.log" \
    --seed-file="$d/munge/seed" -f || { echo "munged failed: $(tail -3 "$d/munge/munged.log")"; return 1; }
  local host port
  host=$(hostname -s)
  port=$((20000 + RANDOM % 20000))
  cat >"$d/slurm.conf" <<CONF
ClusterName=hfctest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$d/munge/munge.sock
CredType=cred/munge
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmctldLogFile=$d/log/slurmctld.log
SlurmdLogFile=$d/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=hfc Nodes=ALL Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE:4
CONF
  export SLURM_CONF="$d/slurm.conf"
  SLURM_LOCAL_DIR=$d
  slurmctld -f "$SLURM_CONF" || { echo "slurmctld failed: $(tail -3 "$d/log/slurmctld.log")"; return 1; }
  slurmd -f "$SLURM_CONF" || { echo "slurmd failed: $(tail -3 "$d/log/slurmd.log")"; return 1; }
  local i
  for i in $(seq 1 60); do
    if sinfo -h -o '%t' 2>/dev/null | grep -qx idle; then return 0; fi
    sleep 0.5
  done
  echo "the local Slurm node did not become idle: $(sinfo 2>&1 | tail -2); $(tail -3 "$d/log/slurmctld.log")"
  return 1
}

slurm_local_stop() {
  local d=${SLURM_LOCAL_DIR:-}
  [ -n "$d" ] || return 0
  local f
  for f in "$d/slurmd.pid" "$d/slurmctld.pid" "$d/munge/munged.pid"; do
    [ -f "$f" ] && kill "$(cat "$f")" 2>/dev/null
  done
  sleep 0.5
  for f in "$d/slurmd.pid" "$d/slurmctld.pid" "$d/munge/munged.pid"; do
    [ -f "$f" ] && kill -9 "$(cat "$f")" 2>/dev/null
  done
  SLURM_LOCAL_DIR=
  return 0
}

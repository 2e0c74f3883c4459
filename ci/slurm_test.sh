#!/usr/bin/env bash
# `nspg sweep slurm` against a real Slurm: starts a single-node cluster on this machine (munged,
# slurmctld and slurmd on localhost, configured in a scratch folder, ports off the defaults),
# submits a tiny sweep as a job array, waits for it, and checks every cell's run folder through
# `nspg sweep status`. It stops only the daemons it started and removes its scratch folder.
#
# Needs root (or sudo) and Debian's slurm-wlm and munge (installed by ci/setup.sh).
# Usage: ci/slurm_test.sh   (NSPG_BIN: the nspg binary; default target/release/nspg)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
NSPG="${NSPG_BIN:-$ROOT/target/release/nspg}"
log() { printf '[slurm-test] %s\n' "$*"; }
fail() { printf '[slurm-test] FAILED: %s\n' "$*" >&2; exit 1; }

[ -x "$NSPG" ] || fail "$NSPG is not built (cargo build --release -p nspg-cli --bins)"
for cmd in munged munge unmunge slurmctld slurmd sbatch squeue sinfo scontrol; do
  command -v "$cmd" >/dev/null 2>&1 || fail "$cmd not found: install slurm-wlm and munge (bash ci/setup.sh)"
done
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"

SCRATCH="$(mktemp -d /tmp/nspg-slurm.XXXXXX)"
chmod 755 "$SCRATCH"
STARTED_MUNGE=0
STARTED_SLURM=0
cleanup() {
  set +e
  if [ "$STARTED_SLURM" = 1 ]; then
    SLURM_CONF="$SCRATCH/slurm.conf" scontrol shutdown >/dev/null 2>&1
    for f in slurmctld slurmd; do
      for _ in $(seq 50); do
        [ -f "$SCRATCH/$f.pid" ] && kill -0 "$(cat "$SCRATCH/$f.pid")" 2>/dev/null || break
        sleep 0.1
      done
      [ -f "$SCRATCH/$f.pid" ] && $SUDO kill "$(cat "$SCRATCH/$f.pid")" 2>/dev/null
    done
  fi
  if [ "$STARTED_MUNGE" = 1 ] && [ -f /run/munge/munged.pid ]; then
    $SUDO kill "$(cat /run/munge/munged.pid)" 2>/dev/null
  fi
  rm -rf "$SCRATCH"
}
trap cleanup EXIT

# ---------------------------------------------------------------- munge
if ! (munge -n | unmunge) >/dev/null 2>&1; then
  log "starting munged"
  $SUDO mkdir -p /run/munge
  $SUDO chown munge:munge /run/munge
  $SUDO su -s /bin/sh munge -c munged
  STARTED_MUNGE=1
  for _ in $(seq 50); do (munge -n | unmunge) >/dev/null 2>&1 && break; sleep 0.1; done
  (munge -n | unmunge) >/dev/null 2>&1 || fail "munged does not answer"
fi

# ---------------------------------------------------------------- slurm
HOST="$(hostname -s)"
CPUS="$(nproc)"
MEM_MB="$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)"
mkdir -p "$SCRATCH/state" "$SCRATCH/spool"
cat > "$SCRATCH/slurm.conf" <<EOF
ClusterName=nspgtest
SlurmctldHost=${HOST}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$SCRATCH/state
SlurmdSpoolDir=$SCRATCH/spool
SlurmctldPidFile=$SCRATCH/slurmctld.pid
SlurmdPidFile=$SCRATCH/slurmd.pid
SlurmctldLogFile=$SCRATCH/slurmctld.log
SlurmdLogFile=$SCRATCH/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=${HOST} NodeAddr=127.0.0.1 CPUs=${CPUS} RealMemory=${MEM_MB} State=UNKNOWN
PartitionName=debug Nodes=${HOST} Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$SCRATCH/slurm.conf"
log "starting slurmctld and slurmd ($HOST, $CPUS CPUs)"
$SUDO env SLURM_CONF="$SLURM_CONF" slurmctld -f "$SLURM_CONF"
STARTED_SLURM=1
$SUDO env SLURM_CONF="$SLURM_CONF" slurmd -f "$SLURM_CONF"
for _ in $(seq 100); do
  sinfo -h -o '%T' 2>/dev/null | grep -q '^idle' && break
  sleep 0.2
done
sinfo -h -o '%T' | grep -q '^idle' || { tail -5 "$SCRATCH/slurmctld.log" "$SCRATCH/slurmd.log" >&2; fail "the node did not become idle"; }

# ---------------------------------------------------------------- a tiny sweep
"$NSPG" dataset generate --env hopper-random-v2 --steps 600 --seed 0 --out "$SCRATCH/h.hdf5" >/dev/null
cat > "$SCRATCH/sweep.toml" <<EOF
algos = ["nsac", "bc"]
allow_defaults = true
seeds = [0, 1]
checkpoint_every = 10
[[tasks]]
task = "hopper-random-v2"
dataset = "$SCRATCH/h.hdf5"
[set]
"train.steps" = 20
"train.batch_size" = 16
"train.eval_every" = 10
"train.eval_episodes" = 1
"train.final_window" = 20
"train.log_every" = 10
"train.cuda_if_available" = false
"agent.hidden_dims" = [16, 16]
"agent.num_critics" = 2
"agent.num_target_samples" = 2
"agent.eval_candidates" = 2
EOF
JOB="$("$NSPG" sweep slurm "$SCRATCH/sweep.toml" --out "$SCRATCH/sw" --partition debug --time 00:10:00 --max-parallel 2)"
[[ "$JOB" =~ ^[0-9]+$ ]] || fail "sweep slurm printed '$JOB', not a job id"
log "submitted job array $JOB (4 cells, 2 at a time)"
for _ in $(seq 600); do
  [ -z "$(squeue -h -j "$JOB" 2>/dev/null)" ] && break
  sleep 0.5
done
[ -z "$(squeue -h -j "$JOB" 2>/dev/null)" ] || { squeue; fail "job $JOB still queued or running after 5 minutes"; }
STATUS="$("$NSPG" sweep status "$SCRATCH/sw")"
echo "$STATUS"
echo "$STATUS" | grep -q '^4 cells: 4 done$' || {
  tail -n 20 "$SCRATCH"/sw/slurm/*.out "$SCRATCH"/sw/*/train.log >&2 || true
  fail "not every cell is done"
}
for i in 0 1 2 3; do
  [ -f "$SCRATCH/sw/slurm/${JOB}_${i}.out" ] || fail "no Slurm output for array task $i"
done
grep -q '"runner": "slurm"' "$SCRATCH"/sw/hopper-random-v2-bc-s1/exit.json || fail "exit.json not written by the array task"
log "4 cells trained by Slurm array job $JOB"

# ---------------------------------------------------------------- requeue: the task resumes
sed -e 's/^"train.steps" = 20$/"train.steps" = 4000/' -e 's/^"train.eval_every" = 10$/"train.eval_every" = 4000/' \
  -e 's/^"train.final_window" = 20$/"train.final_window" = 4000/' -e 's/^algos = .*/algos = ["nsac"]/' -e 's/^seeds = .*/seeds = [5]/' \
  "$SCRATCH/sweep.toml" > "$SCRATCH/long.toml"
JOB2="$("$NSPG" sweep slurm "$SCRATCH/long.toml" --out "$SCRATCH/long")"
CELL="$SCRATCH/long/hopper-random-v2-nsac-s5"
for _ in $(seq 600); do [ -f "$CELL/checkpoints/latest" ] && break; sleep 0.1; done
[ -f "$CELL/checkpoints/latest" ] || fail "the long cell wrote no checkpoint within a minute"
[ ! -f "$CELL/summary.json" ] || fail "the long cell finished before it could be requeued; make it longer"
scontrol requeue "${JOB2}_0" || scontrol requeue "$JOB2"
log "requeued ${JOB2}_0 at $(cat "$CELL/checkpoints/latest")"
# A requeued job waits for a begin time Slurm sets a while ahead; let it start at once.
for _ in $(seq 50); do
  [ -n "$(squeue -h -j "$JOB2" -t PENDING 2>/dev/null)" ] && break
  sleep 0.2
done
scontrol update JobId="$JOB2" StartTime=now >/dev/null 2>&1 || true
for _ in $(seq 1200); do
  [ -z "$(squeue -h -j "$JOB2" 2>/dev/null)" ] && [ -f "$CELL/summary.json" ] && break
  sleep 0.5
done
[ -f "$CELL/summary.json" ] || { squeue; tail -n 20 "$CELL/train.log" >&2; fail "the requeued cell did not finish within 10 minutes"; }
grep -q '"event":"resume"' "$CELL/run.jsonl" || { cat "$CELL/run.jsonl" >&2; fail "the requeued task did not resume from its checkpoint"; }
[ "$(grep -c '"event":"start"' "$CELL/run.jsonl")" = 1 ] || fail "the requeued task started its run over"
log "passed: 4 cells trained by Slurm array job $JOB; requeued task ${JOB2}_0 resumed ($(grep '"event":"resume"' "$CELL/run.jsonl"))"

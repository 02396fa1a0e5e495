#!/usr/bin/env bash
# LAUNCHER=slurm: the masks stage of the demo runs through srun on a one-node Slurm cluster
# started on localhost (tests/cli/slurm_local.sh), and its outputs are byte-identical to a
# local run's. Skips (77) where slurm-wlm or munge is missing.
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/slurm_local.sh"
[ -n "${HFC_DATA_DIR:-}" ] && [ -f "$HFC_DATA_DIR/makehuman/mesh/base.obj" ] ||
  { echo "SKIP: HFC_DATA_DIR (MakeHuman assets) missing"; exit 77; }
trap 'slurm_local_stop; rm -rf "$T"' EXIT
slurm_local_start "$T/slurm"
rc=$?
[ $rc -eq 77 ] && exit 77
[ $rc -eq 0 ] || { fail "local Slurm cluster did not start"; finish; }
pass

OPTS="--cameras 3 --frames 2 --size 128x128 --scan-frames 0 --board-frames 0"
MK=(make -s -f "$HFC_SOURCE_DIR/Makefile.pipeline" SYNTH_OPTS="$OPTS" THREADS=1
    HFC_BUILD_DIR="$(dirname "$HFC_BIN")")
expect_ok timeout 60 srun --quiet -N1 -n1 echo hello-from-srun
assert_grep '^hello-from-srun$' "$LAST_STDOUT"

# Local reference, then the same studio rendered and keyed through srun (make -j4: several
# job steps at once on the one node).
expect_ok "${MK[@]}" STUDIO="$T/local" masks
expect_ok timeout 600 "${MK[@]}" STUDIO="$T/slurm-run" LAUNCHER=slurm -j4 masks
n=0
for f in $(cd "$T/local" && find masks images -type f -name '*.png' | sort); do
  if cmp -s "$T/local/$f" "$T/slurm-run/$f"; then n=$((n + 1)); else fail "$f differs between the local and the srun run"; fi
done
assert_near "$n" 12 0 "(3 cameras x 2 frames: images and masks identical)"
# The recipes really ran as job steps: the controller's log has them.
steps=$(grep -c 'sched: _slurm_rpc_allocate_resources\|_slurm_rpc_job_step_create\|StepId=' "$T/slurm/log/slurmctld.log" || true)
if [ "${steps:-0}" -ge 7 ]; then pass; else fail "only ${steps:-0} Slurm job steps logged (want >= 7: synth + 6 masks)"; fi
expect_fail "LAUNCHER must be local or slurm, not 'pbs'" "${MK[@]}" STUDIO="$T/x" LAUNCHER=pbs masks
finish

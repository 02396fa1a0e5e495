#!/bin/bash
# Runs tests/mpi/mpi_dist_train with 1 and with 2 processes (same global batch of 16, 20 steps)
# and requires equal weights and optimiser state to 1e-5. Exit 77 (skip) without mpirun or MPI.
# Usage: run_mpi_dist.sh PATH/TO/mpi_dist_train
set -u
BIN=$1
command -v mpirun >/dev/null 2>&1 || { echo "no mpirun: skipped"; exit 77; }
: "${HFC_TEST_TMP:=/tmp}"
mkdir -p "$HFC_TEST_TMP"
T=$(mktemp -d "$HFC_TEST_TMP/mpi-XXXXXX")
trap 'rm -rf "$T"' EXIT
# Root in containers and CI; shared-memory transport only (no network, no CMA ptrace).
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_btl=self,vader OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_hwloc_base_binding_policy=none
export OMP_NUM_THREADS=1
# Open MPI keeps allocations until exit; LeakSanitizer (sanitizer builds) would call them leaks.
export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0"
for np in 1 2; do
  mpirun -np $np "$BIN" "$T/np$np.safetensors" 20 16
  rc=$?
  if [ $rc -eq 77 ]; then echo "no MPI in this build: skipped"; exit 77; fi
  if [ $rc -ne 0 ]; then echo "FAIL: mpirun -np $np exited $rc"; exit 1; fi
done
"$BIN" --compare "$T/np1.safetensors" "$T/np2.safetensors" 1e-5 || { echo "FAIL: 1 and 2 processes differ"; exit 1; }
echo "1 passed, 0 failed"

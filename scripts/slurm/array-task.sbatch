#!/bin/bash
# One task of a job array that computes a diagnose-benchmark run by run or a Table 2 cell
# by cell: the CLI's `--task N --results DIR`.
#
# Each array task runs
#   $DBW_BIN $COMMAND $FLAGS --task "$SLURM_ARRAY_TASK_ID" --results "$RESULTS"
# COMMAND diagnose-benchmark: run SLURM_ARRAY_TASK_ID (seed + id) into RESULTS/run-NNNNN.json;
# COMMAND table2: cell SLURM_ARRAY_TASK_ID (the paper's order) into RESULTS/cell-NN.json.
# Each file holds its result beside the settings it was computed with, so that the
# reduction refuses results of two benchmarks or tables. A task that fails exits non-zero
# and writes nothing; the reduction then names what is missing.
#
# Inputs, as environment variables (sbatch passes the submitter's environment by default):
#   COMMAND  diagnose-benchmark or table2
#   RESULTS  the directory the tasks write into (shared by the nodes; created if missing;
#            it must hold no other computation's results)
#   FLAGS    optional: the command's flags, split on whitespace, the same for every task
#            and for the in-process run you compare with (diagnose-benchmark: --runs N
#            --seed S at least). Export it rather than passing it with --export=...: sbatch
#            splits --export at commas.
#   DBW_BIN  optional: the damp-by-wire binary [damp-by-wire on PATH]
# Relative paths are read from the job's working directory (where sbatch was run).
#
# scripts/slurm/submit-array.sh submits this array and its reduction (array-reduce.sbatch).
#SBATCH --job-name=dbw-array
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1

set -euo pipefail

die() { echo "array-task.sbatch: $*" >&2; exit 2; }

case "${COMMAND:-}" in
  diagnose-benchmark|table2) ;;
  *) die "COMMAND=${COMMAND:-}: expected diagnose-benchmark or table2 (see the top of this script)" ;;
esac
[[ -n "${RESULTS:-}" ]] || die "RESULTS is not set: the directory the tasks write into (see the top of this script)"
[[ -n "${SLURM_ARRAY_TASK_ID:-}" ]] || die "SLURM_ARRAY_TASK_ID is not set: submit as a job array, sbatch --array=0-(N-1)"
bin="${DBW_BIN:-damp-by-wire}"
command -v "$bin" > /dev/null || die "DBW_BIN=$bin: not found on this node (PATH=$PATH): set DBW_BIN to the binary's path"

flags=()
read -r -d '' -a flags <<< "${FLAGS:-}" || true

echo "array-task.sbatch: job ${SLURM_ARRAY_JOB_ID:-?} task $SLURM_ARRAY_TASK_ID on $(hostname -s): $bin $COMMAND ${FLAGS:-} --task $SLURM_ARRAY_TASK_ID --results $RESULTS" >&2
exec "$bin" "$COMMAND" ${flags[@]+"${flags[@]}"} --task "$SLURM_ARRAY_TASK_ID" --results "$RESULTS"

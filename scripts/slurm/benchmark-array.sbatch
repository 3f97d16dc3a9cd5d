#!/bin/bash
# One run of a diagnose-benchmark per task of a Slurm job array.
#
# Each array task runs
#   $DBW_BIN diagnose-benchmark $BENCH_FLAGS --task "$SLURM_ARRAY_TASK_ID" --results "$RESULTS"
# which makes and diagnoses the benchmark's run SLURM_ARRAY_TASK_ID (seed + task id) and
# writes RESULTS/run-NNNNN.json: the run's result beside the benchmark's settings (runs,
# seed, duration, noise), so that the reduction refuses results of two benchmarks. A run
# whose truth cannot be made fails its task (exit non-zero) and writes nothing; the
# reduction then names it as missing.
#
# Inputs, as environment variables (sbatch passes the submitter's environment by default):
#   RESULTS      the directory the tasks write into (shared by the nodes; created if
#                missing; it must hold no other benchmark's results)
#   BENCH_FLAGS  the benchmark's flags, split on whitespace, the same for every task and
#                the in-process run you compare with: "--runs 100 --seed 1000" at least
#                (--duration-s, --noise too). Export it rather than passing it with
#                --export=...: sbatch splits --export at commas.
#   DBW_BIN      optional: the damp-by-wire binary [damp-by-wire on PATH]
# Relative paths are read from the job's working directory (where sbatch was run).
#
# scripts/slurm/submit-benchmark.sh submits this array and its reduction
# (benchmark-reduce.sbatch) after it.
#SBATCH --job-name=dbw-benchmark
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1

set -euo pipefail

die() { echo "benchmark-array.sbatch: $*" >&2; exit 2; }

[[ -n "${RESULTS:-}" ]] || die "RESULTS is not set: the directory the tasks write into (see the top of this script)"
[[ -n "${BENCH_FLAGS:-}" ]] || die "BENCH_FLAGS is not set: the benchmark's flags, e.g. \"--runs 100 --seed 1000\" (see the top of this script)"
[[ -n "${SLURM_ARRAY_TASK_ID:-}" ]] || die "SLURM_ARRAY_TASK_ID is not set: submit as a job array, sbatch --array=0-(RUNS-1)"
bin="${DBW_BIN:-damp-by-wire}"
command -v "$bin" > /dev/null || die "DBW_BIN=$bin: not found on this node (PATH=$PATH): set DBW_BIN to the binary's path"

flags=()
read -r -d '' -a flags <<< "$BENCH_FLAGS" || true

echo "benchmark-array.sbatch: job ${SLURM_ARRAY_JOB_ID:-?} task $SLURM_ARRAY_TASK_ID on $(hostname -s): $bin diagnose-benchmark $BENCH_FLAGS --task $SLURM_ARRAY_TASK_ID --results $RESULTS" >&2
exec "$bin" diagnose-benchmark "${flags[@]}" --task "$SLURM_ARRAY_TASK_ID" --results "$RESULTS"

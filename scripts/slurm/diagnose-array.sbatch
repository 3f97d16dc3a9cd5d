#!/bin/bash
# One bag of a diagnose-many study per task of a Slurm job array.
#
# Each array task runs
#   $DBW_BIN diagnose-many --list "$LIST" --task "$SLURM_ARRAY_TASK_ID" --results "$RESULTS" $MODEL_FLAGS
# which diagnoses the list's bag number SLURM_ARRAY_TASK_ID (0-based, blank and # lines not
# counted) and writes RESULTS/NNNNN-NAME.json. A bag that cannot be read or diagnosed is
# written with its error (the task still exits 0) and the reduction lists it in `failed`.
#
# Inputs, as environment variables (sbatch passes the submitter's environment by default):
#   LIST         the study's list file: one bag per line, `PATH key=value ...`, `#` comments,
#                a relative PATH read from the list's directory. The study records each
#                bag's path as the list resolves it: give the list the same way (relative or
#                absolute) as to an in-process `diagnose-many --list` you compare with.
#   RESULTS      the directory the tasks write their results into (on a filesystem the
#                nodes share; created if missing; it must hold no other study's results).
#   MODEL_FLAGS  optional: diagnose's model flags, split on whitespace, e.g.
#                "--effects mount_compliance,coil_lag --holdout 0.3". Export it rather than
#                passing it with --export=MODEL_FLAGS=...: sbatch splits --export at commas.
#   DBW_BIN      optional: the damp-by-wire binary [damp-by-wire on PATH].
# The script's own arguments are appended to the model flags as given (spaces kept).
# Relative paths are read from the job's working directory: the directory sbatch was run
# from, unless --chdir says otherwise.
#
# On a cluster (scripts/slurm/submit-study.sh does this, counts N and submits the
# reduction scripts/slurm/reduce.sbatch after it):
#   export LIST=study.list RESULTS=build/results MODEL_FLAGS="--effects mount_compliance,coil_lag"
#   export DBW_BIN=$PWD/target/release/damp-by-wire
#   mkdir -p build/results/logs
#   sbatch --array=0-$((N-1)) --output='build/results/logs/diagnose-%A_%a.out' scripts/slurm/diagnose-array.sbatch
#
# One diagnosis judges its candidate effects on min(2, the CPUs it sees) threads; pass
# --cpus-per-task=2 to sbatch to give it both.
#SBATCH --job-name=dbw-diagnose
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1

set -euo pipefail

die() { echo "diagnose-array.sbatch: $*" >&2; exit 2; }

[[ -n "${LIST:-}" ]] || die "LIST is not set: the study's list file (see the top of this script)"
[[ -n "${RESULTS:-}" ]] || die "RESULTS is not set: the directory the tasks write into (see the top of this script)"
[[ -n "${SLURM_ARRAY_TASK_ID:-}" ]] || die "SLURM_ARRAY_TASK_ID is not set: submit as a job array, sbatch --array=0-(N-1)"
[[ -r "$LIST" ]] || die "LIST=$LIST: no such readable file (working directory $PWD)"
bin="${DBW_BIN:-damp-by-wire}"
command -v "$bin" > /dev/null || die "DBW_BIN=$bin: not found on this node (PATH=$PATH): set DBW_BIN to the binary's path"

# MODEL_FLAGS split on whitespace (newlines too), without glob expansion.
model=()
read -r -d '' -a model <<< "${MODEL_FLAGS:-}" || true

echo "diagnose-array.sbatch: job ${SLURM_ARRAY_JOB_ID:-?} task $SLURM_ARRAY_TASK_ID on $(hostname -s): $bin diagnose-many --list $LIST --task $SLURM_ARRAY_TASK_ID --results $RESULTS ${MODEL_FLAGS:-} $*" >&2
exec "$bin" diagnose-many --list "$LIST" --task "$SLURM_ARRAY_TASK_ID" --results "$RESULTS" ${model[@]+"${model[@]}"} "$@"

#!/bin/bash
# Submits a diagnose-benchmark to Slurm: a job array with one task per run
# (scripts/slurm/benchmark-array.sbatch), then its scoring (benchmark-reduce.sbatch) with
# --dependency=afterany:<array job id>.
#
# Usage:
#   scripts/slurm/submit-benchmark.sh RESULTS OUT --runs N [BENCHMARK FLAG...]
#     RESULTS  a new or empty directory for the per-run results (shared by the nodes)
#     OUT      the scores' JSON file the reduction writes (the table beside it, .txt)
#     --runs N and the benchmark's other flags (--seed, --duration-s, --noise)
#   e.g.
#   DBW_BIN=$PWD/target/release/damp-by-wire scripts/slurm/submit-benchmark.sh build/bench-results build/benchmark.json --runs 100 --seed 1000
#
# Environment (all optional): DBW_BIN, DBW_SBATCH_ARGS, ARRAY_MAX_RUNNING and LOGS
# [RESULTS/logs], as submit-study.sh reads them.
# Prints the two job ids (array_job=ID, reduce_job=ID).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
die() { echo "submit-benchmark.sh: $*" >&2; exit 2; }
usage() { sed -n '6,10p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2; exit 2; }

[[ $# -ge 4 ]] || usage
results="$1" out="$2"
shift 2
for a in "$results" "$out"; do
  [[ "$a" != -* ]] || die "\`$a\` looks like a flag, not RESULTS OUT (the benchmark's flags come after OUT)"
done
for a in "$@"; do
  case "$a" in
    --task|--task=*|--results|--results=*|--from-results|--from-results=*|--only|--only=*|--keep|--keep=*|--json)
      die "\`$a\` is set by the jobs themselves: give only the benchmark's flags" ;;
  esac
done
runs=""
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  case "${args[$i]}" in
    --runs) runs="${args[$((i + 1))]:-}" ;;
    --runs=*) runs="${args[$i]#--runs=}" ;;
  esac
done
[[ "$runs" =~ ^[1-9][0-9]*$ ]] || die "--runs N is needed (a positive number; got \`$runs\`): the array has one task per run"
command -v sbatch > /dev/null || die "sbatch not found: run this on a host of the Slurm cluster"
bin="${DBW_BIN:-damp-by-wire}"
command -v "$bin" > /dev/null || die "DBW_BIN=$bin: not found: set DBW_BIN to the damp-by-wire binary's path"
for a in "$@"; do
  [[ "$a" =~ [[:space:]] ]] && die "\`$a\`: a flag with whitespace cannot travel in BENCH_FLAGS"
done

# Before anything is submitted: the CLI checks the flags the tasks will get, and --task N
# (one past the last run) makes it stop there, having run and written nothing.
if check=$("$bin" diagnose-benchmark "$@" --task "$runs" --results "$results" 2>&1 > /dev/null); then
  die "the CLI accepted --task $runs for a benchmark of $runs runs"
fi
if [[ "$check" != *"the benchmark has $runs runs"* ]]; then
  die "$bin diagnose-benchmark refused the flags, nothing submitted: $check"
fi
if [[ -d "$results" ]]; then
  stale=("$results"/*.json)
  [[ -e "${stale[0]}" ]] && die "RESULTS=$results holds ${#stale[@]} result files already: give a new or empty directory"
fi
logs="${LOGS:-$results/logs}"
mkdir -p "$results" "$logs"

extra=()
read -r -d '' -a extra <<< "${DBW_SBATCH_ARGS:-}" || true
range="0-$((runs - 1))"
if [[ -n "${ARRAY_MAX_RUNNING:-}" ]]; then
  [[ "$ARRAY_MAX_RUNNING" =~ ^[1-9][0-9]*$ ]] || die "ARRAY_MAX_RUNNING=$ARRAY_MAX_RUNNING: not a positive number"
  range="$range%$ARRAY_MAX_RUNNING"
fi

export RESULTS="$results" BENCH_FLAGS="$*"
[[ -n "${DBW_BIN:-}" ]] && export DBW_BIN
if ! array_out=$(sbatch --parsable --array="$range" --output="$logs/benchmark-%A_%a.out" \
  ${extra[@]+"${extra[@]}"} "$here/benchmark-array.sbatch"); then
  die "sbatch of the array failed (see its error above), nothing submitted"
fi
array_id="${array_out%%;*}"
[[ "$array_id" =~ ^[0-9]+$ ]] || die "sbatch --parsable printed \`$array_out\`, not a job id"

export OUT="$out"
if ! reduce_out=$(sbatch --parsable --dependency="afterany:$array_id" \
  --output="$logs/benchmark-reduce-%j.out" ${extra[@]+"${extra[@]}"} "$here/benchmark-reduce.sbatch"); then
  die "sbatch of the reduction failed (see its error above); the array job $array_id is queued: scancel $array_id, or submit the reduction yourself (scripts/slurm/benchmark-reduce.sbatch)"
fi
reduce_id="${reduce_out%%;*}"
[[ "$reduce_id" =~ ^[0-9]+$ ]] || die "sbatch --parsable printed \`$reduce_out\`, not a job id (the array job $array_id is queued)"

echo "submit-benchmark.sh: $runs runs: array job $array_id (tasks $range), scoring job $reduce_id after it; the scores: $out; logs: $logs/" >&2
echo "array_job=$array_id"
echo "reduce_job=$reduce_id"

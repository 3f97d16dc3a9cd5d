#!/bin/bash
# Submits a diagnose-benchmark (one array task per run) or a Table 2 (one per cell) to
# Slurm: the array of scripts/slurm/array-task.sbatch, then its reduction
# (array-reduce.sbatch) with --dependency=afterany:<array job id>.
#
# Usage:
#   scripts/slurm/submit-array.sh COMMAND RESULTS OUT [FLAG...]
#     COMMAND  diagnose-benchmark or table2
#     RESULTS  a new or empty directory for the per-task results (shared by the nodes)
#     OUT      the JSON file the reduction writes (the table beside it, .txt)
#     FLAG...  the command's flags: diagnose-benchmark --runs N --seed S [--duration-s ..
#              --noise ..]; table2 [--seeds .. --train-seeds .. --car .. --index ..]
#   e.g.
#   DBW_BIN=$PWD/target/release/damp-by-wire scripts/slurm/submit-array.sh diagnose-benchmark build/bench-results build/benchmark.json --runs 100 --seed 1000
#   DBW_BIN=$PWD/target/release/damp-by-wire scripts/slurm/submit-array.sh table2 build/table2-cells build/table2.json
#
# The number of tasks is the CLI's: it is asked with a task far past the end, which it
# refuses, naming how many runs or cells there are, having computed and written nothing.
# Environment (all optional): DBW_BIN, DBW_SBATCH_ARGS, ARRAY_MAX_RUNNING and LOGS
# [RESULTS/logs], as submit-study.sh reads them.
# Prints the two job ids (array_job=ID, reduce_job=ID).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
die() { echo "submit-array.sh: $*" >&2; exit 2; }
usage() { sed -n '7,15p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2; exit 2; }

[[ $# -ge 3 ]] || usage
command="$1" results="$2" out="$3"
shift 3
case "$command" in
  diagnose-benchmark|table2) ;;
  *) die "COMMAND=$command: expected diagnose-benchmark or table2 (diagnose-many has submit-study.sh)" ;;
esac
for a in "$results" "$out"; do
  [[ "$a" != -* ]] || die "\`$a\` looks like a flag, not RESULTS OUT (the command's flags come after OUT)"
done
for a in "$@"; do
  case "$a" in
    --task|--task=*|--results|--results=*|--from-results|--from-results=*|--only|--only=*|--keep|--keep=*|--json|--out|--out=*|--ladder|--capacity)
      die "\`$a\`: the jobs set or cannot take it; give only the computation's flags" ;;
  esac
  [[ "$a" =~ [[:space:]] ]] && die "\`$a\`: a flag with whitespace cannot travel in FLAGS"
done
command -v sbatch > /dev/null || die "sbatch not found: run this on a host of the Slurm cluster"
bin="${DBW_BIN:-damp-by-wire}"
command -v "$bin" > /dev/null || die "DBW_BIN=$bin: not found: set DBW_BIN to the damp-by-wire binary's path"

# The CLI checks the flags the tasks will get and says how many tasks there are.
far=999999999
if said=$("$bin" "$command" "$@" --task "$far" --results "$results" 2>&1 > /dev/null); then
  die "the CLI accepted --task $far"
fi
if [[ "$said" =~ has\ ([0-9]+)\ (runs|cells) ]]; then
  n="${BASH_REMATCH[1]}"
else
  die "$bin $command refused the flags, nothing submitted: $said"
fi
((n > 0)) || die "$command has no task to run ($said)"
case "$out" in
  "${results%/}"/*) die "OUT=$out is inside RESULTS=$results, which the reduction reads every *.json of: put it beside" ;;
esac
if [[ -d "$results" ]]; then
  stale=("$results"/*.json)
  [[ -e "${stale[0]}" ]] && die "RESULTS=$results holds ${#stale[@]} result files already: give a new or empty directory"
fi
logs="${LOGS:-$results/logs}"
mkdir -p "$results" "$logs"

extra=()
read -r -d '' -a extra <<< "${DBW_SBATCH_ARGS:-}" || true
range="0-$((n - 1))"
if [[ -n "${ARRAY_MAX_RUNNING:-}" ]]; then
  [[ "$ARRAY_MAX_RUNNING" =~ ^[1-9][0-9]*$ ]] || die "ARRAY_MAX_RUNNING=$ARRAY_MAX_RUNNING: not a positive number"
  range="$range%$ARRAY_MAX_RUNNING"
fi

export COMMAND="$command" RESULTS="$results" FLAGS="$*"
[[ -n "${DBW_BIN:-}" ]] && export DBW_BIN
if ! array_out=$(sbatch --parsable --array="$range" --output="$logs/$command-%A_%a.out" \
  ${extra[@]+"${extra[@]}"} "$here/array-task.sbatch"); then
  die "sbatch of the array failed (see its error above), nothing submitted"
fi
array_id="${array_out%%;*}"
[[ "$array_id" =~ ^[0-9]+$ ]] || die "sbatch --parsable printed \`$array_out\`, not a job id"

export OUT="$out"
if ! reduce_out=$(sbatch --parsable --dependency="afterany:$array_id" \
  --output="$logs/$command-reduce-%j.out" ${extra[@]+"${extra[@]}"} "$here/array-reduce.sbatch"); then
  die "sbatch of the reduction failed (see its error above); the array job $array_id is queued: scancel $array_id, or submit the reduction yourself (scripts/slurm/array-reduce.sbatch)"
fi
reduce_id="${reduce_out%%;*}"
[[ "$reduce_id" =~ ^[0-9]+$ ]] || die "sbatch --parsable printed \`$reduce_out\`, not a job id (the array job $array_id is queued)"

echo "submit-array.sh: $command, $n tasks: array job $array_id (tasks $range), reduction job $reduce_id after it; the result: $out; logs: $logs/" >&2
echo "array_job=$array_id"
echo "reduce_job=$reduce_id"

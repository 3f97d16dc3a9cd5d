#!/bin/bash
# Submits a diagnose-many study to Slurm: a job array with one task per bag of the list
# (scripts/slurm/diagnose-array.sbatch), then its reduction (scripts/slurm/reduce.sbatch)
# with --dependency=afterany:<array job id>, so that the study is reduced once every task
# has ended, also when some failed (a bag that could not be diagnosed is in `failed`).
#
# Usage:
#   scripts/slurm/submit-study.sh LIST RESULTS OUT [MODEL FLAG...]
#     LIST     the list file: one bag per line, `PATH key=value ...`, `#` comments
#     RESULTS  a new or empty directory for the per-bag results (shared by the nodes)
#     OUT      the study directory the reduction writes; the --json study goes to OUT.json
#     MODEL FLAG...  diagnose's model flags for every bag, e.g. --effects mount_compliance,coil_lag
#   e.g.
#   DBW_BIN=$PWD/target/release/damp-by-wire scripts/slurm/submit-study.sh study.list build/results build/study --effects mount_compliance,coil_lag,payload
#
# Environment (all optional):
#   DBW_BIN          the damp-by-wire binary, on this host and the nodes [damp-by-wire on PATH]
#   STUDY_JSON       where the reduction writes the --json study [OUT.json]
#   LOGS             the directory of the jobs' Slurm output files [RESULTS/logs]
#   DBW_SBATCH_ARGS  more sbatch options for both jobs, split on whitespace,
#                    e.g. "--partition=short --time=00:30:00 --account=proj"
#   ARRAY_MAX_RUNNING  at most this many array tasks at once (--array=0-(N-1)%K)
#   MODEL_FLAGS      model flags put before the arguments' (as diagnose-array.sbatch reads it)
# Relative paths are read from the directory you run this from, which is also the jobs'
# working directory (sbatch's default).
#
# Prints the two job ids (array_job=ID, reduce_job=ID); follow them with
#   squeue -j ARRAY_ID,REDUCE_ID      and, after the end, the files in LOGS.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
die() { echo "submit-study.sh: $*" >&2; exit 2; }
usage() { sed -n '7,12p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2; exit 2; }

[[ $# -ge 3 ]] || usage
list="$1" results="$2" out="${3%/}"
shift 3
for a in "$list" "$results" "$out"; do
  [[ "$a" != -* ]] || die "\`$a\` looks like a flag, not LIST RESULTS OUT (model flags come after OUT)"
done
[[ -f "$list" && -r "$list" ]] || die "LIST=$list: no such readable file"
command -v sbatch > /dev/null || die "sbatch not found: run this on a host of the Slurm cluster"
bin="${DBW_BIN:-damp-by-wire}"
command -v "$bin" > /dev/null || die "DBW_BIN=$bin: not found: set DBW_BIN to the damp-by-wire binary's path"

# The list's bags, counted as diagnose-many reads the list: each line trimmed of
# whitespace; an empty one or one starting with # is not a bag. (A last line without a
# newline counts; a CR of CRLF ends is whitespace.)
n=0
while IFS= read -r line || [[ -n "$line" ]]; do
  line="${line#"${line%%[![:space:]]*}"}"
  [[ -z "$line" || "$line" == \#* ]] && continue
  n=$((n + 1))
done < "$list"
((n > 0)) || die "LIST=$list has no bag (only blank and # lines)"

# Before anything is submitted: the CLI reads the list and the model flags the tasks will
# get, and its count of bags must be ours. --task N (one past the last bag) makes it stop
# there, having written nothing.
model=()
read -r -d '' -a model <<< "${MODEL_FLAGS:-}" || true
if check=$("$bin" diagnose-many --list "$list" --task "$n" --results "$results" \
  ${model[@]+"${model[@]}"} "$@" 2>&1 > /dev/null); then
  die "the CLI accepted --task $n for a list of $n bags: it reads the list otherwise than this script ($check)"
fi
if [[ "$check" != *"the list has $n bags"* ]]; then
  die "$bin diagnose-many refused the list or the model flags, nothing submitted: $check"
fi

study_json="${STUDY_JSON:-$out.json}"
case "$study_json" in
  "$out"/*) die "STUDY_JSON=$study_json is inside OUT=$out, which the reduction replaces whole: put it beside" ;;
esac
logs="${LOGS:-$results/logs}"
if [[ -d "$results" ]]; then
  stale=("$results"/*.json)
  [[ -e "${stale[0]}" ]] && die "RESULTS=$results holds ${#stale[@]} result files already: they would be reduced into this study; give a new or empty directory"
fi
mkdir -p "$results" "$logs"

extra=()
read -r -d '' -a extra <<< "${DBW_SBATCH_ARGS:-}" || true
range="0-$((n - 1))"
if [[ -n "${ARRAY_MAX_RUNNING:-}" ]]; then
  [[ "$ARRAY_MAX_RUNNING" =~ ^[1-9][0-9]*$ ]] || die "ARRAY_MAX_RUNNING=$ARRAY_MAX_RUNNING: not a positive number"
  range="$range%$ARRAY_MAX_RUNNING"
fi

export LIST="$list" RESULTS="$results"
[[ -n "${DBW_BIN:-}" ]] && export DBW_BIN
if ! array_out=$(sbatch --parsable --array="$range" --output="$logs/diagnose-%A_%a.out" \
  ${extra[@]+"${extra[@]}"} "$here/diagnose-array.sbatch" "$@"); then
  die "sbatch of the array failed (see its error above), nothing submitted"
fi
array_id="${array_out%%;*}"
[[ "$array_id" =~ ^[0-9]+$ ]] || die "sbatch --parsable printed \`$array_out\`, not a job id"

export OUT="$out" STUDY_JSON="$study_json" EXPECTED="$n"
if ! reduce_out=$(sbatch --parsable --dependency="afterany:$array_id" \
  --output="$logs/reduce-%j.out" ${extra[@]+"${extra[@]}"} "$here/reduce.sbatch"); then
  die "sbatch of the reduction failed (see its error above); the array job $array_id is queued: scancel $array_id, or submit the reduction yourself (scripts/slurm/reduce.sbatch)"
fi
reduce_id="${reduce_out%%;*}"
[[ "$reduce_id" =~ ^[0-9]+$ ]] || die "sbatch --parsable printed \`$reduce_out\`, not a job id (the array job $array_id is queued)"

echo "submit-study.sh: $n bags of $list: array job $array_id (tasks $range), reduction job $reduce_id after it; the study: $study_json and $out/; logs: $logs/" >&2
echo "array_job=$array_id"
echo "reduce_job=$reduce_id"

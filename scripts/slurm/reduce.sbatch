#!/bin/bash
# The reduction of a diagnose-many study whose bags a job array diagnosed
# (scripts/slurm/diagnose-array.sbatch): submit it with --dependency=afterany:<array job id>
# so that it runs once every task has ended, failed ones included.
#
# It runs
#   $DBW_BIN diagnose-many --from-results "$RESULTS" --json --out "$OUT" > "$STUDY_JSON"
# The study JSON (STUDY_JSON) is byte for byte what the in-process
# `diagnose-many --list LIST --json [the same model flags]` prints; OUT gets study.json
# (the same study, indented), study.txt, effects-by-bag.svg and bags/NAME/diagnosis.json.
# A bag whose task wrote its error is in the study's `failed`. A task that wrote nothing
# (killed at its time or memory limit, a node lost) leaves no trace in the study: with
# EXPECTED set, the job names the missing task ids and exits 3 after writing the study.
#
# Inputs, as environment variables (sbatch passes the submitter's environment by default):
#   RESULTS     the directory the array's tasks wrote their NNNNN-NAME.json into
#   OUT         the study directory to write (replaced whole if it exists)
#   STUDY_JSON  optional: the file for the --json output [$OUT.json]
#   EXPECTED    optional: the number of bags in the list (the array's size), to check that
#               every task 0..EXPECTED-1 wrote its result
#   DBW_BIN     optional: the damp-by-wire binary [damp-by-wire on PATH]
# Relative paths are read from the job's working directory (where sbatch was run).
#
# On a cluster (scripts/slurm/submit-study.sh does this):
#   export RESULTS=build/results OUT=build/study EXPECTED=N
#   sbatch --dependency=afterany:<array job id> --output='build/results/logs/reduce-%j.out' scripts/slurm/reduce.sbatch
#SBATCH --job-name=dbw-reduce
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1

set -euo pipefail

die() { echo "reduce.sbatch: $*" >&2; exit 2; }

[[ -n "${RESULTS:-}" ]] || die "RESULTS is not set: the directory the array's tasks wrote into (see the top of this script)"
[[ -n "${OUT:-}" ]] || die "OUT is not set: the study directory to write (see the top of this script)"
[[ -d "$RESULTS" ]] || die "RESULTS=$RESULTS: no such directory (working directory $PWD)"
out="${OUT%/}"
study_json="${STUDY_JSON:-$out.json}"
case "$study_json" in
  "$out"/*) die "STUDY_JSON=$study_json is inside OUT=$OUT, which the reduction replaces whole: put it beside" ;;
esac
bin="${DBW_BIN:-damp-by-wire}"
command -v "$bin" > /dev/null || die "DBW_BIN=$bin: not found on this node (PATH=$PATH): set DBW_BIN to the binary's path"

echo "reduce.sbatch: job ${SLURM_JOB_ID:-?} on $(hostname -s): $bin diagnose-many --from-results $RESULTS --json --out $OUT > $study_json" >&2
# Written under a temporary name and renamed: a reader never sees half a study.
tmp="$study_json.partial-$$"
if ! "$bin" diagnose-many --from-results "$RESULTS" --json --out "$out" > "$tmp"; then
  rm -f "$tmp"
  die "diagnose-many --from-results $RESULTS failed"
fi
mv -f "$tmp" "$study_json"
echo "reduce.sbatch: study written: $study_json and $OUT/" >&2

if [[ -n "${EXPECTED:-}" ]]; then
  [[ "$EXPECTED" =~ ^[0-9]+$ ]] || die "EXPECTED=$EXPECTED: not a number of bags"
  missing=()
  for ((i = 0; i < EXPECTED; i++)); do
    printf -v prefix '%05d' "$i"
    found=no
    for f in "$RESULTS/$prefix"-*.json; do
      [[ -e "$f" ]] && found=yes && break
    done
    [[ "$found" = yes ]] || missing+=("$i")
  done
  if ((${#missing[@]} > 0)); then
    echo "reduce.sbatch: ${#missing[@]} of $EXPECTED tasks wrote no result (task ids: ${missing[*]}): those bags are not in the study, not even in its \`failed\`; see their task logs" >&2
    exit 3
  fi
fi

#!/bin/bash
# The reduction of a job array of scripts/slurm/array-task.sbatch: submit it with
# --dependency=afterany:<array job id>, so that it runs once every task has ended.
#
# It runs
#   $DBW_BIN $COMMAND --from-results "$RESULTS" --json > "$OUT"
# and writes the table beside it (OUT with .txt for .json). For diagnose-benchmark the JSON
# is the in-process `diagnose-benchmark $FLAGS --json`'s, for table2 the in-process
# `table2 $FLAGS --json`'s, in every figure but the wall times: no wall time spans an array,
# so the reduced one is the sum of the tasks'. Results that are not every run (or cell) of
# one computation, once each, are refused with what is missing or mixed, and nothing is
# written (exit 2).
#
# Inputs, as environment variables:
#   COMMAND  diagnose-benchmark or table2
#   RESULTS  the directory the array's tasks wrote into
#   OUT      the JSON file to write (the table beside it: OUT with .txt for .json)
#   DBW_BIN  optional: the damp-by-wire binary [damp-by-wire on PATH]
#SBATCH --job-name=dbw-array-reduce
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1

set -euo pipefail

die() { echo "array-reduce.sbatch: $*" >&2; exit 2; }

case "${COMMAND:-}" in
  diagnose-benchmark|table2) ;;
  *) die "COMMAND=${COMMAND:-}: expected diagnose-benchmark or table2 (see the top of this script)" ;;
esac
[[ -n "${RESULTS:-}" ]] || die "RESULTS is not set: the directory the array's tasks wrote into (see the top of this script)"
[[ -n "${OUT:-}" ]] || die "OUT is not set: the JSON file to write (see the top of this script)"
[[ -d "$RESULTS" ]] || die "RESULTS=$RESULTS: no such directory (working directory $PWD)"
bin="${DBW_BIN:-damp-by-wire}"
command -v "$bin" > /dev/null || die "DBW_BIN=$bin: not found on this node (PATH=$PATH): set DBW_BIN to the binary's path"
text="${OUT%.json}.txt"
[[ "$text" != "$OUT" ]] || text="$OUT.txt"

echo "array-reduce.sbatch: job ${SLURM_JOB_ID:-?} on $(hostname -s): $bin $COMMAND --from-results $RESULTS --json > $OUT" >&2
# Written under temporary names and renamed: a reader never sees half a result.
if ! "$bin" "$COMMAND" --from-results "$RESULTS" --json > "$OUT.partial-$$" \
  || ! "$bin" "$COMMAND" --from-results "$RESULTS" > "$text.partial-$$"; then
  rm -f "$OUT.partial-$$" "$text.partial-$$"
  die "$COMMAND --from-results $RESULTS failed (its error above)"
fi
mv -f "$OUT.partial-$$" "$OUT"
mv -f "$text.partial-$$" "$text"
echo "array-reduce.sbatch: written: $OUT and $text" >&2

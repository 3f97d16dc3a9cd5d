#!/bin/bash
# The scoring of a diagnose-benchmark whose runs a job array made
# (scripts/slurm/benchmark-array.sbatch): submit it with --dependency=afterany:<array job
# id>, so that it runs once every task has ended.
#
# It runs
#   $DBW_BIN diagnose-benchmark --from-results "$RESULTS" --json > "$OUT"
# and the table beside it, in OUT with .txt for .json. The JSON is the in-process
# `diagnose-benchmark $BENCH_FLAGS --json`'s, every figure but the wall times (no wall time
# spans the tasks: the benchmark's is the sum of its runs' diagnoses). Results that are not
# every run of one benchmark, once each, are refused with what is missing or mixed, and
# nothing is written (exit 2).
#
# Inputs, as environment variables:
#   RESULTS  the directory the array's tasks wrote their run-NNNNN.json into
#   OUT      the scores' JSON file to write (OUT.txt, or OUT with .txt for .json, the table)
#   DBW_BIN  optional: the damp-by-wire binary [damp-by-wire on PATH]
#SBATCH --job-name=dbw-benchmark-reduce
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1

set -euo pipefail

die() { echo "benchmark-reduce.sbatch: $*" >&2; exit 2; }

[[ -n "${RESULTS:-}" ]] || die "RESULTS is not set: the directory the array's tasks wrote into (see the top of this script)"
[[ -n "${OUT:-}" ]] || die "OUT is not set: the scores' JSON file to write (see the top of this script)"
[[ -d "$RESULTS" ]] || die "RESULTS=$RESULTS: no such directory (working directory $PWD)"
bin="${DBW_BIN:-damp-by-wire}"
command -v "$bin" > /dev/null || die "DBW_BIN=$bin: not found on this node (PATH=$PATH): set DBW_BIN to the binary's path"
text="${OUT%.json}.txt"
[[ "$text" != "$OUT" ]] || text="$OUT.txt"

echo "benchmark-reduce.sbatch: job ${SLURM_JOB_ID:-?} on $(hostname -s): $bin diagnose-benchmark --from-results $RESULTS --json > $OUT" >&2
# Written under temporary names and renamed: a reader never sees half a result.
if ! "$bin" diagnose-benchmark --from-results "$RESULTS" --json > "$OUT.partial-$$" \
  || ! "$bin" diagnose-benchmark --from-results "$RESULTS" > "$text.partial-$$"; then
  rm -f "$OUT.partial-$$" "$text.partial-$$"
  die "diagnose-benchmark --from-results $RESULTS failed (its error above)"
fi
mv -f "$OUT.partial-$$" "$OUT"
mv -f "$text.partial-$$" "$text"
echo "benchmark-reduce.sbatch: scores written: $OUT and $text" >&2

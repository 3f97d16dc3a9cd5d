#!/usr/bin/env bash
# Throughput of the commands that spread work over the cores, measured in one run (a
# benchmark, not a test): each is run on one thread, then on one thread per core, and the
# ratio of their rates printed (issue 22's target on 2 cores: >= 1.8). The results must be
# the same: the thread count changes the time, never the result (byte for byte for
# diagnose-many; for the benchmark and Table 2 all but their wall-time fields).
#   scripts/bench-many.sh [--bags N] [--duration-s S] [--runs R] [--run-duration-s S]
#                         [--table2] [--bin PATH] [--out DIR]
# diagnose-many: N bags (default 6) of S s (default 30) made with one hidden effect
# (mount_compliance 2e5 N/m), seeds 1..N, each bag's diagnosis on one thread.
# diagnose-benchmark, with --runs R (default 0: not run): R runs of --run-duration-s
# (default 10) from seed 1, one run per thread.
# table2, with --table2: the 12 cells on short runs (1 seed, 4 s), one cell per thread.
# Outputs in DIR (default build/bench-many/). Default binary: the setup's target/debug build.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bags=6 duration=30 runs=0 run_duration=10 table2=no bin="$ROOT/target/debug/damp-by-wire" out="$ROOT/build/bench-many"
while [ $# -gt 0 ]; do
  case "$1" in
    --bags) bags="$2"; shift 2 ;;
    --duration-s) duration="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --run-duration-s) run_duration="$2"; shift 2 ;;
    --table2) table2=yes; shift ;;
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    *) echo "bench-many.sh: unknown argument $1 (--bags N, --duration-s S, --runs R, --run-duration-s S, --table2, --bin PATH, --out DIR)" >&2; exit 2 ;;
  esac
done
[ -x "$bin" ] || { echo "bench-many.sh: no binary at $bin (run scripts/setup.sh)" >&2; exit 2; }
rm -rf "$out"; mkdir -p "$out"
: >"$out/bags.txt"
for seed in $(seq 1 "$bags"); do
  "$bin" make-measured --effect mount_compliance:stiffness_n_per_m=2e5 --duration-s "$duration" \
    --seed "$seed" --out "$out/bag$seed" >/dev/null
  echo "bag$seed" >>"$out/bags.txt"
done
cores=$(nproc)
rate() { # threads -> bags per minute (and the study in $out/study-THREADS.json)
  local start end
  start=$(date +%s.%N)
  "$bin" diagnose-many --list "$out/bags.txt" --threads "$1" --threads-per-bag 1 --json >"$out/study-$1.json" 2>"$out/study-$1.log"
  end=$(date +%s.%N)
  awk -v n="$bags" -v a="$start" -v b="$end" 'BEGIN { printf "%.3f %.1f\n", 60 * n / (b - a), b - a }'
}
read -r one one_s < <(rate 1)
read -r all all_s < <(rate "$cores")
cmp -s "$out/study-1.json" "$out/study-$cores.json" || { echo "bench-many.sh: the studies on 1 and $cores threads differ" >&2; exit 1; }
echo "diagnose-many, $bags bags of $duration s: 1 thread ${one_s} s (${one} bags/min), $cores threads ${all_s} s (${all} bags/min)"
awk -v a="$one" -v b="$all" -v c="$cores" 'BEGIN { printf "rate on %d threads / rate on 1: %.2f (the studies byte-identical)\n", c, b / a }'

# The same for a JSON whose wall times alone may differ: both runs' output with them left
# out must be equal.
same_but_walls() {
  python3 - "$1" "$2" <<'PY'
import json, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in ("wall_s", "median_wall_s")}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
a, b = (strip(json.load(open(f))) for f in sys.argv[1:3])
sys.exit(0 if a == b else 1)
PY
}
timed() { # name threads command... -> "rate seconds" (units of work per minute), JSON in $out/NAME-THREADS.json
  local name="$1" threads="$2" units="$3" start end
  shift 3
  start=$(date +%s.%N)
  "$@" --threads "$threads" --json >"$out/$name-$threads.json" 2>"$out/$name-$threads.log"
  end=$(date +%s.%N)
  awk -v n="$units" -v a="$start" -v b="$end" 'BEGIN { printf "%.3f %.1f\n", 60 * n / (b - a), b - a }'
}
if [ "$runs" -gt 0 ]; then
  bench=("$bin" diagnose-benchmark --runs "$runs" --seed 1 --duration-s "$run_duration")
  read -r one one_s < <(timed benchmark 1 "$runs" "${bench[@]}")
  read -r all all_s < <(timed benchmark "$cores" "$runs" "${bench[@]}")
  same_but_walls "$out/benchmark-1.json" "$out/benchmark-$cores.json" || { echo "bench-many.sh: the benchmarks on 1 and $cores threads differ" >&2; exit 1; }
  echo "diagnose-benchmark, $runs runs of $run_duration s: 1 thread ${one_s} s (${one} runs/min), $cores threads ${all_s} s (${all} runs/min)"
  awk -v a="$one" -v b="$all" -v c="$cores" 'BEGIN { printf "rate on %d threads / rate on 1: %.2f (the results equal but for wall times)\n", c, b / a }'
fi
if [ "$table2" = yes ]; then
  table=("$bin" table2 --seeds 1 --train-seeds 1 --train-duration-s 4 --duration-s 4)
  read -r one one_s < <(timed table2 1 12 "${table[@]}")
  read -r all all_s < <(timed table2 "$cores" 12 "${table[@]}")
  same_but_walls "$out/table2-1.json" "$out/table2-$cores.json" || { echo "bench-many.sh: the tables on 1 and $cores threads differ" >&2; exit 1; }
  echo "table2, 12 cells on short runs: 1 thread ${one_s} s (${one} cells/min), $cores threads ${all_s} s (${all} cells/min)"
  awk -v a="$one" -v b="$all" -v c="$cores" 'BEGIN { printf "rate on %d threads / rate on 1: %.2f (the results equal but for wall times)\n", c, b / a }'
fi

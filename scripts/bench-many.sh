#!/usr/bin/env bash
# Throughput of diagnose-many, measured in one run (a benchmark, not a test): the same
# study of N bags diagnosed on one core (one bag at a time, one thread each), then one bag
# per core at once (one thread each), and the ratio of their bag rates (issue 22's target on
# 2 cores: >= 1.8). The two studies must be byte-identical: the thread count changes the
# time, never the result.
#   scripts/bench-many.sh [--bags N] [--duration-s S] [--bin PATH] [--out DIR]
# Bags: make-measured with one hidden effect (mount_compliance 2e5 N/m), seeds 1..N, into
# DIR (default build/bench-many/). Default binary: the setup's target/debug build.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bags=6 duration=30 bin="$ROOT/target/debug/damp-by-wire" out="$ROOT/build/bench-many"
while [ $# -gt 0 ]; do
  case "$1" in
    --bags) bags="$2"; shift 2 ;;
    --duration-s) duration="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    *) echo "bench-many.sh: unknown argument $1 (--bags N, --duration-s S, --bin PATH, --out DIR)" >&2; exit 2 ;;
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

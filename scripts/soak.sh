#!/usr/bin/env bash
# The soak (a benchmark, not a test): one long graph run with the recorder, checked for
# what a long run breaks.
#   - every message is in the bag: each recorded topic holds one message per step (the
#     clock, road, car state, command and damper state; in real time there is no /clock);
#   - the resident memory of every node (and the recorder) sampled every --sample-s
#     seconds from /proc/PID/status: flat after the warm-up (the first --warmup-s
#     seconds), judged as the growth from the end of the warm-up to the last tenth of the
#     run: at most 5 % and at most 8 MiB per process;
#   - the launcher exits 0 and the indices are finite.
# Usage: scripts/soak.sh [--duration-s 3600] [--mode lockstep|realtime] [--domain-id 70]
#                        [--sample-s 10] [--warmup-s 120] [--bin-dir DIR] [--out DIR]
# Default: an hour of simulated time in lockstep with the release build (about 40 min
# here); the figures are printed and written to OUT/summary.json (default build/soak).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
duration=3600 mode=lockstep domain=70 sample=10 warmup=120 bin="" out="$ROOT/build/soak"
while [ $# -gt 0 ]; do
  case "$1" in
    --duration-s) duration="$2"; shift 2 ;;
    --mode) mode="$2"; shift 2 ;;
    --domain-id) domain="$2"; shift 2 ;;
    --sample-s) sample="$2"; shift 2 ;;
    --warmup-s) warmup="$2"; shift 2 ;;
    --bin-dir) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "soak.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ -z "$bin" ]; then
  cargo build --release --workspace --locked -q
  bin="$ROOT/target/release"
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
rm -rf "$out"; mkdir -p "$out"
run="$out/run" bag="$out/bag" rss="$out/rss.csv"

launch-scripts/sim.sh --bin-dir "$bin" --mode "$mode" --duration-s "$duration" \
  --domain-id "$domain" --run-dir "$run" --record "$bag" --json >"$out/indices.json" 2>"$out/sim.err" &
launcher=$!
# The launcher is killed by its own pid on any exit of this script (it tears its nodes
# down by theirs).
trap 'kill "$launcher" 2>/dev/null || true' EXIT

echo "t_s,node,pid,rss_kib" >"$rss"
t0=$(date +%s)
while kill -0 "$launcher" 2>/dev/null; do
  now=$(( $(date +%s) - t0 ))
  if [ -f "$run/pids" ]; then
    while read -r node pid; do
      kib=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
      [ -n "$kib" ] && echo "$now,$node,$pid,$kib" >>"$rss"
    done <"$run/pids"
  fi
  sleep "$sample"
done
rc=0; wait "$launcher" || rc=$?
trap - EXIT
"$bin/damp-by-wire" bag-info "$bag" --json >"$out/bag-info.json"

python3 - "$out" "$rc" "$duration" "$mode" "$warmup" <<'PY'
import csv, json, math, sys
from collections import defaultdict
out, rc, duration, mode, warmup = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4], float(sys.argv[5])
indices = json.load(open(f"{out}/indices.json")) if rc == 0 else {}
info = json.load(open(f"{out}/bag-info.json"))
counts = {t["name"]: t["count"] for t in info["topics"]}
steps = indices.get("steps", 0)
# One message per step on every topic; real time publishes no /clock (the wall clock is
# the clock).
expected = {t: (0 if (t.endswith("/clock") and mode == "realtime") else steps) for t in counts}
complete = steps > 0 and all(counts[t] == expected[t] for t in counts)
samples = defaultdict(list)
for row in csv.DictReader(open(f"{out}/rss.csv")):
    samples[row["node"]].append((float(row["t_s"]), int(row["rss_kib"])))
growth, flat = {}, True
for node, s in sorted(samples.items()):
    end = s[-1][0]
    after = [kib for t, kib in s if t >= warmup] or [s[-1][1]]
    tail = [kib for t, kib in s if t >= 0.9 * end] or [s[-1][1]]
    start, last = after[0], sum(tail) / len(tail)
    g = last - start
    ok = g <= max(0.05 * start, 0) and g <= 8 * 1024
    flat = flat and ok
    growth[node] = {"after_warmup_kib": start, "last_tenth_mean_kib": last,
                    "growth_kib": g, "peak_kib": max(k for _, k in s), "flat": ok, "samples": len(s)}
finite = rc == 0 and all(math.isfinite(indices.get(k, float("nan")))
                         for k in ("comfort_ms2", "road_holding_mm"))
summary = {"mode": mode, "duration_s": duration, "launcher_exit": rc, "steps": steps,
           "bag_counts": counts, "bag_complete": complete,
           "rss": growth, "rss_flat": flat, "indices_finite": finite,
           "comfort_ms2": indices.get("comfort_ms2")}
json.dump(summary, open(f"{out}/summary.json", "w"), indent=1)
print(f"soak: {mode}, {duration:.0f} s simulated, launcher exit {rc}, {steps} steps")
print(f"bag: {counts}; every message recorded: {complete}")
for node, g in growth.items():
    print(f"  {node:<16} RSS after warm-up {g['after_warmup_kib']/1024:7.1f} MiB, last tenth "
          f"{g['last_tenth_mean_kib']/1024:7.1f} MiB (growth {g['growth_kib']/1024:+.2f} MiB), "
          f"peak {g['peak_kib']/1024:.1f} MiB over {g['samples']} samples: {'flat' if g['flat'] else 'GROWS'}")
ok = rc == 0 and finite and flat and complete
print("soak:", "passed" if ok else "FAILED")
sys.exit(0 if ok else 1)
PY

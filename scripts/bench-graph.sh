#!/usr/bin/env bash
# Speed of the ROS 2 graph, measured in one run (a benchmark, not a test):
#   1. a bare ros2-client ping-pong round trip between two processes (pingpong), and a
#      three-hop relay chain (the shape of one lockstep step);
#   2. the lockstep graph's steps per second (default scenario), and its ratio to the
#      round trip: how many round trips one step costs;
#   3. the same run with the recorder: messages recorded per second, and a check that
#      every message is in the bag;
#   4. the recorder's write path against the mcap crate writing the same messages directly;
#   5. the real-time mode's loop latency (car state -> command -> force back at the plant).
# Uses the release build (cargo build --release --workspace). Domain ids 60-64.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
BIN="$ROOT/target/release"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
cargo build --release --workspace --locked -q
out="$ROOT/build/bench-graph"
rm -rf "$out"; mkdir -p "$out"
P=(--ros-args --params-file params/simulation.yaml --params-file params/graph.yaml)
json() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$@"; }

echo "== ping-pong (3000 round trips)"
ROS_DOMAIN_ID=60 "$BIN/pingpong" pong "${P[@]}" & pong=$!
ROS_DOMAIN_ID=60 "$BIN/pingpong" ping --count 3000 "${P[@]}" >"$out/pingpong.json"
wait "$pong"
echo "== three-hop relay chain (3000 trips)"
ROS_DOMAIN_ID=61 "$BIN/pingpong" relay --stage 1 "${P[@]}" & r1=$!
ROS_DOMAIN_ID=61 "$BIN/pingpong" relay --stage 2 "${P[@]}" & r2=$!
ROS_DOMAIN_ID=61 "$BIN/pingpong" ping --count 3000 "${P[@]}" >"$out/chain.json"
wait "$r1" "$r2"

echo "== lockstep graph, default scenario, 30 s simulated"
launch-scripts/sim.sh --bin-dir "$BIN" --duration-s 30 --domain-id 62 --run-dir "$out/lockstep" --json >"$out/lockstep.json" 2>/dev/null
step_us=$(sed -n 's/.*finished [0-9]* steps in .* (\([0-9]*\) steps\/s, \([0-9.]*\) us per step).*/\2/p' "$out/lockstep/quarter_car.log")
steps_s=$(sed -n 's/.*finished [0-9]* steps in .* (\([0-9]*\) steps\/s, \([0-9.]*\) us per step).*/\1/p' "$out/lockstep/quarter_car.log")

echo "== lockstep graph with the recorder, 30 s simulated"
t0=$(date +%s.%N)
launch-scripts/sim.sh --bin-dir "$BIN" --duration-s 30 --domain-id 63 --run-dir "$out/recorded" --record "$out/bag" --json >"$out/recorded.json" 2>/dev/null
t1=$(date +%s.%N)
rec_steps_s=$(sed -n 's/.*finished [0-9]* steps in .* (\([0-9]*\) steps\/s.*/\1/p' "$out/recorded/quarter_car.log")
"$BIN/damp-by-wire" bag-info "$out/bag" --json >"$out/bag-info.json"

echo "== recorder write path against the mcap crate"
"$BIN/bench_recorder" 300000 >"$out/bench_recorder.json"

echo "== real time, 10 s"
launch-scripts/sim.sh --bin-dir "$BIN" --duration-s 10 --mode realtime --domain-id 64 --run-dir "$out/realtime" >/dev/null 2>&1

python3 - "$out" "$step_us" "$steps_s" "$rec_steps_s" "$t0" "$t1" <<'PY'
import json, sys
out, step_us, steps_s, rec_steps_s, t0, t1 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
pp = json.load(open(f"{out}/pingpong.json"))
ch = json.load(open(f"{out}/chain.json"))
info = json.load(open(f"{out}/bag-info.json"))
br = json.load(open(f"{out}/bench_recorder.json"))
lat = json.load(open(f"{out}/realtime/latency.json"))
rtt = pp["median_s"] * 1e6
counts = {t["name"]: t["count"] for t in info["topics"]}
steps = 30000
lossless = all(c == steps for c in counts.values())
rows = [
    ("ping-pong round trip, median", f"{rtt:.1f} us"),
    ("three-hop relay chain, median", f"{ch['median_s']*1e6:.1f} us ({ch['median_s']*1e6/rtt:.2f} round trips)"),
    ("lockstep step (default scenario)", f"{step_us:.1f} us, {steps_s:.0f} steps/s"),
    ("one lockstep step in round trips", f"{step_us/rtt:.2f} (target <= 1.5)"),
    ("lockstep with the recorder", f"{rec_steps_s:.0f} steps/s, {5*steps/(t1-t0):.0f} messages/s over the whole run incl. start-up"),
    ("bag complete", f"{lossless}: {counts}"),
    ("recorder write path", f"{br['recorder_msgs_per_s']:.0f} msg/s, {br['recorder_mb_per_s']:.1f} MB/s"),
    ("mcap crate direct", f"{br['direct_msgs_per_s']:.0f} msg/s, {br['direct_mb_per_s']:.1f} MB/s"),
    ("recorder / direct", f"{br['ratio_recorder_to_direct']:.2f} (target >= 0.5)"),
    ("real-time loop latency", f"median {lat['median_s']*1e6:.0f} us, p99 {lat['p99_s']*1e6:.0f} us over {lat['samples']} samples"),
]
for k, v in rows:
    print(f"{k:<36} {v}")
json.dump({"rtt_us": rtt, "chain_us": ch["median_s"]*1e6, "step_us": step_us, "steps_per_s": steps_s,
           "step_in_round_trips": step_us/rtt, "recorded_steps_per_s": rec_steps_s, "bag_complete": lossless,
           "recorder": br, "realtime_latency": lat}, open(f"{out}/summary.json", "w"), indent=1)
PY

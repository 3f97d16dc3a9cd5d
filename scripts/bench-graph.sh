#!/usr/bin/env bash
# Speed of the ROS 2 graph, measured in one run (a benchmark, not a test):
#   1. a bare ros2-client ping-pong round trip between two processes (pingpong), and a
#      three-hop relay chain (the shape of one lockstep step);
#   2. the lockstep graph's steps per second (default scenario), and its ratio to the
#      round trip: how many round trips one step costs; then where a step's time goes
#      (scripts/step-breakdown.py on a traced run: every hop, publish and computation)
#      and each process's CPU time per step;
#   2b. the same with simulation.command_delay_steps:=1 (the controller's command acts
#      from the next step, off the critical path), checked bit-identical to simulate;
#   3. the same run with the recorder: messages recorded per second, a check that every
#      message is in the bag, and its breakdown and CPU beside the run without;
#   4. the recorder's write path against the mcap crate writing the same messages directly;
#   5. the real-time mode's loop latency (car state -> command -> force back at the plant),
#      the timer ticks its plant skipped, and its p99 against 100 ms;
#   6. how soon the launcher reacts to a failure: a node SIGKILLed (the launcher's exit), a
#      node SIGSTOPped with graph.step_timeout_s:=3 (its root cause line), SIGINT to the
#      launcher (its exit).
# The tests (tests/) assert what a run does on any machine, never how fast: these are the
# figures of speed, and README's "Figures measured here" states them.
# Uses the release build (cargo build --release --workspace). Domain ids 56-69.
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

# A traced run (5000 steps in the middle stamped by every node) with each process's CPU.
traced() {
  local name="$1" domain="$2"; shift 2
  launch-scripts/sim.sh --bin-dir "$BIN" --duration-s 30 --domain-id "$domain" --run-dir "$out/$name" \
    --set graph.trace_steps:=5000 --json "$@" >"$out/$name.json" 2>/dev/null &
  local launcher=$!
  python3 scripts/cpu-of-run.py "$out/$name" "$launcher" 30000 "$out/$name.cpu.json"
  wait "$launcher"
}
echo "== where the time goes: a traced lockstep run"
traced traced 65
python3 scripts/step-breakdown.py "$out/traced" --cpu "$out/traced.cpu.json" --json "$out/traced.breakdown.json" | tee "$out/traced.breakdown.txt"

echo "== lockstep with the command applied from the next step (simulation.command_delay_steps:=1)"
launch-scripts/sim.sh --bin-dir "$BIN" --duration-s 30 --domain-id 66 --run-dir "$out/delayed" \
  --set simulation.command_delay_steps:=1 --json >"$out/delayed.json" 2>/dev/null
"$BIN/damp-by-wire" simulate --duration-s 30 --set simulation.command_delay_steps:=1 --json >"$out/delayed-in-process.json"
delayed_steps_s=$(sed -n 's/.*finished [0-9]* steps in .* (\([0-9]*\) steps\/s.*/\1/p' "$out/delayed/quarter_car.log")
delayed_step_us=$(sed -n 's/.*finished [0-9]* steps in .* (\([0-9]*\) steps\/s, \([0-9.]*\) us per step).*/\2/p' "$out/delayed/quarter_car.log")
traced delayed-traced 67 --set simulation.command_delay_steps:=1
python3 scripts/step-breakdown.py "$out/delayed-traced" --delay-steps 1 --cpu "$out/delayed-traced.cpu.json" --json "$out/delayed-traced.breakdown.json" | tee "$out/delayed-traced.breakdown.txt"

echo "== and with /clock every 10 steps (graph.clock_period_steps:=10): one message less per step"
FAST=(--set simulation.command_delay_steps:=1 --set graph.clock_period_steps:=10)
launch-scripts/sim.sh --bin-dir "$BIN" --duration-s 30 --domain-id 69 --run-dir "$out/fast" "${FAST[@]}" --json >"$out/fast.json" 2>/dev/null
fast_step_us=$(sed -n 's/.*finished [0-9]* steps in .* (\([0-9]*\) steps\/s, \([0-9.]*\) us per step).*/\2/p' "$out/fast/quarter_car.log")
traced fast-traced 59 "${FAST[@]}"
python3 scripts/step-breakdown.py "$out/fast-traced" --delay-steps 1 --cpu "$out/fast-traced.cpu.json" --json "$out/fast-traced.breakdown.json" | tee "$out/fast-traced.breakdown.txt"

echo "== lockstep graph with the recorder, 30 s simulated"
t0=$(date +%s.%N)
launch-scripts/sim.sh --bin-dir "$BIN" --duration-s 30 --domain-id 63 --run-dir "$out/recorded" --record "$out/bag" --json >"$out/recorded.json" 2>/dev/null
t1=$(date +%s.%N)
rec_steps_s=$(sed -n 's/.*finished [0-9]* steps in .* (\([0-9]*\) steps\/s.*/\1/p' "$out/recorded/quarter_car.log")
"$BIN/damp-by-wire" bag-info "$out/bag" --json >"$out/bag-info.json"
echo "== where the recorder's cost goes: a traced lockstep run with the recorder"
traced recorded-traced 68 --record "$out/bag-traced"
python3 scripts/step-breakdown.py "$out/recorded-traced" --cpu "$out/recorded-traced.cpu.json" --json "$out/recorded-traced.breakdown.json" | tee "$out/recorded-traced.breakdown.txt"

echo "== recorder write path against the mcap crate"
"$BIN/bench_recorder" 300000 >"$out/bench_recorder.json"

echo "== real time, 10 s (and the CPU time of each process)"
launch-scripts/sim.sh --bin-dir "$BIN" --duration-s 10 --mode realtime --domain-id 64 --run-dir "$out/realtime" >/dev/null 2>&1 &
realtime=$!
python3 scripts/cpu-of-run.py "$out/realtime" "$realtime" 10000 "$out/realtime.cpu.json"
wait "$realtime"

echo "== how soon the launcher reacts to a failure (lockstep runs of 120 s, stopped early)"
python3 - "$BIN" "$out" <<'PY'
import json, os, signal, subprocess, sys, time
from pathlib import Path

bin_dir, out = sys.argv[1], Path(sys.argv[2])


def text(path: Path) -> str:
    return path.read_text(errors="replace") if path.exists() else ""


def measure(name: str, domain: int, extra: list[str], act) -> float:
    """Starts a 120 s lockstep run, waits until it steps, then `act(launcher, pids, run)`
    returns the moment of the reaction; the seconds from the act to it."""
    run = out / name
    err = out / f"{name}.stderr"
    launcher = subprocess.Popen(
        ["launch-scripts/sim.sh", "--bin-dir", bin_dir, "--duration-s", "120", "--domain-id", str(domain),
         "--run-dir", str(run), *extra],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=open(err, "wb"), start_new_session=True)
    pids: dict[str, int] = {}
    try:
        while "graph matched" not in text(run / "quarter_car.log"):
            if launcher.poll() is not None:
                raise SystemExit(f"{name}: the graph did not come up; see {err}")
            time.sleep(0.02)
        time.sleep(1.0)
        pids = {n: int(p) for n, p in (line.split() for line in text(run / "pids").splitlines())}
        t0 = time.monotonic()
        return act(launcher, pids, err) - t0
    finally:
        for pid in pids.values():  # a node left stopped is continued, then ended by its pid
            try:
                os.kill(pid, signal.SIGCONT)
            except ProcessLookupError:
                pass
        if launcher.poll() is None:
            launcher.terminate()
        launcher.wait(30)
        for pid in pids.values():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def killed(launcher, pids, err):
    os.kill(pids["damper"], signal.SIGKILL)
    launcher.wait(300)
    return time.monotonic()


def stopped(launcher, pids, err):
    os.kill(pids["damper"], signal.SIGSTOP)
    while "root cause:" not in text(err):
        if launcher.poll() is not None:
            break
        time.sleep(0.01)
    return time.monotonic()


def interrupted(launcher, pids, err):
    os.kill(launcher.pid, signal.SIGINT)
    launcher.wait(300)
    return time.monotonic()


figures = {
    "damper_sigkill_to_launcher_exit_s": measure("failure-kill", 56, [], killed),
    "damper_sigstop_to_root_cause_s": measure("failure-stop", 57, ["--set", "graph.step_timeout_s:=3"], stopped),
    "sigint_to_launcher_exit_s": measure("failure-sigint", 58, [], interrupted),
}
json.dump(figures, open(out / "failure.json", "w"), indent=1)
PY

python3 - "$out" "$step_us" "$steps_s" "$rec_steps_s" "$t0" "$t1" "$delayed_step_us" "$delayed_steps_s" "$fast_step_us" <<'PY'
import json, sys
out, step_us, steps_s, rec_steps_s, t0, t1 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
delayed_step_us, delayed_steps_s, fast_step_us = float(sys.argv[7]), float(sys.argv[8]), float(sys.argv[9])
graph_f = json.load(open(f"{out}/fast.json"))
graph_d = json.load(open(f"{out}/delayed.json"))
sim_d = json.load(open(f"{out}/delayed-in-process.json"))
keys = ("comfort_ms2", "road_holding_mm", "travel_mm", "power_w", "steps")
delayed_identical = all(graph_d[k] == sim_d[k] for k in keys)
fast_identical = all(graph_f[k] == sim_d[k] for k in keys)
cpu = {name: json.load(open(f"{out}/{name}.cpu.json")) for name in ("traced", "recorded-traced")}
cpu_us = {name: {p: s / c["steps"] * 1e6 for p, s in c["cpu_s"].items()} for name, c in cpu.items()}
pp = json.load(open(f"{out}/pingpong.json"))
ch = json.load(open(f"{out}/chain.json"))
info = json.load(open(f"{out}/bag-info.json"))
br = json.load(open(f"{out}/bench_recorder.json"))
lat = json.load(open(f"{out}/realtime/latency.json"))
failure = json.load(open(f"{out}/failure.json"))
rt_cpu = json.load(open(f"{out}/realtime.cpu.json"))["cpu_s"]
rtt = pp["median_s"] * 1e6
counts = {t["name"]: t["count"] for t in info["topics"]}
steps = 30000
lossless = all(c == steps for c in counts.values())
rows = [
    ("ping-pong round trip, median", f"{rtt:.1f} us"),
    ("three-hop relay chain, median", f"{ch['median_s']*1e6:.1f} us ({ch['median_s']*1e6/rtt:.2f} round trips)"),
    ("lockstep step (default scenario)", f"{step_us:.1f} us, {steps_s:.0f} steps/s"),
    ("one lockstep step in round trips", f"{step_us/rtt:.2f} (target <= 1.5)"),
    ("with command_delay_steps 1", f"{delayed_step_us:.1f} us, {delayed_steps_s:.0f} steps/s, {delayed_step_us/rtt:.2f} round trips; bit-identical to simulate: {delayed_identical}"),
    ("and /clock every 10 steps", f"{fast_step_us:.1f} us, {1e6/fast_step_us:.0f} steps/s, {fast_step_us/rtt:.2f} round trips; bit-identical to simulate: {fast_identical}"),
    ("graph CPU per step (all processes)", f"{sum(cpu_us['traced'].values()):.0f} us on 2 cores: a step takes at least {sum(cpu_us['traced'].values())/2:.0f} us"),
    ("lockstep with the recorder", f"{rec_steps_s:.0f} steps/s, {5*steps/(t1-t0):.0f} messages/s over the whole run incl. start-up"),
    ("recorder's CPU per step", f"{cpu_us['recorded-traced'].get('recorder', float('nan')):.0f} us; the others' grows {sum(v for k, v in cpu_us['recorded-traced'].items() if k != 'recorder') - sum(cpu_us['traced'].values()):+.0f} us"),
    ("bag complete", f"{lossless}: {counts}"),
    ("recorder write path", f"{br['recorder_msgs_per_s']:.0f} msg/s, {br['recorder_mb_per_s']:.1f} MB/s"),
    ("mcap crate direct", f"{br['direct_msgs_per_s']:.0f} msg/s, {br['direct_mb_per_s']:.1f} MB/s"),
    ("recorder / direct", f"{br['ratio_recorder_to_direct']:.2f} (target >= 0.5)"),
    ("real-time loop latency", f"median {lat['median_s']*1e6:.0f} us, p99 {lat['p99_s']*1e6:.0f} us, max {lat['max_s']*1e6:.0f} us over {lat['samples']} samples"),
    ("real-time p99 under 100 ms", f"{lat['p99_s'] < 0.1} (p99 {lat['p99_s']*1e3:.1f} ms)"),
    ("real-time timer ticks skipped", f"{lat['skipped_ticks']} of 10000 steps ({100*lat['skipped_ticks']/10000:.1f} %)"),
    ("real-time graph CPU (10 s run)", f"{sum(rt_cpu.values()):.2f} s = {sum(rt_cpu.values())/10:.2f} cores: " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(rt_cpu.items()))),
    ("damper SIGKILL to the launcher's exit", f"{failure['damper_sigkill_to_launcher_exit_s']:.2f} s"),
    ("damper SIGSTOP to the root cause", f"{failure['damper_sigstop_to_root_cause_s']:.2f} s (step timeout 3 s)"),
    ("SIGINT to the launcher's exit", f"{failure['sigint_to_launcher_exit_s']:.2f} s"),
]
for k, v in rows:
    print(f"{k:<36} {v}")
json.dump({"rtt_us": rtt, "chain_us": ch["median_s"]*1e6, "step_us": step_us, "steps_per_s": steps_s,
           "step_in_round_trips": step_us/rtt, "delayed_step_us": delayed_step_us,
           "delayed_step_in_round_trips": delayed_step_us/rtt, "delayed_bit_identical": delayed_identical,
           "fast_step_us": fast_step_us, "fast_step_in_round_trips": fast_step_us/rtt, "fast_bit_identical": fast_identical,
           "cpu_us_per_step": cpu_us, "recorded_steps_per_s": rec_steps_s, "bag_complete": lossless,
           "recorder": br, "realtime_latency": lat, "realtime_cpu_s": rt_cpu, "failure_reaction_s": failure},
          open(f"{out}/summary.json", "w"), indent=1)
PY

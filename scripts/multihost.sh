#!/usr/bin/env bash
# The graph on two "hosts": a benchmark, not a CI test (it needs root for `ip netns`).
#
# Two Linux network namespaces stand for two machines, joined by a veth pair
# (10.231.0.1/24 and 10.231.0.2/24, nothing else: no packet of it can leave this machine).
# Host A runs the plant and the road (`sim.sh --only quarter_car,road_generator`), host B
# the damper and the controller (`--only damper,controller`), both with
# `--discovery-range SUBNET` and one ROS_DOMAIN_ID, so DDS discovers across the link. The
# link gets no delay, 1 ms each way, and 1 ms with 1 % loss each way (`tc netem`).
#
# For each condition it reports the lockstep run's indices against `damp-by-wire simulate`
# (they must be bit-identical: the protocol is lossless), its steps/s (the plant's own
# count) beside the same run on one host, and the real-time loop latency the plant
# measured (median, p99).
#
# Usage: sudo scripts/multihost.sh [--duration-s T] [--out DIR] [--bin-dir DIR]
#   --duration-s T   simulated seconds per run (default 6: 3 s settle + 3 s counted)
#   --out DIR        logs and results (default build/multihost)
#   --bin-dir DIR    the node binaries (default target/debug)
# Exit status: 0 when every lockstep run is bit-identical to simulate, 1 otherwise.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
exec </dev/null

duration=6 out="build/multihost" bin_dir="target/debug"
while [ $# -gt 0 ]; do
  case "$1" in
    --duration-s) duration="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --bin-dir) bin_dir="$2"; shift 2 ;;
    -h|--help) sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' | head -n -1; exit 0 ;;
    *) echo "multihost.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
die() { echo "multihost.sh: $*" >&2; exit 2; }
[ "$(id -u)" = 0 ] || die "needs root (ip netns, tc)"
command -v ip >/dev/null || die "needs ip (iproute2)"
[ -x "$bin_dir/damp-by-wire" ] || die "no $bin_dir/damp-by-wire: build first (cargo build --workspace)"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
bin_dir="$(cd "$bin_dir" && pwd)"

A="dbw-a-$$" B="dbw-b-$$"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  ip netns del "$A" 2>/dev/null || true
  ip netns del "$B" 2>/dev/null || true
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

ip netns add "$A"
ip netns add "$B"
ip link add "va$$" type veth peer name "vb$$"
ip link set "va$$" netns "$A"
ip link set "vb$$" netns "$B"
ip -n "$A" addr add 10.231.0.1/24 dev "va$$"
ip -n "$B" addr add 10.231.0.2/24 dev "vb$$"
for ns in "$A" "$B"; do
  ip -n "$ns" link set lo up
done
ip -n "$A" link set "va$$" up
ip -n "$B" link set "vb$$" up
# DDS discovery (SPDP) is multicast: route the multicast range over the link.
ip -n "$A" route add 224.0.0.0/4 dev "va$$"
ip -n "$B" route add 224.0.0.0/4 dev "vb$$"

have_netem=1
if ! ip netns exec "$A" tc qdisc add dev "va$$" root netem delay 0ms 2>/dev/null; then
  have_netem=0
  echo "multihost.sh: this kernel has no netem (tc qdisc netem): only the undelayed link is measured" >&2
fi

netem() { # the netem arguments in $NETEM, on both ends of the link
  # shellcheck disable=SC2086
  ip netns exec "$A" tc qdisc replace dev "va$$" root netem $NETEM
  # shellcheck disable=SC2086
  ip netns exec "$B" tc qdisc replace dev "vb$$" root netem $NETEM
}

reference="$("$bin_dir/damp-by-wire" simulate --duration-s "$duration" --allow-no-samples --json)"

# One run of the graph split over the two namespaces; prints "steps/s" and leaves the run
# directories under $out/$tag.
run_split() { # $1 tag, $2 mode
  local tag="$1" mode="$2" dir="$out/$1"
  rm -rf "$dir"; mkdir -p "$dir"
  local common=(--mode "$mode" --duration-s "$duration" --discovery-range SUBNET --domain-id 77 --json)
  ip netns exec "$A" "$ROOT/launch-scripts/sim.sh" "${common[@]}" --bin-dir "$bin_dir" \
    --only quarter_car,road_generator --run-dir "$dir/a" >"$dir/a.json" 2>"$dir/a.err" &
  local pa=$!
  ip netns exec "$B" "$ROOT/launch-scripts/sim.sh" "${common[@]}" --bin-dir "$bin_dir" \
    --only damper,controller --run-dir "$dir/b" >"$dir/b.out" 2>"$dir/b.err" &
  local pb=$!
  pids=("$pa" "$pb")
  local ra=0 rb=0
  wait "$pa" || ra=$?
  wait "$pb" || rb=$?
  pids=()
  if [ "$ra" -ne 0 ] || [ "$rb" -ne 0 ]; then
    echo "multihost.sh: $tag: host A exited $ra, host B $rb; logs in $dir" >&2
    tail -n 5 "$dir/a.err" "$dir/b.err" >&2 || true
    return 1
  fi
}

# The plant's "finished N steps in T s wall (R steps/s, ...)" line.
rate_of() { grep -ao 'finished [0-9]* steps in [0-9.]* s wall ([0-9]* steps/s' "$1/a/quarter_car.log" | grep -o '([0-9]* steps/s' | tr -d '(' ; }

conditions=("no delay|delay 0ms")
if [ "$have_netem" = 1 ]; then
  conditions+=("1 ms each way|delay 1ms" "1 ms + 1 % loss each way|delay 1ms loss 1%")
fi

failures=0
# The reference of the same run: the whole graph on host A alone (its loopback).
rm -rf "$out/one-host"; mkdir -p "$out/one-host"
if ip netns exec "$A" "$ROOT/launch-scripts/sim.sh" --duration-s "$duration" --domain-id 78 --json \
    --bin-dir "$bin_dir" --run-dir "$out/one-host/a" >"$out/one-host/a.json" 2>"$out/one-host/a.err"; then
  echo "one host (reference): $(rate_of "$out/one-host" || true)"
else
  echo "multihost.sh: the one-host reference run failed; logs in $out/one-host" >&2
  failures=$((failures + 1))
fi
printf '%-26s %-16s %-14s %s\n' "link" "lockstep" "steps/s" "real time: loop latency (median, p99)"
for c in "${conditions[@]}"; do
  label="${c%%|*}" NETEM="${c#*|}"
  [ "$have_netem" = 1 ] && netem
  tag="$(echo "$label" | tr -c 'a-z0-9' '-' | sed 's/-\{2,\}/-/g; s/-$//')"
  identical="failed"
  rate="-"
  if run_split "$tag-lockstep" lockstep; then
    if python3 - "$out/$tag-lockstep/a.json" "$reference" <<'EOF'
import json, sys
graph = json.load(open(sys.argv[1]))
ref = json.loads(sys.argv[2])
keys = ("comfort_ms2", "road_holding_mm", "travel_mm", "power_w", "steps")
bad = [k for k in keys if graph[k] != ref[k]]
if bad:
    print(f"differs from simulate in {bad}: graph {[graph[k] for k in bad]}, simulate {[ref[k] for k in bad]}", file=sys.stderr)
sys.exit(1 if bad else 0)
EOF
    then identical="bit-identical"; else identical="DIFFERS"; failures=$((failures + 1)); fi
    rate="$(rate_of "$out/$tag-lockstep" || true)"
  else
    failures=$((failures + 1))
  fi
  latency="failed"
  if run_split "$tag-realtime" realtime && [ -s "$out/$tag-realtime/a/latency.json" ]; then
    latency="$(python3 - "$out/$tag-realtime/a/latency.json" <<'EOF'
import json, sys
l = json.load(open(sys.argv[1]))
print(f"{1e3 * l['median_s']:.2f} ms, {1e3 * l['p99_s']:.2f} ms ({l['samples']} samples, {l['skipped_ticks']} skipped ticks)")
EOF
)"
  fi
  printf '%-26s %-16s %-14s %s\n' "$label" "$identical" "$rate" "$latency"
done
echo "logs and results: $out"
[ "$failures" -eq 0 ]

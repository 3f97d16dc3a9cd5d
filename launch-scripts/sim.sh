#!/usr/bin/env bash
# Starts the damp-by-wire ROS 2 graph (instead of `ros2 launch`): road_generator,
# quarter_car, damper and controller, each its own process, with the project's
# parameter files and the scenario passed the ROS way (--ros-args --params-file ... -p ...).
# It waits for the run, watches every process, prints the indices at the end, and tears
# everything down when one node fails or on Ctrl-C / SIGTERM. It never leaves a process
# behind: every node it started is killed by its own process id on the way out.
#
# Usage: launch-scripts/sim.sh [options]
#   --damper passive|mrd|fd        --controller passive|vsc|fuzzy|skyhook|groundhook|add|skyhook_add
#   --road A|B|good|poor|sine|iso8608:A..H   --speed-kmh V   --duration-s T   --seed S
#   --params FILE (repeatable; read after the project's files)
#   --set NODE.KEY:=VALUE (repeatable; NODE is a node name, or simulation / graph for the
#                          shared keys, which go to every node)
#   --mode lockstep|realtime       --domain-id N
#   --namespace NS                 every node and topic under NS, the clock too (NS/clock)
#   --without NODE (repeatable: leave a node out, for an outside replacement)
#   --only NODE,NODE,...           start these nodes alone, with the recorder or player if
#                                  asked for (the rest of the graph runs elsewhere, e.g. on
#                                  another host with --discovery-range SUBNET and the same
#                                  --domain-id and --namespace)
#   --json                         print one JSON object (as damp-by-wire simulate --json)
#   --run-dir DIR                  logs and results (default build/runs/<time>-<pid>)
#   --bin-dir DIR                  where the node binaries are (default target/debug)
#   --record DIR                   also record the run as a rosbag2 bag (metadata.yaml +
#                                  MCAP) in DIR, which must not exist or be empty
#   --record-topics T,T,...        record only these topics (default: all of the graph's)
#   --play BAG --topics T,T,...    publish these recorded topics from BAG in place of the
#                                  node that made them (leave it out with --without);
#                                  --set player.pace_topic:=damper_state when the player
#                                  stands in for the plant
#   --discovery-range LOCALHOST|SUBNET
#                                  ROS_AUTOMATIC_DISCOVERY_RANGE for the nodes (default
#                                  LOCALHOST: DDS stays on the loopback)
#   -h, --help                     this text
# The node pids are written to RUN_DIR/pids as they start (one "node pid" per line).
# A long run shows the plant's progress (sim time, steps/s) every 5 s on stderr.
set -uo pipefail

# A background job of a shell without job control (a CI runner's script, `sim.sh &` in a
# script) starts with SIGINT ignored (POSIX), and bash cannot trap a signal that was ignored
# when it started: the launcher would run on through the SIGINT a supervisor or a test sends
# to stop it (a clean-clone run of the test suite from such a job found it). So the launcher
# starts itself again, once, with SIGINT at its default (GNU env --default-signal; the pid
# stays the same).
if [ -z "${DBW_SIM_SIGINT_RESET:-}" ] && [ -r "/proc/$$/status" ]; then
  sig_ignored=0
  while read -r key value; do
    [ "$key" = SigIgn: ] && sig_ignored=$(( (16#$value >> 1) & 1 ))
  done <"/proc/$$/status"
  if [ "$sig_ignored" = 1 ] && env --default-signal=INT true 2>/dev/null; then
    export DBW_SIM_SIGINT_RESET=1
    exec env --default-signal=INT "$BASH" "$0" "$@"
  fi
fi

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# `wait -n -p` (the process watch below) needs bash 5.1: older ones would spin on it.
if (( BASH_VERSINFO[0] * 100 + BASH_VERSINFO[1] < 501 )); then
  echo "sim.sh: needs bash 5.1 or newer (this is $BASH_VERSION)" >&2
  exit 2
fi
NODES=(road_generator quarter_car damper controller)
PARAM_FILES=(simulation.yaml graph.yaml quarter_car.yaml road_generator.yaml damper.yaml controller.yaml recorder.yaml player.yaml)

damper="" controller="" road="" speed="" duration="" seed="" mode="" namespace=""
domain="${ROS_DOMAIN_ID:-0}" json=0 run_dir="" bin_dir="$ROOT/target/debug" range=LOCALHOST
extra_params=() sets=() without=() only="" record="" record_topics="" play="" play_topics=""

die() { echo "sim.sh: $*" >&2; exit 2; }
# The absolute path of $1, whose parent directory must exist.
absolute() {
  local parent
  parent="$(cd "$(dirname "$1")" 2>/dev/null && pwd)" || return 1
  printf '%s/%s\n' "$parent" "$(basename "$1")"
}
need() { [ $# -ge 2 ] && [ -n "$2" ] || die "$1 needs a value"; }

while [ $# -gt 0 ]; do
  case "$1" in
    --damper) need "$@"; damper="$2"; shift 2 ;;
    --controller) need "$@"; controller="$2"; shift 2 ;;
    --road) need "$@"; road="$2"; shift 2 ;;
    --speed-kmh) need "$@"; speed="$2"; shift 2 ;;
    --duration-s) need "$@"; duration="$2"; shift 2 ;;
    --seed) need "$@"; seed="$2"; shift 2 ;;
    --params) need "$@"; f="$(absolute "$2")" || die "--params $2: no such directory"; extra_params+=("$f"); shift 2 ;;
    --set) need "$@"; sets+=("$2"); shift 2 ;;
    --mode) need "$@"; mode="$2"; shift 2 ;;
    --namespace) need "$@"; namespace="$2"; shift 2 ;;
    --domain-id) need "$@"; domain="$2"; shift 2 ;;
    --without) need "$@"; without+=("$2"); shift 2 ;;
    --only) need "$@"; only="$2"; shift 2 ;;
    --json) json=1; shift ;;
    --run-dir) need "$@"; run_dir="$2"; shift 2 ;;
    --bin-dir) need "$@"; bin_dir="$2"; shift 2 ;;
    --discovery-range) need "$@"; range="$2"; shift 2 ;;
    --record) need "$@"; record="$2"; shift 2 ;;
    --record-topics) need "$@"; record_topics="$2"; shift 2 ;;
    --play) need "$@"; play="$(absolute "$2")" || die "--play $2: no such directory"; shift 2 ;;
    --topics) need "$@"; play_topics="$2"; shift 2 ;;
    -h|--help) sed -n '2,/^set -uo/p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' | head -n -1; exit 0 ;;
    *) die "unknown option $1 (see --help)" ;;
  esac
done

case "$mode" in ""|lockstep|realtime) ;; *) die "--mode must be lockstep or realtime" ;; esac
case "$range" in LOCALHOST|SUBNET) ;; *) die "--discovery-range must be LOCALHOST or SUBNET" ;; esac
[[ "$domain" =~ ^[0-9]+$ ]] && [ "$domain" -le 232 ] || die "--domain-id must be an integer 0-232"
for w in "${without[@]}"; do
  [[ " ${NODES[*]} " == *" $w "* ]] || die "--without $w: not a node (${NODES[*]})"
done
if [ -n "$only" ]; then
  [ "${#without[@]}" -eq 0 ] || die "--only and --without: give one of them"
  IFS=, read -r -a only_nodes <<<"$only"
  [ "${#only_nodes[@]}" -gt 0 ] || die "--only: no node given"
  for o in "${only_nodes[@]}"; do
    [[ " ${NODES[*]} " == *" $o "* ]] || die "--only $o: not a node (${NODES[*]})"
  done
  # --only is --without of every other node of the graph.
  for n in "${NODES[@]}"; do
    [[ " ${only_nodes[*]} " == *" $n "* ]] || without+=("$n")
  done
fi
if [ -n "$record" ]; then
  NODES+=(recorder)
  mkdir -p "$(dirname "$record")" 2>/dev/null || die "--record $record: its parent directory cannot be made"
  record="$(absolute "$record")" || die "--record $record: its parent directory cannot be made"
fi
if [ -n "$play" ]; then
  [ -n "$play_topics" ] || die "--play needs --topics"
  [ -r "$play/metadata.yaml" ] || die "--play $play: not a bag (no metadata.yaml)"
  NODES+=(player)
fi
for b in "${NODES[@]}" damp-by-wire; do
  [ -x "$bin_dir/$b" ] || die "$bin_dir/$b not found: build first (cargo build --workspace)"
done
for f in "${extra_params[@]}"; do [ -r "$f" ] || die "cannot read parameter file $f"; done

[ -n "$run_dir" ] || run_dir="$ROOT/build/runs/$(date +%Y%m%d-%H%M%S)-$$"
mkdir -p "$run_dir" || die "cannot create $run_dir"
run_dir="$(cd "$run_dir" && pwd)"
# Results and wait reports of an earlier run in the same directory would mislead.
rm -f "$run_dir/indices.json" "$run_dir/latency.json" "$run_dir"/*.waiting

# Scenario flags, for damp-by-wire graph-report (it loads the same scenario to print it).
scenario_flags=()
[ -n "$damper" ] && scenario_flags+=(--damper "$damper")
[ -n "$controller" ] && scenario_flags+=(--controller "$controller")
[ -n "$road" ] && scenario_flags+=(--road "$road")
[ -n "$speed" ] && scenario_flags+=(--speed-kmh "$speed")
[ -n "$duration" ] && scenario_flags+=(--duration-s "$duration")
[ -n "$seed" ] && scenario_flags+=(--seed "$seed")
for f in "${extra_params[@]}"; do scenario_flags+=(--params "$f"); done

# The controller a damper implies when none is given (as damp-by-wire simulate does).
if [ -n "$damper" ] && [ -z "$controller" ]; then
  if [ "$damper" = passive ]; then controller=passive; else controller=fuzzy; fi
fi

# ROS arguments of one node.
node_args() {
  local node="$1" s target rest
  local a=(--ros-args)
  for f in "${PARAM_FILES[@]}"; do a+=(--params-file "$ROOT/params/$f"); done
  for f in "${extra_params[@]}"; do a+=(--params-file "$f"); done
  [ -n "$duration" ] && a+=(-p "duration_s:=$duration")
  [ -n "$mode" ] && a+=(-p "graph.mode:=$mode")
  a+=(-p "graph.result_dir:=$run_dir")
  # The recorder is an observer: every publisher waits for it before its first message.
  [ -n "$record" ] && a+=(-p "graph.observers:=1")
  a+=(-p "graph.clock_readers:=$clock_readers" -p "graph.state_readers:=$state_readers")
  case "$node" in
    road_generator)
      [ -n "$road" ] && a+=(-p "profile:=$road")
      [ -n "$speed" ] && a+=(-p "speed_kmh:=$speed")
      [ -n "$seed" ] && a+=(-p "seed:=$seed") ;;
    damper) [ -n "$damper" ] && a+=(-p "damper_type:=$damper") ;;
    # The plant bounds the forces it accepts by the damper's capacity: it reads the
    # damper's parameters, with the damper's overrides qualified by its name (ROS's
    # `-p NODE:key:=value`, which applies to that node only).
    quarter_car) [ -n "$damper" ] && a+=(-p "damper:damper_type:=$damper") ;;
    controller)
      [ -n "$damper" ] && a+=(-p "actuator:=$damper")
      [ -n "$controller" ] && a+=(-p "law:=$controller") ;;
    player)
      a+=(-p "bag:=$play" -p "topics:=[${play_topics}]") ;;
    recorder)
      a+=(-p "output_dir:=$record")
      [ -n "$record_topics" ] && a+=(-p "topics:=[${record_topics}]") ;;
  esac
  for s in "${sets[@]}"; do
    target="${s%%.*}"; rest="${s#*.}"
    if [ "$target" = simulation ]; then a+=(-p "$rest")
    elif [ "$target" = graph ]; then a+=(-p "$s")
    elif [ "$target" = "$node" ]; then a+=(-p "$rest")
    elif [ "$target" = damper ] && [ "$node" = quarter_car ]; then a+=(-p "damper:$rest"); fi
  done
  # A graph in a namespace has its own clock, NS/clock: two graphs on one domain must not
  # pace on each other's /clock (the remap ROS setups with several simulated graphs use).
  [ -n "$namespace" ] && a+=(-r "__ns:=$namespace" -r "/clock:=$namespace/clock")
  printf '%s\n' "${a[@]}"
}

for s in "${sets[@]}"; do
  target="${s%%.*}"
  [[ "$s" == *.*:=* ]] || die "--set $s: expected NODE.KEY:=VALUE"
  [[ " ${NODES[*]} simulation graph " == *" $target "* ]] || die "--set $s: unknown node $target"
  # check-params and graph-report load the scenario: it takes the physics nodes' keys and
  # the shared ones; graph, recorder and player keys are checked by their nodes at start.
  case "$target" in
    graph|recorder|player) ;;
    *) scenario_flags+=(--set "$s") ;;
  esac
done

# Every parameter file and override, validated before any node starts by the loader that
# simulate uses: the same errors, naming the file, the section and the key.
"$bin_dir/damp-by-wire" check-params --params-dir "$ROOT/params" "${scenario_flags[@]}" \
  || die "the parameters are not valid (above); no node was started"

# The namespace, absolute and without a trailing slash ("/" is the root: none).
if [ -n "$namespace" ]; then
  [[ "$namespace" == /* ]] || namespace="/$namespace"
  namespace="${namespace%/}"
  [[ "$namespace" =~ ^(/[A-Za-z_][A-Za-z0-9_]*)*$ ]] \
    || die "--namespace $namespace: expected /name or /name/name (letters, digits, underscores)"
fi

# The nodes of this graph that pace on /clock: the plant waits for them before step 0.
clock_readers=0
[[ " ${without[*]} " == *" road_generator "* ]] || clock_readers=$((clock_readers + 1))
# With --only, a road generator left out runs elsewhere, and it is ours: it paces on /clock.
if [ -n "$only" ] && [[ " ${only_nodes[*]} " != *" road_generator "* ]] && [ -z "$play" ]; then
  clock_readers=$((clock_readers + 1))
fi
if [ -n "$play" ]; then
  pace=/clock
  for s in "${sets[@]}"; do
    case "$s" in player.pace_topic:=*) pace="${s#player.pace_topic:=}" ;; esac
  done
  [ "${pace#/}" = clock ] && clock_readers=$((clock_readers + 1))
fi

# Readers of car_state: the controller, or its outside replacement; recorded commands
# played in place of the controller read no car state. (The damper reads damper_stroke.)
state_readers=1
[[ ",${play_topics}," == *",damper_command,"* || ",${play_topics}," == *",/damper_command,"* ]] && state_readers=0

export ROS_DOMAIN_ID="$domain" ROS_AUTOMATIC_DISCOVERY_RANGE="$range"

declare -A PID_OF=() NAME_OF=()
stopping=0

kill_all() {
  # SIGTERM first: the nodes finish their current step and exit; then SIGKILL whatever
  # is still there after a grace period. Only the pids this script started.
  local sig="${1:-TERM}" pid
  for pid in "${!NAME_OF[@]}"; do kill "-$sig" "$pid" 2>/dev/null; done
}

reap_all() {
  local deadline=$((SECONDS + 5)) pid alive
  kill_all TERM
  while :; do
    alive=0
    for pid in "${!NAME_OF[@]}"; do
      if kill -0 "$pid" 2>/dev/null; then alive=1; fi
    done
    [ "$alive" = 0 ] && break
    if [ "$SECONDS" -ge "$deadline" ]; then kill_all KILL; sleep 0.1; break; fi
    sleep 0.05
  done
  for pid in "${!NAME_OF[@]}"; do wait "$pid" 2>/dev/null; done
}

# A one-second sleep the wait loop also waits on, so that it wakes to show the plant's
# progress lines; killed by its pid on the way out like the nodes.
ticker=""
start_ticker() { sleep 1 & ticker=$!; }

# Bash runs a trap only once a foreground command ends, and it drops a SIGINT altogether
# when that command exits normally (it assumes the command handled it: "wait and
# cooperative exit"). A `kill -INT` of this script's pid alone (a supervisor's, or a test's)
# was lost that way while the watch loop read the plant's log in a command substitution.
# So while the graph runs, this script runs no foreground command: it waits with the `wait`
# builtin on background jobs only, which a trapped signal interrupts at once, and reads
# files with builtins.
progress_line=""
read_progress() {
  progress_line=""
  local l
  [ -r "$run_dir/quarter_car.log" ] || return 0
  while IFS= read -r l || [ -n "$l" ]; do
    [[ $l == *"progress: "* ]] && progress_line=$l
  done <"$run_dir/quarter_car.log"
  return 0
}
pause() { sleep "$1" & wait $!; }

# What the watch loop says when node $1 (pid $2) ended with status $3: the graph is
# stopped next, so these may run foreground commands.
report_failure() {
  local why cause
  if [ "$3" -gt 128 ]; then why="was killed by signal $(($3 - 128))"; else why="exited with status $3"; fi
  cause="$(root_cause "$1")"
  [ -n "$cause" ] && echo "sim.sh: root cause: $cause" >&2
  echo "sim.sh: node $1 (pid $2) $why; stopping the graph. Its last log lines ($run_dir/$1.log):" >&2
  tail -n 15 "$run_dir/$1.log" | sed 's/^/  | /' >&2
}
report_recorder_failure() {
  echo "sim.sh: node recorder (pid $1) exited with status $2; its last log lines ($run_dir/recorder.log):" >&2
  tail -n 15 "$run_dir/recorder.log" | sed 's/^/  | /' >&2
}

# --- The root cause of a stopped graph ------------------------------------------------
# Every node says what it waits for once a wait lasts a second (RUN_DIR/NODE.waiting, see
# nodes/src/lockstep.rs), and its fatal log line says what it waited for when it gave up.
# From the node that failed, the launcher follows "waits for a topic" to the topic's
# publisher until it reaches the cause: a node left out (--without) with no replacement,
# a node that exited, a stopped (SIGSTOP) process, or a message its publisher had sent
# that never arrived.

# The node of this graph that publishes a topic (a played topic: the player).
publisher_of() {
  local t="${1##*/}"
  if [[ ",${play_topics}," == *",$t,"* || ",${play_topics}," == *",/$t,"* ]]; then echo player; return; fi
  case "$t" in
    road_profile) echo road_generator ;;
    car_state|damper_stroke|clock) echo quarter_car ;;
    damper_command) echo controller ;;
    damper_state) echo damper ;;
  esac
}
# The nodes of this graph that read a topic.
readers_of() {
  case "${1##*/}" in
    road_profile|damper_state) echo quarter_car ;;
    car_state) echo controller ;;
    damper_stroke) echo damper ;;
    damper_command) echo damper ;;
    clock) echo road_generator ;;
  esac
}
# What node $1 waits for, as "kind topic step" (kind: data, readers or writers; step -
# when none): its report of a wait, else its fatal log line.
waits_of() {
  local line=""
  [ -s "$run_dir/$1.waiting" ] && line="$(head -n 1 "$run_dir/$1.waiting")"
  [ -z "$line" ] && line="$(grep -a -m 1 -E 'FATAL|ERROR' "$run_dir/$1.log" 2>/dev/null)"
  if [[ "$line" =~ step\ ([0-9]+)\ on\ ([^ ]+) ]]; then echo "data ${BASH_REMATCH[2]} ${BASH_REMATCH[1]}"
  elif [[ "$line" =~ matched\ readers\ of\ ([^ ]+) || "$line" =~ ([^ ]+)\ has\ [0-9]+\ matched\ readers ]]; then echo "readers ${BASH_REMATCH[1]} -"
  elif [[ "$line" =~ matched\ writers\ of\ ([^ ]+) || "$line" =~ ([^ ]+)\ has\ [0-9]+\ matched\ writers ]]; then echo "writers ${BASH_REMATCH[1]} -"
  elif [[ "$line" =~ nothing\ on\ ([^ ]+)\ for ]]; then echo "data ${BASH_REMATCH[1]} -"
  fi
}
# The last step of topic $2 that node $1 has published, judged from what it waits for
# now ("" when that cannot be told).
published_upto() {
  local kind topic step line_tail
  read -r kind topic step <<<"$(waits_of "$1")"
  line_tail="$( { cat "$run_dir/$1.waiting" 2>/dev/null; grep -a -m 1 -E 'FATAL|ERROR' "$run_dir/$1.log" 2>/dev/null; } | head -n 1)"
  [ "$kind" = data ] || return 0
  case "$1:${2##*/}:${topic##*/}" in
    quarter_car:car_state:damper_state|quarter_car:damper_stroke:damper_state|quarter_car:clock:damper_state) echo "$step" ;;
    quarter_car:car_state:road_profile|quarter_car:damper_stroke:road_profile|quarter_car:clock:road_profile) echo "$((step - 1))" ;;
    controller:damper_command:*|damper:damper_state:*) echo "$((step - 1))" ;;
    road_generator:road_profile:*) [[ "$line_tail" =~ after\ ([0-9]+)\ road ]] && echo "$((BASH_REMATCH[1] - 1))" ;;
  esac
}
# The state letter of node $1's process (R, S, T, Z, ...; empty when it is gone).
proc_state() { [ -n "${PID_OF[$1]:-}" ] && awk '{print $3}' "/proc/${PID_OF[$1]}/stat" 2>/dev/null; }
# Running: neither gone nor a zombie (exited, not yet reaped).
is_running() { local st; st="$(proc_state "$1")"; [ -n "$st" ] && [ "$st" != Z ] && [ "$st" != X ]; }
is_stopped() { [ "$(proc_state "$1")" = T ]; }
is_left_out() { [[ " ${without[*]} " == *" $1 "* ]]; }
left_out_why() { if [ -n "$only" ]; then echo "$1 is not started here (--only $only)"; else echo "--without $1 was given"; fi; }

# Prints the root cause of the failure of node $1.
root_cause() {
  local node="$1" seen=" $1 " kind topic step p hops=0 last
  while [ "$hops" -lt 8 ]; do
    hops=$((hops + 1))
    read -r kind topic step <<<"$(waits_of "$node")"
    if [ -z "${kind:-}" ]; then
      [ "$node" = "$1" ] && return 0
      echo "$node runs but waits for nothing: it is busy, or stuck outside a wait"
      return 0
    fi
    if [ "$kind" = readers ]; then
      for p in $(readers_of "$topic"); do
        if is_left_out "$p"; then
          echo "nothing read $topic: $(left_out_why "$p") and no $p elsewhere subscribed it"; return 0
        fi
      done
      echo "$node found too few readers of $topic (an outside observer or node that never came)"; return 0
    fi
    p="$(publisher_of "$topic")"
    local what="$topic"
    [ "$step" = - ] || what="$topic step $step"
    if [ -z "$p" ]; then
      echo "$node waited for $what, which no node of this graph publishes"; return 0
    fi
    if is_left_out "$p"; then
      if [ "$kind" = writers ] || [ "$step" = 0 ] || [ "$step" = - ]; then
        echo "nothing published $topic: $(left_out_why "$p") and no $p elsewhere replaced it"
      else
        echo "the $p that runs elsewhere stopped: $node waited for $what"
      fi
      return 0
    fi
    if ! is_running "$p" && [ -z "$(waits_of "$p")" ]; then
      # It stopped on an error of its own, not on a wait: that error is the cause.
      echo "$p failed before $node could get $what: $(grep -a -m 1 -E 'FATAL|ERROR' "$run_dir/$p.log" 2>/dev/null | sed 's/^\[[A-Z]*\] \[[^]]*\]: //')"
      return 0
    fi
    if is_stopped "$p"; then
      echo "$p (pid ${PID_OF[$p]}) is stopped (SIGSTOP or a debugger): $node waited for its $what"; return 0
    fi
    last="$(published_upto "$p" "$topic")"
    if [ -n "$last" ] && [[ "$step" =~ ^[0-9]+$ ]] && [ "$last" -ge "$step" ]; then
      echo "a message was lost: $p had published $topic step $step (it now waits for $(waits_of "$p" | awk '{print $2" step "$3}')), but $node never received it"
      return 0
    fi
    if [[ "$seen" == *" $p "* ]]; then
      echo "$node and $p wait for each other ($what)"; return 0
    fi
    seen+="$p "
    node="$p"
  done
  echo "no cause found within 8 hops"
}
stop_ticker() { [ -n "$ticker" ] && kill "$ticker" 2>/dev/null && wait "$ticker" 2>/dev/null; ticker=""; }
on_exit() { stop_ticker; [ ${#NAME_OF[@]} -gt 0 ] && reap_all; }
on_signal() {
  [ "$stopping" = 1 ] && return
  stopping=1
  echo "sim.sh: $1: stopping the graph" >&2
  reap_all
  NAME_OF=()
  exit "$2"
}
trap on_exit EXIT
trap 'on_signal SIGINT 130' INT
trap 'on_signal SIGTERM 143' TERM

# Every node asks the kernel for a SIGTERM when this script dies, even by SIGKILL (which
# no trap sees), so that nothing is left behind (nodes/src/runtime.rs, follow_the_launcher).
export DBW_LAUNCHER_PID=$$
for node in "${NODES[@]}"; do
  [[ " ${without[*]} " == *" $node "* ]] && continue
  mapfile -t args < <(node_args "$node")
  "$bin_dir/$node" "${args[@]}" >"$run_dir/$node.log" 2>&1 &
  PID_OF[$node]=$!
  NAME_OF[$!]=$node
done
for node in "${!PID_OF[@]}"; do echo "$node ${PID_OF[$node]}"; done >"$run_dir/pids"
echo "sim.sh: graph started on ROS_DOMAIN_ID=$domain ($range): $(for n in "${!PID_OF[@]}"; do printf '%s=%s ' "$n" "${PID_OF[$n]}"; done)logs in $run_dir" >&2

failed=""
plant_done=0
remaining=${#NAME_OF[@]}
shown_progress=""
start_ticker
while [ "$remaining" -gt 0 ]; do
  wait -n -p done_pid "${!NAME_OF[@]}" "$ticker"
  status=$?
  [ -z "${done_pid:-}" ] && continue
  if [ "$done_pid" = "$ticker" ]; then
    # The plant logs "progress: ..." every few seconds of a long run; show the newest.
    read_progress
    if [ -n "$progress_line" ] && [ "$progress_line" != "$shown_progress" ]; then
      shown_progress="$progress_line"
      echo "sim.sh: ${progress_line#*progress: }" >&2
    fi
    start_ticker
    continue
  fi
  node="${NAME_OF[$done_pid]}"
  unset "NAME_OF[$done_pid]"
  remaining=$((remaining - 1))
  if [ "$status" -ne 0 ]; then
    failed="$node"
    report_failure "$node" "$done_pid" "$status"
    break
  fi
  if [ "$node" = quarter_car ]; then
    plant_done=1
    # The plant has run every step. A recorder finishes its bag once it has every
    # message: give it that time (then SIGTERM, on which it finishes the file anyway).
    rec_pid="${PID_OF[recorder]:-}"
    if [ -n "$rec_pid" ] && [ -n "${NAME_OF[$rec_pid]:-}" ]; then
      # In lockstep the recorder stops by itself once every step is in; in real time
      # nothing marks the last message, so it gets the others' linger time, then SIGTERM.
      if [ "$mode" = realtime ]; then deadline=$((SECONDS + 2)); else deadline=$((SECONDS + 60)); fi
      while kill -0 "$rec_pid" 2>/dev/null && [ "$SECONDS" -lt "$deadline" ]; do pause 0.05; done
      kill -TERM "$rec_pid" 2>/dev/null
      wait "$rec_pid"
      rstatus=$?
      unset "NAME_OF[$rec_pid]"
      remaining=$((remaining - 1))
      if [ "$rstatus" -ne 0 ]; then
        failed=recorder
        report_recorder_failure "$rec_pid" "$rstatus"
        break
      fi
    fi
    # The others only linger for late readers now.
    kill_all TERM
  fi
done
stop_ticker
reap_all
NAME_OF=()

if [ -n "$failed" ]; then
  exit 1
fi
if [[ " ${without[*]} " == *" quarter_car "* ]]; then
  echo "sim.sh: run finished (the plant ran outside the launcher: no indices here)" >&2
  exit 0
fi
if [ "$plant_done" != 1 ] || [ ! -s "$run_dir/indices.json" ]; then
  echo "sim.sh: the plant wrote no indices; see $run_dir/quarter_car.log" >&2
  exit 1
fi
report=("$bin_dir/damp-by-wire" graph-report --indices "$run_dir/indices.json" "${scenario_flags[@]}")
[ "$json" = 1 ] && report+=(--json)
[ -s "$run_dir/latency.json" ] && report+=(--latency "$run_dir/latency.json")
"${report[@]}" || exit 1
if [ -n "$record" ] && [ "$json" = 0 ]; then
  echo "recorded: $record (damp-by-wire bag-info $record)"
fi

#!/usr/bin/env bash
# The project's test command (README: "Tests"). Runs each stage and fails on the first
# failing one:
#   1. formatting and lints (cargo fmt --check, cargo clippy -D warnings);
#   2. the Rust tests of the workspace (unit, property, golden, CLI, bags);
#   3. the Python side (scripts/setup-python.sh: rclpy from wheels, msgs/ built by colcon;
#      quick when already done), started in the background at the beginning so that its
#      downloads overlap the Rust stages (its log: build/setup-python.log);
#   4. the integration tests under tests/: the ROS 2 graph probed by real rclpy nodes,
#      and its bags read by third-party readers (rosbags, mcap-ros2-support).
# It prints each runner's summary lines (full logs in build/) and exits non-zero on any
# failure. All DDS traffic stays on the loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST);
# every integration test picks its own ROS_DOMAIN_ID.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
exec </dev/null
mkdir -p build
# On a clean clone (CI) incremental compilation only costs: nothing is rebuilt.
if [ "${CI:-}" = true ]; then
  export CARGO_INCREMENTAL=0
fi

# The Python side needs nothing of the Rust build: it runs beside the Rust stages and is
# waited for before the integration tests. It runs in its own session, so that if a stage
# fails its whole process group (pip, colcon) is killed by the group's id, its own pid
# (setsid does not fork here: a background job of a script without job control is not a
# group leader, so setsid makes the new session in place and $! is its id).
if command -v setsid >/dev/null; then
  setsid scripts/setup-python.sh >build/setup-python.log 2>&1 &
  setup_python_pid=$!
  trap 'kill -- -"$setup_python_pid" 2>/dev/null || true' EXIT
else
  # No setsid (util-linux) here: the script alone is killed by its pid.
  scripts/setup-python.sh >build/setup-python.log 2>&1 &
  setup_python_pid=$!
  trap 'kill "$setup_python_pid" 2>/dev/null || true' EXIT
fi

echo "== format and lints"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --locked -- -D warnings

echo "== build (the node binaries the integration tests start, and the tests: one build)"
# The same targets as scripts/setup.sh and `cargo test`, so that the three share one build:
# `cargo build --workspace` alone unifies the dependencies' features without the
# dev-dependencies and so builds rustdds, ros2-client and the rest a second time.
cargo build --workspace --all-targets --locked

echo "== Rust tests (full log: build/rust-tests.log)"
set +e
cargo test --workspace --locked 2>&1 | tee build/rust-tests.log \
  | grep --line-buffered -E '^(test result|     Running|error)|FAILED|panicked'
status=${PIPESTATUS[0]}
set -e
passed=$(grep -Eo '[0-9]+ passed' build/rust-tests.log | awk '{s+=$1} END {print s+0}')
failed=$(grep -Eo '[0-9]+ failed' build/rust-tests.log | awk '{s+=$1} END {print s+0}')
echo "Rust tests: $passed passed, $failed failed (cargo exit $status)"
if [ "$status" -ne 0 ]; then
  echo "Rust tests FAILED; see build/rust-tests.log" >&2
  exit "$status"
fi

echo "== Python / ROS 2 environment (started with the Rust stages; log: build/setup-python.log)"
set +e
wait "$setup_python_pid"
status=$?
set -e
# Reaped: its pid (and group id) may be reused now, so the trap must not kill it.
trap - EXIT
cat build/setup-python.log
if [ "$status" -ne 0 ]; then
  echo "Python setup FAILED (exit $status); see build/setup-python.log" >&2
  exit "$status"
fi

echo "== integration tests with rclpy probes (full log: build/integration-tests.log)"
# shellcheck disable=SC1091
source scripts/ros-env.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
set +e
python -m pytest tests -rfE -p no:cacheprovider 2>&1 | tee build/integration-tests.log
status=${PIPESTATUS[0]}
set -e
if [ "$status" -ne 0 ]; then
  echo "integration tests FAILED (pytest exit $status); see build/integration-tests.log" >&2
  exit "$status"
fi

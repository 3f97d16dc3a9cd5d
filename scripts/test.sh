#!/usr/bin/env bash
# The project's test command (README: "Tests"). Runs each stage and fails on the first
# failing one:
#   1. formatting and lints (cargo fmt --check, cargo clippy -D warnings);
#   2. the Rust tests of the workspace (unit, property, golden, CLI);
# It prints each runner's summary lines (the full logs go to build/) and exits non-zero on
# any failure.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
exec </dev/null
mkdir -p build

echo "== format and lints"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --locked -- -D warnings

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

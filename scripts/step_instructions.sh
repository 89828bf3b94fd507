#!/usr/bin/env bash
# Instructions per closed-loop step under callgrind (load-independent, unlike
# wall-clock benchmarks on a shared machine): examples/step_instructions.rs
# run for N and 2N steps; (I(2N) − I(N))/N removes the setup. Prints the
# default step with the on-line breath analysis on and off and the
# difference (issue 11's "on-line analysis adds ≤ 10 ns per step").
# Usage: scripts/step_instructions.sh [N] [--set KEY=VALUE ...]
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-50000}
shift || true
command -v valgrind >/dev/null || { echo "needs valgrind (apt-get install valgrind)" >&2; exit 2; }
cargo build --release -q --example step_instructions
bin="${CARGO_TARGET_DIR:-target}/release/examples/step_instructions"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
count() {  # steps, extra args -> total instructions
    local steps=$1
    shift
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg" "$bin" --steps "$steps" "$@" >/dev/null 2>"$tmp/err"
    grep -o 'Collected : [0-9]*' "$tmp/err" | grep -o '[0-9]*$'
}
per_step() {
    local a b
    a=$(count "$n" "$@")
    b=$(count $((2 * n)) "$@")
    echo $(( (b - a) / n ))
}
on=$(per_step "$@")
off=$(per_step --no-breath-analysis "$@")
echo "instructions per step: breath analysis on $on, off $off, difference $((on - off)) (N = $n)"

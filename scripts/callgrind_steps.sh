#!/usr/bin/env bash
# Instructions per step under callgrind for the cases of examples/step_count.rs:
# (Ir(N2) − Ir(N1)) / (N2 − N1), set-up removed. Deterministic, unlike wall time
# on the shared machine.
#   scripts/callgrind_steps.sh [BINARY] [CASE ...]
# BINARY defaults to target/release/examples/step_count (build it first:
# cargo build --release -p testlung --example step_count).
set -euo pipefail
bin=${1:-target/release/examples/step_count}
shift || true
cases=("$@")
if [ ${#cases[@]} -eq 0 ]; then
  cases=(closed_loop_step closed_loop_step_no_breath_analysis closed_loop_step_rohrer_two_paper patient_rohrer_two_paper preset:normal_adult preset:copd preset:ards_severe preset:two_compartment)
fi
n1=${N1:-20000}
n2=${N2:-60000}
tmp=$(mktemp -d)
ir() {
  valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.out" "$bin" "$1" "$2" >/dev/null 2>"$tmp/err" || { cat "$tmp/err"; exit 1; }
  grep -E "^summary:|^totals:" "$tmp/cg.out" | head -1 | awk '{print $2}'
}
for c in "${cases[@]}"; do
  a=$(ir "$c" "$n1")
  b=$(ir "$c" "$n2")
  echo "$c $(( (b - a) / (n2 - n1) )) instructions/step"
done
rm -rf "$tmp"

#!/usr/bin/env bash
# Scaling of `testlung sweep` from 1 to 2 worker threads, side by side:
# the same grid (default examples/sweeps/patients.toml: 20 runs of 60 s)
# with --jobs 1 and --jobs 2, alternating, ROUNDS times (default 3); prints
# simulated seconds per wall second of each and the ratio per round.
# Usage: scripts/bench_sweep.sh [GRID.toml] [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
grid="${1:-examples/sweeps/patients.toml}"
rounds="${2:-3}"
bin="${CARGO_TARGET_DIR:-target}/release/testlung"
[ -x "$bin" ] || cargo build --release -p testlung-runtime
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
rate() { "$bin" sweep --grid "$grid" --jobs "$1" --out "$tmp/j$1" | sed -n 's/.* \([0-9.e+]*\) simulated s per wall second.*/\1/p'; }
echo "grid $grid, $(nproc) cores"
for r in $(seq "$rounds"); do
  one="$(rate 1)"; two="$(rate 2)"
  python3 -c "print(f'round $r: 1 thread {float(\"$one\"):.0f}, 2 threads {float(\"$two\"):.0f} simulated s per wall s, ratio {float(\"$two\")/float(\"$one\"):.2f}')"
done

#!/usr/bin/env bash
# Real-time loop benchmark of `testlung run` on the sim backend:
# 60 s at 1 kHz and 60 s at 10 kHz (override with DURATION=…).
# Prints compute time per cycle, wake-up latency p50/p99/max, overruns and
# dropped log samples for each rate. SCHED_FIFO/mlockall are used when
# permitted (run as root or with CAP_SYS_NICE/CAP_IPC_LOCK for real-time
# figures); the run prints a warning with the reason otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION="${DURATION:-60}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
cargo build --release -p testlung-runtime --bin testlung >&2
BIN="$CARGO_TARGET_DIR/release/testlung"
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
echo "machine: $(nproc) cores, $(uname -r)"
for RATE in 1000 10000; do
  echo "== sim backend, ${RATE} Hz, ${DURATION} s =="
  "$BIN" run --backend sim --rate "$RATE" --duration "$DURATION" --log "$OUT/bench_${RATE}.csv" --no-plots 2>&1 \
    | grep -E "warning|real time|wake-up|compute|overruns|dropped|stop:" || true
done

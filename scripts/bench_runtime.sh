#!/usr/bin/env bash
# Real-time loop benchmark of `testlung run`.
#
# Part 1 (sim backend): 60 s at 1 kHz and 10 kHz (DURATION=…): compute time
# per cycle, wake-up latency p50/p99/max, overruns, dropped log samples.
#
# Part 1b (issue 13): the early wake-up (runtime.wake_early = 0 vs
# WAKE_EARLY_US, default 100 µs) side by side, REPEAT rounds: compute
# p50/p99 and the CPU time per cycle. SKIP_WAKE=1 skips it.
#
# Part 2a (issue 14): the work the safety contract adds per cycle, CPU only:
# one sensor frame decoded and checked, one command encoded, v1 vs v2
# (runtime/benches/frame_path.rs), p50/p99 side by side, ROUNDS rounds.
#
# Part 2b (udp backend against bridge-sim): the loop's compute-time
# p99 (wake → after the write: receive, decode, verify, every per-frame
# check, control, encode, send) side by side in one run, alternating, REPEAT
# times (default 3) at 1 kHz and 10 kHz, UDP_DURATION s each (default 10):
#   base    — the runtime before issue 14's frame checks and protocol v2
#             (commit $BASE, built once into target/bench-base), v1 (CRC);
#   v1      — this build, --insecure (per-frame checks, no MAC);
#   v2      — this build, protocol v2 (HMAC-SHA256 on every frame, checks).
# The issue's target: v2 p99 ≤ base p99 + 2 µs. Every run gets a tolerant
# supervisor (this measures timing, not safety on a loaded machine).
# SCHED_FIFO/mlockall are used when permitted; the runs print why not.
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION="${DURATION:-60}"
UDP_DURATION="${UDP_DURATION:-10}"
REPEAT="${REPEAT:-3}"
BASE="${BASE:-f1d5651}"
SKIP_SIM="${SKIP_SIM:-0}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
cargo build --release -p testlung-runtime --bin testlung >&2
BIN="$CARGO_TARGET_DIR/release/testlung"
OUT="$(mktemp -d)"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$OUT"' EXIT
echo "machine: $(nproc) cores, $(uname -r), load $(cut -d' ' -f1-3 /proc/loadavg)"
if [ "$SKIP_SIM" != 1 ]; then
  for RATE in 1000 10000; do
    echo "== sim backend, ${RATE} Hz, ${DURATION} s =="
    "$BIN" run --backend sim --rate "$RATE" --duration "$DURATION" --log "$OUT/bench_${RATE}.csv" --no-plots 2>&1 \
      | grep -E "warning|real time|wake-up|compute|overruns|dropped|stop:" || true
  done
fi

# ── part 1b (issue 13): the early wake-up, side by side ──
# runtime.wake_early = 0 (sleep to the deadline) vs W µs (wake W µs early, one
# warm-up evaluation of the controller, spin to the deadline), alternating,
# REPEAT rounds of WAKE_DURATION s at 1 kHz: compute p50/p99 and the
# process's CPU time per cycle (user + system, /usr/bin/time).
if [ "${SKIP_WAKE:-0}" != 1 ]; then
  WAKE_DURATION="${WAKE_DURATION:-20}"
  echo "== sim backend, 1 kHz, early wake-up (runtime.wake_early) side by side, ${WAKE_DURATION} s × ${REPEAT} =="
  for round in $(seq 1 "$REPEAT"); do
    for W in 0 ${WAKE_EARLY_US:-100}; do
      printf '[runtime]\nwake_early = %s\ndeadline_late = 1000\n' "$W" > "$OUT/wake_$W.toml"
      /usr/bin/time -f "%U %S" -o "$OUT/time_$W" "$BIN" run --config "$OUT/wake_$W.toml" --backend sim --rate 1000 \
        --duration "$WAKE_DURATION" --log "$OUT/wake_$W.csv" --no-plots > "$OUT/wake_$W.out" 2>&1 || true
      comp=$(grep -E "compute time" "$OUT/wake_$W.out" | sed 's/.*compute time µs: *//')
      cpu=$(awk -v n="$WAKE_DURATION" '{printf "%.2f", ($1 + $2) / (n * 1000) * 1e6}' "$OUT/time_$W")
      echo "round $round wake_early $W µs: compute $comp; CPU $cpu µs per cycle"
    done
  done
fi

# ── part 2a: the added per-cycle work alone (CPU only, no syscalls) ──
echo "== frame path: v1 (CRC) vs v2 (HMAC-SHA256), decode + check + encode per cycle =="
cargo bench -p testlung-runtime --bench frame_path 2>/dev/null | grep -E "round|over|frame path"

# ── part 2b: the whole udp loop ──
BASE_BIN="target/bench-base/release/testlung"
if [ ! -x "$BASE_BIN" ]; then
  echo "building the baseline $BASE into target/bench-base …" >&2
  SRC="$OUT/base-src"; mkdir -p "$SRC"
  git archive "$BASE" | tar -x -C "$SRC"
  CARGO_TARGET_DIR="$(pwd)/target/bench-base" cargo build --release --manifest-path "$SRC/Cargo.toml" -p testlung-runtime --bin testlung >&2
fi
head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' > "$OUT/bench.key"; chmod 600 "$OUT/bench.key"
TOL_BASE='[runtime.supervisor]
max_missed_in_row = 1000
frozen_cycles = 0'
TOL_NEW="$TOL_BASE
max_echo_age = 1000"

# one_run LABEL RATE → prints the compute p99 (µs)
one_run() {
  local label=$1 rate=$2 bin bridge_opt udp_opt tol
  case $label in
    base) bin=$BASE_BIN; bridge_opt=""; udp_opt=""; tol=$TOL_BASE ;;
    v1) bin=$BIN; bridge_opt="--insecure"; udp_opt="insecure = true"; tol=$TOL_NEW ;;
    v2) bin=$BIN; bridge_opt="--key-file $OUT/bench.key"; udp_opt="key_file = \"$OUT/bench.key\""; tol=$TOL_NEW ;;
  esac
  "$bin" bridge-sim --listen 127.0.0.1:0 --rate "$rate" --watchdog-ms 5000 $bridge_opt > "$OUT/bridge.out" &
  local bpid=$!
  local addr=""
  for _ in $(seq 100); do addr=$(sed -n 's/.*listening on //p' "$OUT/bridge.out"); [ -n "$addr" ] && break; sleep 0.05; done
  cat > "$OUT/$label.toml" <<TOML
[runtime]
backend = "udp"
deadline_late = 10000.0
deadline_overruns = 1000000
[runtime.udp]
bind = "127.0.0.1:0"
bridge = "$addr"
$udp_opt
$tol
TOML
  "$bin" run --config "$OUT/$label.toml" --rate "$rate" --duration "$UDP_DURATION" --log "$OUT/$label.csv" --no-plots > "$OUT/$label.out" 2>&1 || true
  kill -TERM $bpid 2>/dev/null || true; wait $bpid 2>/dev/null || true
  local p99 stop
  p99=$(sed -n 's/.*compute time µs: *p50 [0-9.]* *p99 \([0-9.]*\).*/\1/p' "$OUT/$label.out")
  stop=$(sed -n 's/^  stop: \([a-z_0-9]*\).*/\1/p' "$OUT/$label.out")
  echo "${p99:-NA} ${stop:-none}"
}

for RATE in 1000 10000; do
  echo "== udp backend against bridge-sim, ${RATE} Hz, ${UDP_DURATION} s × ${REPEAT}, compute p99 µs (stop reason) =="
  declare -A ALL=()
  for r in $(seq "$REPEAT"); do
    line="  round $r:"
    for label in base v1 v2; do
      res=$(one_run $label "$RATE")
      line+="  $label ${res% *} (${res#* })"
      ALL[$label]+="${res% *} "
    done
    echo "$line"
  done
  for label in base v1 v2; do
    echo "  $label: ${ALL[$label]}" | awk '{n=0; s=0; mn=1e9; mx=0; for(i=2;i<=NF;i++){ if($i!="NA"){n++; s+=$i; if($i<mn)mn=$i; if($i>mx)mx=$i} } printf "  %-4s p99 mean %.2f µs, spread %.2f … %.2f µs (%d runs)\n", $1, (n?s/n:0), (n?mn:0), (n?mx:0), n}'
  done
  unset ALL
done

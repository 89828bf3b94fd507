#!/usr/bin/env bash
# `testlung analyze` on a 24 h trace at 1 kHz (86.4 M rows): rows/s and peak RSS.
# Generates the CSV (examples/synthetic_trace.rs) to $TRACE (default
# /tmp/testlung_bench_24h.csv, ≈2.9 GB; removed at the end unless KEEP=1), then
# runs `/usr/bin/time -v target/release/testlung analyze` on it REPEAT times
# (default 3) and prints rows/s (wall and per CPU second) and the peak RSS of
# each run, and the spread. HOURS and RATE change the trace (default 24, 1000).
set -euo pipefail
cd "$(dirname "$0")/.."
HOURS="${HOURS:-24}"
RATE="${RATE:-1000}"
REPEAT="${REPEAT:-3}"
TRACE="${TRACE:-/tmp/testlung_bench_24h.csv}"
target="${CARGO_TARGET_DIR:-target}"
cargo build --release -q -p testlung-runtime
cargo build --release -q --example synthetic_trace
out="$(mktemp -d /tmp/testlung_bench_analyze.XXXXXX)"
cleanup() { rm -rf "$out"; if [ "${KEEP:-0}" != 1 ]; then rm -f "$TRACE"; fi; }
trap cleanup EXIT
echo "generating $TRACE: $HOURS h at $RATE Hz"
rows="$("$target/release/examples/synthetic_trace" "$HOURS" "$RATE" "$TRACE")"
echo "$rows rows, $(du -h "$TRACE" | cut -f1)"
results=()
for i in $(seq 1 "$REPEAT"); do
  /usr/bin/time -v "$target/release/testlung" analyze --trace "$TRACE" --segment pressure --plot-seconds 0 \
    --out "$out/an" >"$out/stdout" 2>"$out/time"
  wall="$(awk -F': ' '/Elapsed \(wall clock\)/ {n=split($2,a,":"); s=0; for(i=1;i<=n;i++) s=s*60+a[i]; print s}' "$out/time")"
  user="$(awk -F': ' '/User time/ {print $2}' "$out/time")"
  sys="$(awk -F': ' '/System time/ {print $2}' "$out/time")"
  rss="$(awk -F': ' '/Maximum resident set size/ {print $2}' "$out/time")"
  breaths="$(($(wc -l <"$out/an/breaths.csv") - 1))"
  line="$(awk -v r="$rows" -v w="$wall" -v u="$user" -v s="$sys" -v m="$rss" -v b="$breaths" -v i="$i" 'BEGIN {
    printf "run %d: %.2f s wall, %.2f s CPU: %.2f M rows/s wall, %.2f M rows per CPU s; peak RSS %.1f MB; %d breaths", i, w, u+s, r/w/1e6, r/(u+s)/1e6, m/1024, b }')"
  echo "$line"
  results+=("$(awk -v r="$rows" -v w="$wall" 'BEGIN {printf "%.3f", r/w/1e6}')")
done
printf '%s\n' "${results[@]}" | sort -n | awk '{a[NR]=$1} END {printf "rows/s wall over %d runs: min %.2f, median %.2f, max %.2f M\n", NR, a[1], a[int((NR+1)/2)], a[NR]}'
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"

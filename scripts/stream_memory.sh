#!/usr/bin/env bash
# Constant memory of a streamed run (issue 15): the peak RSS of `simulate`
# at 1e4 s and at 1e5 s (1e7 and 1e8 steps at 1 kHz; trace.csv every 100th
# step) must not grow with the run. Prints peak RSS, wall time and the
# trace's rows/s; fails if the 10× longer run needs more than 1.2× + 8 MB.
# Needs GNU time (/usr/bin/time). Takes about a minute.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p testlung-runtime
bin=target/release/testlung
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
declare -A rss
for d in 10000 100000; do
    /usr/bin/time -f "%M %e" -o "$tmp/time_$d" "$bin" simulate --duration "$d" --set sim.trace_every=100 --out "$tmp/out_$d" >"$tmp/log_$d"
    read -r kb secs <"$tmp/time_$d"
    rss[$d]=$kb
    rows=$(grep -o 'trace: [0-9]* rows' "$tmp/log_$d" | grep -o '[0-9]*' | head -1)
    size=$(stat -c %s "$tmp/out_$d/trace.csv")
    echo "duration $d s: peak RSS $kb kB, $secs s wall, trace.csv $rows rows ($size bytes), $(grep -o '[0-9]* rows/s' "$tmp/log_$d")"
    rm -rf "$tmp/out_$d"
done
limit=$(( rss[10000] * 12 / 10 + 8192 ))
if (( rss[100000] > limit )); then
    echo "FAIL: peak RSS grows with the run: ${rss[100000]} kB > $limit kB" >&2
    exit 1
fi
echo "ok: peak RSS ${rss[10000]} kB at 1e4 s, ${rss[100000]} kB at 1e5 s"

#!/usr/bin/env bash
# The main job: the paper's lung-model experiment with the embedded default
# settings (prints the metric table next to the paper's numbers, writes
# trace.csv, metrics.json, report.md and plots to out/lung-model/), then
# builds the FMU target/fmu/TestLung.fmu.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup_system.sh
cargo build --release -q -p testlung-runtime
"${CARGO_TARGET_DIR:-target}/release/testlung" experiment lung-model --out out/lung-model
scripts/build_fmu.sh
echo "FMU: ${CARGO_TARGET_DIR:-target}/fmu/TestLung.fmu"

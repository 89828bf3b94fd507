#!/usr/bin/env bash
# Every test: Rust unit and integration tests (release profile, so the
# numerics run fast), then the Python suite in a local venv with pinned
# versions (tests/python/requirements.txt).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup_system.sh
target="${CARGO_TARGET_DIR:-target}"
cargo build --release --workspace --bins
scripts/build_fmu.sh              # the packed FMUs (TestLung, Lag, Ventilator), used by the fmi-crate tests and the Python suite
cargo test --release --workspace
cargo bench --workspace --no-run
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/pip install -q --disable-pip-version-check -r tests/python/requirements.txt
TESTLUNG_BIN="$PWD/$target/release/testlung" TESTLUNG_FMU="$PWD/$target/fmu/TestLung.fmu" \
  TESTLUNG_LAG_FMU="$PWD/$target/fmu/Lag.fmu" TESTLUNG_VENTILATOR_FMU="$PWD/$target/fmu/Ventilator.fmu" \
  .venv/bin/python -m pytest -q tests/python

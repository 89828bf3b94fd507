#!/usr/bin/env bash
# Build target/fmu/TestLung.fmu (binaries/linux64/TestLung.so, modelDescription.xml,
# documentation/index.html, resources/). Honors CARGO_TARGET_DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
cargo build --release -p testlung-fmu --lib --bin pack
"$target/release/pack" --so "$target/release/libTestLung.so" --out "${1:-$target/fmu/TestLung.fmu}"

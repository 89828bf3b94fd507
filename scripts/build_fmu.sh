#!/usr/bin/env bash
# Build target/fmu/TestLung.fmu (binaries/linux64/TestLung.so, modelDescription.xml,
# documentation/index.html, resources/). Honors CARGO_TARGET_DIR.
# The release profile keeps line tables for profiling; the shipped .so is a
# copy with the debug sections stripped (binutils' objcopy, part of gcc's toolchain).
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
cargo build --release -p testlung-fmu --lib --bin pack
so="$target/release/libTestLung.so"
if command -v objcopy >/dev/null 2>&1; then
  mkdir -p "$target/fmu"
  objcopy --strip-debug "$so" "$target/fmu/TestLung.stripped.so"
  so="$target/fmu/TestLung.stripped.so"
fi
"$target/release/pack" --so "$so" --out "${1:-$target/fmu/TestLung.fmu}"

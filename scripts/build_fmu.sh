#!/usr/bin/env bash
# Build one .fmu per model into target/fmu/: TestLung.fmu, Lag.fmu and Ventilator.fmu
# (binaries/linux64/<Model>.so, modelDescription.xml, documentation/index.html,
# resources/). Each model's shared library is its cdylib crate fmu/cdylib/<Model>/.
# Honors CARGO_TARGET_DIR. With an argument, TestLung.fmu goes there instead.
# The release profile keeps line tables for profiling; the shipped .so is a
# copy with the debug sections stripped (binutils' objcopy, part of gcc's toolchain).
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
# one model per cdylib crate fmu/cdylib/<Model>/ (package testlung-fmu-<model>, library <Model>)
models=()
for d in fmu/cdylib/*/; do models+=("$(basename "$d")"); done
pkgs=()
for m in "${models[@]}"; do pkgs+=(-p "testlung-fmu-${m,,}"); done
cargo build --release "${pkgs[@]}" -p testlung-fmu --lib --bin pack
mkdir -p "$target/fmu"
for m in "${models[@]}"; do
  so="$target/release/lib$m.so"
  if command -v objcopy >/dev/null 2>&1; then
    objcopy --strip-debug "$so" "$target/fmu/$m.stripped.so"
    so="$target/fmu/$m.stripped.so"
  fi
  out="$target/fmu/$m.fmu"
  if [ "$m" = TestLung ] && [ $# -ge 1 ]; then out="$1"; fi
  "$target/release/pack" --model "$m" --so "$so" --out "$out"
done

#!/usr/bin/env bash
# Mutation testing of the core crate (`testlung`) with cargo-mutants.
# Installs the pinned cargo-mutants if it is missing (or another version is
# installed), then runs it on the core package; every argument is passed
# through to `cargo mutants`, e.g.
#   scripts/mutants.sh --shard 1/16                   # one round-robin shard
#   scripts/mutants.sh -f src/lung.rs -f src/metrics.rs
#   scripts/mutants.sh --list                         # the mutants, no builds
# Settings (exclusions, profile, sharding) live in .cargo/mutants.toml.
# A full run over src/ takes hours on 2 cores: not part of .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
version=27.1.0
if ! cargo mutants --version 2>/dev/null | grep -qx "cargo-mutants $version"; then
  echo "installing cargo-mutants $version" >&2
  cargo install --locked "cargo-mutants@$version"
fi
nextest=0.9.143
if ! cargo nextest --version 2>/dev/null | grep -q "^cargo-nextest $nextest"; then
  echo "installing cargo-nextest $nextest (the test tool of .cargo/mutants.toml)" >&2
  cargo install --locked "cargo-nextest@$nextest"
fi
exec cargo mutants -p testlung "$@"

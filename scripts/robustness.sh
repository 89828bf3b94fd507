#!/usr/bin/env bash
# The README's robustness table (issue 12): hinf, hinf-2dof and hinf-2dof-learn on rigs that
# differ from the design model, every cell's sampled-loop spectral radius and
# the three controllers' scores, as Markdown on stdout. Optional argument: seconds
# per lung-model run (default 300, the paper's experiment).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release -q -p testlung --example robustness -- "${1:-300}"

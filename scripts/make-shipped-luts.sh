#!/usr/bin/env bash
# Regenerates the scattering tables shipped with the library (crates/cumulus/luts/
# scattering-default.bin), which spare a first render the multi-minute precompute. Run it from
# the repository root whenever the test `the_shipped_scattering_tables_are_current` fails (an edit
# to the scattering passes' WGSL or their Rust changed the algorithm hash); about four minutes on
# two cores with the software GPU.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release -p cumulus --example make_shipped_luts -- crates/cumulus/luts/scattering-default.bin

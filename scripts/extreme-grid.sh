#!/usr/bin/env bash
# The full grid of extreme but valid scenes (crates/cumulus/tests/robustness.rs,
# `extreme_scenes_grid`): the product of each axis's ends and one value between, camera
# altitude 0.5 m, 1.5 km (in the layer), 100 km x pitch -89.9, 0, 89.9 x field of view 1 and 170
# degrees x sun -10, 5, 90 degrees x coverage 0, 0.5, 1 (162 scenes), each rendered with light
# occlusion and without, plus the lattice at its limit and sizes from 1 x 1 to the device's limit. Prints
# the counts (scenes, pixels, NaN/Inf, black pixels where the scene is not black, errors) and
# fails if any is non-zero. CI runs a sample of the same grid as part of `cargo test`.
# On the software GPU (2 cores) the full run takes about half an hour.
set -euo pipefail
cd "$(dirname "$0")/.."
CUMULUS_GRID=full cargo test --release -p cumulus --test robustness extreme_scenes_grid -- --nocapture "$@"

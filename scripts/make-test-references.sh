#!/usr/bin/env bash
# Regenerates the path-traced reference images the quality tests compare the renderer with
# (crates/cumulus-cli/tests/data/reference/PRESET.exr, each with a .json recording its spp, seed
# and scene; the droplets' forward peak truncated after the first scattering, the default of
# `cumulus reference`; the air below the clouds' top in their shadows, `--air shadowed`, which
# is what the renderer's light shafts model). Run from the repository root; takes a few minutes
# on two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
out=crates/cumulus-cli/tests/data/reference
mkdir -p "$out"
cargo build --release -p cumulus-cli
for preset in default sunset overcast flythrough above; do
    ./target/release/cumulus reference "scenes/$preset.toml" --size 64x36 --spp 256 --seed 1 --air shadowed -o "$out/$preset.exr"
done

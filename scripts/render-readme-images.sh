#!/usr/bin/env bash
# Renders the README's pictures of the presets (docs/images/PRESET.png, 1280x720, each scene as
# it is in scenes/; `above` is shadows_from_above.png). Run from the repository root after a
# change to what the renderer draws; a minute or two on two cores once the LUT cache is warm.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p cumulus-cli
for preset in default sunset flythrough overcast above humilis congestus stratocumulus developing; do
    name="$preset"
    if [ "$preset" = above ]; then name=shadows_from_above; fi
    ./target/release/cumulus render "scenes/$preset.toml" --size 1280x720 -o "docs/images/$name.png"
done

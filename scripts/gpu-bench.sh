#!/usr/bin/env bash
# One short benchmark run on a real GPU: `cumulus bench` of every preset at 1920x1080 and
# 3840x2160 with GPU timestamp queries. Writes OUT/bench.json (an array of every run's
# `cumulus bench --json`: adapter, per-pass medians, memory) and OUT/bench.md (a table of the
# frame times), each written whole or not at all. Run from anywhere; it builds the release binary
# unless CUMULUS names one.
#
# Settings (environment): OUT (default bench-gpu), PRESETS, SIZES ("1920x1080 3840x2160"),
# FRAMES (50), WARMUP (5), TIMER (timestamps; `auto` on a software GPU, whose timestamps do not
# bracket the work). The test suite runs it on the software GPU at 64x36.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-bench-gpu}
presets=${PRESETS:-"default sunset overcast flythrough above"}
sizes=${SIZES:-"1920x1080 3840x2160"}
frames=${FRAMES:-50}
warmup=${WARMUP:-5}
timer=${TIMER:-timestamps}
bin=${CUMULUS:-}
if [ -z "$bin" ]; then
    cargo build --release -p cumulus-cli
    bin=./target/release/cumulus
fi
mkdir -p "$out"

# A top-level field of one run's pretty-printed JSON (two-space indented), unquoted.
field() {
    sed -n "s/^  \"$2\": //p" "$1" | head -n 1 | sed 's/,$//; s/^"//; s/"$//'
}

runs=()
rows=()
for preset in $presets; do
    for size in $sizes; do
        run="$out/$preset-$size.json"
        "$bin" bench "scenes/$preset.toml" --size "$size" --frames "$frames" --warmup "$warmup" \
            --timer "$timer" --json > "$run.tmp"
        mv "$run.tmp" "$run"
        runs+=("$run")
        frame_ms=$(LC_ALL=C printf '%.2f' "$(field "$run" total_ms_median)")
        wall_ms=$(LC_ALL=C printf '%.2f' "$(field "$run" wall_ms_median)")
        rows+=("| $preset | $size | $frame_ms | $wall_ms | $(field "$run" timer) |")
    done
done

{
    echo "["
    for i in "${!runs[@]}"; do
        if [ "$i" -gt 0 ]; then echo ","; fi
        sed 's/^/  /' "${runs[$i]}"
    done
    echo "]"
} > "$out/bench.json.tmp"
mv "$out/bench.json.tmp" "$out/bench.json"

{
    echo "Adapter: $(field "${runs[0]}" adapter) ($(field "${runs[0]}" backend)); $frames frames after $warmup."
    echo
    echo "| preset | size | frame ms (sum of pass medians) | wall ms (median) | timer |"
    echo "|---|---|---|---|---|"
    printf '%s\n' "${rows[@]}"
} > "$out/bench.md.tmp"
mv "$out/bench.md.tmp" "$out/bench.md"
echo "wrote $out/bench.json and $out/bench.md"

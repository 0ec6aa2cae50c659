#!/usr/bin/env bash
# Instructions in the path tracer's integrator (`PathIntegrator::radiance` and all it calls), counted by
# callgrind, one thread: the Cornell box (cbox-rgb.xml at 64x64, 16 spp) and benches/mitsuba/bunny-path.xml (160x120,
# 2 spp). With --branches, also conditional branches and the simulated mispredictions (callgrind's simple
# predictor: a guide to which branches are coin tosses, not the processor's rate).
#
#   bash benches/callgrind/path.sh [--branches] [BINARY]
#
# env: RAYLAB_DATA (../shared).
set -euo pipefail
branches=""; if [ "${1:-}" = --branches ]; then branches=--branch-sim=yes; shift; fi
RAYLAB=${1:-./target/release/raylab}; SHARED=${RAYLAB_DATA:-../shared}
command -v valgrind >/dev/null || { echo "path.sh: valgrind is not installed" >&2; exit 1; }
cbox=$SHARED/scenes/mitsuba-data/scenes/cbox/cbox-rgb.xml
[ -f "$cbox" ] || { echo "path.sh: $cbox missing" >&2; exit 1; }
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
count() {
    valgrind --tool=callgrind $branches --callgrind-out-file="$tmp/out" --toggle-collect='*PathIntegrator*radiance*' \
        "$RAYLAB" render "$@" --threads 1 -q -o "$tmp/image.exr" >/dev/null 2>&1
    callgrind_annotate "$tmp/out" 2>/dev/null | awk '/Events shown/ {for (i = 3; i <= NF; i++) h[i - 2] = $i}
        /PROGRAM TOTALS/ {s = ""; for (i = 1; i <= NF; i++) if ($i ~ /^[0-9,]+$/) s = s " " h[++k] " " $i; print s}'
}
echo "cbox-rgb.xml 64x64 16 spp:$(count "$cbox" --spp 16 -D res=64)"
echo "bunny-path.xml 160x120 2 spp:$(count "$here/../mitsuba/bunny-path.xml" --spp 2 --width 160 --height 120)"

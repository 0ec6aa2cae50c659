#!/usr/bin/env bash
# Instructions in the path tracer's integrator (`PathIntegrator::radiance` and all it calls), counted by
# callgrind, one thread: the Cornell box (cbox-rgb.xml at 64x64, 16 spp) and the repository's
# benches/mitsuba/bunny-path.xml (160x120, 2 spp). With --branches, also conditional branches and callgrind's
# simulated mispredictions (a simple predictor: a guide to which branches are coin tosses, not the processor's
# rate).
#
#   bash benches/callgrind/path.sh [--branches] [BINARY]
#
# BINARY defaults to $RAYLAB, else ./target/release/raylab. env: RAYLAB_DATA (../shared).
set -euo pipefail
branches=""
case ${1:-} in
    -h|--help) sed -n 2,10p "$0"; exit 0;;
    --branches) branches=--branch-sim=yes; shift;;
esac
RAYLAB=${1:-${RAYLAB:-./target/release/raylab}}; SHARED=${RAYLAB_DATA:-../shared}
[ -x "$RAYLAB" ] || { echo "path.sh: $RAYLAB is not an executable (cargo build --release, or pass BINARY)" >&2; exit 1; }
command -v valgrind >/dev/null || { echo "path.sh: valgrind is not installed" >&2; exit 1; }
cbox=$SHARED/scenes/mitsuba-data/scenes/cbox/cbox-rgb.xml
[ -f "$cbox" ] || { echo "path.sh: $cbox missing (set RAYLAB_DATA)" >&2; exit 1; }
bunny=$(cd "$(dirname "$0")/.." && pwd)/mitsuba/bunny-path.xml
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
# Prints the event totals of one render into $tmp/line (a function run in the current shell, so failures stop
# the script).
count() {
    if ! valgrind --tool=callgrind $branches --callgrind-out-file="$tmp/out" \
        --toggle-collect='*PathIntegrator*radiance*' "$RAYLAB" render "$@" --threads 1 -q -o "$tmp/image.exr" \
        >/dev/null 2>"$tmp/err"; then
        cat "$tmp/err" >&2; exit 1
    fi
    callgrind_annotate "$tmp/out" 2>/dev/null | awk '/Events shown/ {for (i = 3; i <= NF; i++) h[i - 2] = $i}
        /PROGRAM TOTALS/ {s = ""; for (i = 1; i <= NF; i++) if ($i ~ /^[0-9,]+$/) s = s " " h[++k] " " $i; print s}' \
        >"$tmp/line"
    [ -s "$tmp/line" ] || { echo "path.sh: callgrind counted nothing in the integrator" >&2; exit 1; }
}
count "$cbox" --spp 16 -D res=64
echo "cbox-rgb.xml 64x64 16 spp:$(cat "$tmp/line")"
count "$bunny" --spp 2 --width 160 --height 120
echo "bunny-path.xml 160x120 2 spp:$(cat "$tmp/line")"

#!/usr/bin/env bash
# Traversal against Embree 4.4 on the rays of a Mitsuba scene made of triangle meshes (the path tracer's
# comparison scenes, e.g. the Cornell box): raylab writes the scene's standard diffuse and shadow ray sets
# (`raylab trace SCENE --write-rays --kind diffuse|shadow`), scene_mesh.py writes its triangles for the kit's
# harness, then both trace the same rays on one thread, alternating for ROUNDS rounds: Embree's rtcIntersect1
# and rtcOccluded1 against raylab's closest-hit and any-hit queries, one ray at a time (`--single-rays`). Each
# cell is the median over the rounds of the program's median of REPS passes, Mrays/s.
#
# Usage, from the checkout, after the kit's setup.sh has built OUT/bin/embree_rays and `cargo build --release`:
#   bash benches/embree/scene.sh SCENE.xml [OUT] [RAYLAB]
# OUT: $PEERS_OUT, else ./target/peers; RAYLAB: ./target/release/raylab. Environment: ROUNDS (5), REPS (9),
# PYTHON (a python with mitsuba installed; default python3), CPU (the CPU to pin to with taskset, default 1).
set -euo pipefail
SCENE=${1:?usage: bash benches/embree/scene.sh SCENE.xml [OUT] [RAYLAB]}
OUT=${2:-${PEERS_OUT:-./target/peers}}
RAYLAB=${3:-./target/release/raylab}
ROUNDS=${ROUNDS:-5}; REPS=${REPS:-9}; PYTHON=${PYTHON:-python3}; CPU=${CPU:-1}
[ -x "$OUT/bin/embree_rays" ] || { echo "scene.sh: no $OUT/bin/embree_rays; run ../shared/peers/embree/setup.sh $OUT" >&2; exit 1; }
[ -x "$RAYLAB" ] || { echo "scene.sh: $RAYLAB is not an executable (cargo build --release)" >&2; exit 1; }
[ -f "$SCENE" ] || { echo "scene.sh: no scene $SCENE" >&2; exit 1; }
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
"$PYTHON" "$here/scene_mesh.py" "$SCENE" "$tmp/mesh.bin" >&2
for kind in diffuse shadow; do "$RAYLAB" trace "$SCENE" --write-rays "$tmp/$kind.rays" --kind "$kind" >&2; done
pin() { if command -v taskset >/dev/null; then taskset -c "$CPU" "$@"; else "$@"; fi; }
# The median of the numbers on stdin.
median() { sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
field() { "$PYTHON" -c "import json, sys; d = json.load(sys.stdin); print($1)"; }
for kind in diffuse shadow; do
    for r in $(seq "$ROUNDS"); do
        pin "$OUT/bin/embree_rays" "$tmp/mesh.bin" tri 0 "$tmp/$kind.rays" 1 "$REPS" - >"$tmp/e.json"
        field "d['intersect1']['Mrays_per_s'], d['occluded1']['Mrays_per_s']" <"$tmp/e.json" >>"$tmp/embree-$kind"
        for q in closest any; do
            pin "$RAYLAB" trace "$SCENE" --rays "$tmp/$kind.rays" --threads 1 --runs "$REPS" --single-rays --query "$q" \
                --json "$tmp/r.json" >/dev/null
            field "d['Mrays_per_s']['median']" <"$tmp/r.json" >>"$tmp/raylab-$kind-$q"
        done
    done
done
echo "| rays | Embree rtcIntersect1 | raylab closest | ratio | Embree rtcOccluded1 | raylab any | ratio |"
echo "|---|--:|--:|--:|--:|--:|--:|"
for kind in diffuse shadow; do
    e1=$(cut -d' ' -f1 "$tmp/embree-$kind" | median); eo=$(cut -d' ' -f2 "$tmp/embree-$kind" | median)
    rc=$(median <"$tmp/raylab-$kind-closest"); ra=$(median <"$tmp/raylab-$kind-any")
    awk -v k="$kind" -v e1="$e1" -v rc="$rc" -v eo="$eo" -v ra="$ra" \
        'BEGIN {printf "| %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", k, e1, rc, rc / e1, eo, ra, ra / eo}'
done

#!/usr/bin/env bash
# Instructions per ray of one pass of `raylab trace` over one of the Embree kit's ray sets, counted by callgrind
# (deterministic, unlike the wall clock on a shared machine; valgrind has no AVX-512, so the avx2 path runs).
#
#   bash benches/callgrind/rays.sh MODEL tri|sphere primary|diffuse|shadow [extra raylab trace arguments]
#
# MODEL is bunny, armadillo or igea; shadow sets are traced as any-hit queries, the others as closest-hit ones.
# env: PEERS (the kit's output folder, ./target/peers), RAYLAB (./target/release/raylab), RAYLAB_MODELS
# (../shared/models). Example: `bash benches/callgrind/rays.sh bunny tri diffuse --single-rays`.
set -euo pipefail
if [ $# -lt 3 ]; then sed -n 2,9p "$0" >&2; exit 2; fi
model=$1; geom=$2; set_=$3; shift 3
RAYLAB=${RAYLAB:-./target/release/raylab}
# shellcheck source=../rays/case.sh
. "$(dirname "$0")/../rays/case.sh"
kit_case rays.sh "$model" "$geom" "$set_"
[ -x "$RAYLAB" ] || { echo "rays.sh: $RAYLAB is not an executable (cargo build --release, or set RAYLAB)" >&2; exit 1; }
command -v valgrind >/dev/null || { echo "rays.sh: valgrind is not installed" >&2; exit 1; }
count=$(python3 -c "import os,sys;print((os.path.getsize(sys.argv[1]) - 16) // 32)" "$rays")
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
# One structure: a repeated --accel would count two passes a ray.
if ! valgrind --tool=callgrind --callgrind-out-file="$tmp/out" --toggle-collect='*trace_pass*' "$RAYLAB" trace \
    "$mesh" "${spheres[@]}" --rays "$rays" --query $query --threads 1 --runs 1 --warmup 0 --builds 1 "$@" \
    >/dev/null 2>"$tmp/err"; then
    cat "$tmp/err" >&2; exit 1
fi
total=$(callgrind_annotate "$tmp/out" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}')
[ -n "$total" ] && [ "$total" -gt 0 ] || { echo "rays.sh: callgrind counted nothing in trace_pass" >&2; exit 1; }
echo "$model $geom $set_${*:+ $*}: $((total / count)) instructions a ray ($count rays)"

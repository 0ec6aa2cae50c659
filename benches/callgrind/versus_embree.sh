#!/usr/bin/env bash
# What raylab's and Embree's single-ray kernels do per ray on the same rays, counted by callgrind with its cache
# and branch simulation: instructions, data reads, simulated first-level misses and mispredicted branches, and
# the wide-node tests (raylab's own count; Embree's by benches/callgrind/blocks.py --node-test). Counts, not
# times: they say where two kernels differ, not by how much the clock does.
#
#   bash benches/callgrind/versus_embree.sh MODEL tri|sphere primary|diffuse|shadow [RAYS]
#
# One pass over RAYS rays (20000) of the kit's set, spread evenly over it: raylab's `trace` pass of closest-hit
# or any-hit queries on the avx2 path (ray building and hits included; the blocks listed are the single-ray
# kernel's, `query_avx2`), against Embree's `rtcIntersect1` or `rtcOccluded1`, whose harness runs a warm-up
# pass and one timed pass of each query (both counted, so its figures are divided by twice the rays). Primary
# sets are not like for like: raylab's pass groups rays of one origin into packets even when they are far
# apart, as here, and counts a packet's node tests. env: PEERS (the kit's folder, ./target/peers), RAYLAB
# (./target/release/raylab), RAYLAB_MODELS (../shared/models).
set -euo pipefail
if [ $# -lt 3 ]; then sed -n 2,14p "$0" >&2; exit 2; fi
model=$1; geom=$2; set_=$3; n=${4:-20000}
RAYLAB=${RAYLAB:-./target/release/raylab}
here=$(dirname "$0")
# shellcheck source=../rays/case.sh
. "$here/../rays/case.sh"
kit_case versus_embree.sh "$model" "$geom" "$set_"
peers=${PEERS:-./target/peers}
embree=$peers/bin/embree_rays
for tool in valgrind objdump; do
    command -v $tool >/dev/null || { echo "versus_embree.sh: $tool is not installed" >&2; exit 1; }
done
[ -x "$embree" ] || { echo "versus_embree.sh: $embree missing; run ../shared/peers/embree/setup.sh $peers" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
python3 - "$rays" "$tmp/rays" "$n" <<'EOF'
import struct, sys
src, dst, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
data = open(src, "rb").read()
total = struct.unpack_from("<Q", data, 8)[0]
n = min(n, total)
picked = b"".join(data[16 + 32 * (i * total // n):][:32] for i in range(n))
open(dst, "wb").write(data[:8] + struct.pack("<Q", n) + picked)
EOF
radius=0; [ "$geom" = sphere ] && radius=${spheres[2]}
entry=rtcIntersect1; [ "$query" = any ] && entry=rtcOccluded1
sim=(--cache-sim=yes --branch-sim=yes --dump-instr=yes)
valgrind --tool=callgrind "${sim[@]}" --callgrind-out-file="$tmp/raylab" --toggle-collect='*trace_pass*' \
    "$RAYLAB" trace "$mesh" "${spheres[@]}" --rays "$tmp/rays" --query "$query" --threads 1 --runs 1 --warmup 0 \
    --builds 1 >"$tmp/table" 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
valgrind --tool=callgrind "${sim[@]}" --callgrind-out-file="$tmp/embree" --toggle-collect="$entry" \
    "$embree" "$peers/$model.bin" "$geom" "$radius" "$tmp/rays" 1 1 - >/dev/null 2>"$tmp/err" \
    || { cat "$tmp/err" >&2; exit 1; }
# Embree's kernel is the function its entry point calls (the library has no symbols for it).
kernel=$(python3 "$here/blocks.py" --callee "$tmp/embree" "$entry")
library=$(grep -m1 -oE '/[^ ]*libembree4[^ ]*' "$tmp/embree")
echo "== raylab ($model $geom $set_, $n rays)"
python3 "$here/blocks.py" "$tmp/raylab" "$RAYLAB" query_avx2 --per "$n"
# raylab counts its node slots itself (eight a wide node).
awk -F'|' '$2 ~ /^ *bvh *$/ {printf "node tests: %.2f (raylab trace'"'"'s count)\n", $8 / 8}' "$tmp/table"
echo "== Embree $entry ($model $geom $set_, $n rays, two passes)"
python3 "$here/blocks.py" "$tmp/embree" "$library" "$kernel" --per $((2 * n)) --node-test

#!/usr/bin/env bash
# Alternating rounds of `raylab trace` on one of the Embree kit's ray sets, for two or more builds of raylab: each
# round runs every binary once (the best of --runs 9 passes) and the median over the rounds is printed per binary.
# On a shared machine only alternating runs compare; read the difference against the spread of the rounds.
#
#   bash benches/rays/alternate.sh ROUNDS "MODEL tri|sphere primary|diffuse|shadow [trace args]" BINARY...
#
# env: PEERS (./target/peers), RAYLAB_MODELS (../shared/models).
# Example: bash benches/rays/alternate.sh 5 "bunny tri diffuse --threads 1" /tmp/before target/release/raylab
set -euo pipefail
if [ $# -lt 3 ]; then sed -n 2,9p "$0" >&2; exit 2; fi
rounds=$1; read -r model geom set_ extra <<<"$2"; shift 2
PEERS=${PEERS:-./target/peers}; MODELS=${RAYLAB_MODELS:-../shared/models}
[ -f "$PEERS/cases.json" ] || { echo "alternate.sh: $PEERS/cases.json missing; run ../shared/peers/embree/setup.sh $PEERS" >&2; exit 1; }
radius=$(python3 -c "import json,sys;print(repr(json.load(open(sys.argv[1]))[sys.argv[2]]['radius']))" "$PEERS/cases.json" "$model")
rays=$PEERS/$model-$set_.rays; [ "$set_" != primary ] && rays=$PEERS/$model-$set_-$geom.rays
query=closest; [ "$set_" = shadow ] && query=any
mesh=$MODELS/$model.obj; [ "$model" = igea ] && mesh=$MODELS/igea.ply
spheres=(); [ "$geom" = sphere ] && spheres=(--spheres --radius "$radius")
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
for _ in $(seq "$rounds"); do
    i=0
    for bin in "$@"; do
        # shellcheck disable=SC2086
        "$bin" trace "$mesh" "${spheres[@]}" --rays "$rays" --query $query --runs 9 $extra --json "$tmp/run.json" >/dev/null 2>"$tmp/err" ||
            { cat "$tmp/err" >&2; exit 1; }
        python3 -c "import json,sys;print(json.load(open(sys.argv[1]))['structures'][0]['Mrays_per_s']['max'])" "$tmp/run.json" >>"$tmp/$i"
        i=$((i + 1))
    done
done
i=0
for bin in "$@"; do
    sort -g "$tmp/$i" | awk -v b="$bin" '{a[NR] = $1} END {printf "%s: median %.3f Mrays/s (min %.3f, max %.3f, %d rounds)\n", b, a[int((NR + 1) / 2)], a[1], a[NR], NR}'
    i=$((i + 1))
done

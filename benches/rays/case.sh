# Sourced by the scripts that run `raylab trace` on one of the Embree kit's cases (benches/rays/alternate.sh,
# benches/callgrind/rays.sh): `kit_case NAME MODEL GEOM SET` checks the case (NAME prefixes the messages) and sets
# `mesh`, `rays`, `query` and the array `spheres` (the `--spheres --radius R` arguments, or none), from PEERS (the
# kit's output folder, ./target/peers) and RAYLAB_MODELS (../shared/models).
kit_case() {
    local name=$1 model=$2 geom=$3 set_=$4
    local peers=${PEERS:-./target/peers} models=${RAYLAB_MODELS:-../shared/models}
    case $model in bunny|armadillo|igea) ;; *) echo "$name: model must be bunny, armadillo or igea, not '$model'" >&2; exit 2;; esac
    case $geom in tri|sphere) ;; *) echo "$name: geometry must be tri or sphere, not '$geom'" >&2; exit 2;; esac
    case $set_ in primary|diffuse|shadow) ;; *) echo "$name: set must be primary, diffuse or shadow, not '$set_'" >&2; exit 2;; esac
    [ -f "$peers/cases.json" ] || { echo "$name: $peers/cases.json missing; run ../shared/peers/embree/setup.sh $peers" >&2; exit 1; }
    local radius
    radius=$(python3 -c "import json,sys;print(repr(json.load(open(sys.argv[1]))[sys.argv[2]]['radius']))" "$peers/cases.json" "$model")
    rays=$peers/$model-$set_.rays; [ "$set_" != primary ] && rays=$peers/$model-$set_-$geom.rays
    query=closest; [ "$set_" = shadow ] && query=any
    mesh=$models/$model.obj; [ "$model" = igea ] && mesh=$models/igea.ply
    spheres=(); [ "$geom" = sphere ] && spheres=(--spheres --radius "$radius")
    return 0
}

#!/usr/bin/env bash
# Alternating rounds of `raylab trace` on one of the Embree kit's ray sets, for two or more builds of raylab: each
# round runs every binary once (the best of --runs 9 passes), in forward order on odd rounds and reverse order on
# even ones, after one untimed warm-up round; the median over the rounds, and the mean of the three best rounds,
# are printed per binary. On a shared machine only alternating runs compare; read the difference against the
# spread of the rounds. Where the machine runs at two speeds for seconds at a time (a busy neighbour on the
# host), the top three of many short rounds (CPU pinned) is the steadier figure.
#
#   bash benches/rays/alternate.sh ROUNDS "MODEL tri|sphere primary|diffuse|shadow [trace args]" BINARY...
#
# env: PEERS (./target/peers), RAYLAB_MODELS (../shared/models), CPU (pin every run to this CPU with taskset).
# Example: bash benches/rays/alternate.sh 5 "bunny tri diffuse --threads 1" /tmp/before target/release/raylab
set -euo pipefail
if [ $# -lt 3 ]; then sed -n 2,10p "$0" >&2; exit 2; fi
rounds=$1; read -r -a spec <<<"$2"; shift 2
[[ $rounds =~ ^[1-9][0-9]*$ ]] || { echo "alternate.sh: ROUNDS must be a positive integer, not '$rounds'" >&2; exit 2; }
[ ${#spec[@]} -ge 3 ] || { echo "alternate.sh: the case must be \"MODEL tri|sphere primary|diffuse|shadow [args]\"" >&2; exit 2; }
model=${spec[0]}; geom=${spec[1]}; set_=${spec[2]}; extra=("${spec[@]:3}")
# shellcheck source=case.sh
. "$(dirname "$0")/case.sh"
kit_case alternate.sh "$model" "$geom" "$set_"
bins=("$@")
pin=(); [ -n "${CPU:-}" ] && pin=(taskset -c "$CPU")
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
# One run of binary number $1, its best pass appended to $tmp/$1 unless $2 is "warm-up".
run() {
    "${pin[@]}" "${bins[$1]}" trace "$mesh" "${spheres[@]}" --rays "$rays" --query $query --runs 9 --builds 1 "${extra[@]}" \
        --json "$tmp/run.json" >/dev/null 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
    [ "${2:-}" = warm-up ] && return
    python3 -c "import json,sys;print(json.load(open(sys.argv[1]))['structures'][0]['Mrays_per_s']['max'])" \
        "$tmp/run.json" >>"$tmp/$1"
}
for i in "${!bins[@]}"; do run "$i" warm-up; done
for r in $(seq "$rounds"); do
    order=("${!bins[@]}"); [ $((r % 2)) -eq 0 ] && order=($(printf '%s\n' "${!bins[@]}" | sort -rn))
    for i in "${order[@]}"; do run "$i"; done
done
for i in "${!bins[@]}"; do
    sort -g "$tmp/$i" | awk -v b="${bins[$i]}" '{a[NR] = $1}
        END {m = NR % 2 ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2;
             k = NR < 3 ? NR : 3; for (j = NR - k + 1; j <= NR; j++) top += a[j];
             printf "%s: median %.3f Mrays/s, top three %.3f (min %.3f, max %.3f, %d rounds)\n", b, m, top / k, a[1], a[NR], NR}'
done

#!/usr/bin/env bash
# Build times of raylab's `bvh` and `lbvh` against Embree 4.4's on the Embree kit's meshes
# (../shared/peers/embree): one row per model, primitive kind (triangles; one sphere per vertex at the kit's
# radius) and thread count, each program run in turn in every round (Embree's harness first, then each raylab
# binary given, in reverse order on even rounds; each raylab structure's builds in a process of their own, so that
# one structure's builds do not leave the allocator's state to the next's), so that all of them see the machine in
# the same state. A cell is the median over the rounds of a
# program's median build (`embree_rays ... THREADS BUILDS`, timed from rtcNewScene to rtcCommitScene; `raylab
# trace --builds BUILDS`, timed from the first pass to the primitives in leaf order). The rays traced after the
# builds are the first 1,000 primary rays of the bunny (the builds do not depend on them).
#
# Usage, from the checkout, after the kit's setup.sh has prepared OUT and `cargo build --release`:
#   bash benches/embree/builds.sh [OUT] [RAYLAB...]     (OUT: $PEERS_OUT, else ./target/peers)
# RAYLAB: the raylab binaries to compare (default ./target/release/raylab; give two to set a change beside its
# base). Environment: ROUNDS (3), BUILDS (5), MODELS ("bunny armadillo igea"), THREADS ("1 2"), RAYLAB_MODELS
# (../shared/models). Prints a Markdown table; the raw rows go to OUT/builds.jsonl.
set -euo pipefail
OUT=${1:-${PEERS_OUT:-./target/peers}}
[ $# -gt 0 ] && shift
[ -x "$OUT/bin/embree_rays" ] && [ -f "$OUT/cases.json" ] && [ -f "$OUT/bunny-primary.rays" ] || {
  echo "builds.sh: $OUT is not set up; run: bash ../shared/peers/embree/setup.sh $OUT" >&2
  exit 1
}
BINS=("$@")
[ ${#BINS[@]} -gt 0 ] || BINS=(./target/release/raylab)
for b in "${BINS[@]}"; do
  [ -x "$b" ] || { echo "builds.sh: $b is not an executable (cargo build --release)" >&2; exit 1; }
done
MODELS_DIR=${RAYLAB_MODELS:-../shared/models}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# The first 1,000 rays of the bunny's primary set, the count in the header changed to match.
python3 - "$OUT/bunny-primary.rays" "$tmp/few.rays" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
n = min(1000, struct.unpack_from("<Q", data, 8)[0])
open(sys.argv[2], "wb").write(data[:8] + struct.pack("<Q", n) + data[16:16 + 32 * n])
PY
rows=$OUT/builds.jsonl
: >"$rows"
for round in $(seq "${ROUNDS:-3}"); do
  for m in ${MODELS:-bunny armadillo igea}; do
    mesh=""
    for f in "$MODELS_DIR/$m".obj "$MODELS_DIR/$m".ply; do [ -f "$f" ] && mesh=$f && break; done
    [ -n "$mesh" ] || { echo "builds.sh: no $m.obj or $m.ply in $MODELS_DIR" >&2; exit 1; }
    radius=$(python3 -c "import json, sys; print(json.load(open(sys.argv[1]))[sys.argv[2]]['radius'])" "$OUT/cases.json" "$m")
    for geom in tri sphere; do
      spheres=()
      [ "$geom" = sphere ] && spheres=(--spheres --radius "$radius")
      for t in ${THREADS:-1 2}; do
        embree=$("$OUT/bin/embree_rays" "$OUT/$m.bin" "$geom" "$radius" "$tmp/few.rays" "$t" "${BUILDS:-5}" - |
          python3 -c "import json, sys; print(json.load(sys.stdin)['build_ms']['median'])")
        line="{\"round\": $round, \"model\": \"$m\", \"geometry\": \"$geom\", \"threads\": $t, \"embree\": $embree"
        # Each structure in a process of its own (a process's builds leave its allocator in a state the next
        # structure's builds would inherit), the binaries in forward order on odd rounds and reverse on even ones.
        order=()
        for k in "${!BINS[@]}"; do
          if [ $((round % 2)) = 0 ]; then order=("$k" "${order[@]}"); else order+=("$k"); fi
        done
        for k in "${order[@]}"; do
          for accel in bvh lbvh; do
            "${BINS[$k]}" trace "$mesh" "${spheres[@]}" --rays "$tmp/few.rays" --runs 1 --builds "${BUILDS:-5}" \
              --threads "$t" --accel "$accel" --json "$tmp/trace.json" >/dev/null 2>"$tmp/err" ||
              { cat "$tmp/err" >&2; exit 1; }
            ms=$(python3 -c "
import json, sys
b = json.load(open(sys.argv[1]))['structures'][0]['build_ms']
print(b['median'] if isinstance(b, dict) else b)" "$tmp/trace.json")
            line="$line, \"$accel$k\": $ms"
          done
        done
        echo "$line}" >>"$rows"
      done
    done
  done
done
python3 - "$rows" "${#BINS[@]}" <<'PY'
import json, statistics, sys
rows, nbins = [json.loads(l) for l in open(sys.argv[1])], int(sys.argv[2])
cases = {}
for r in rows:
    cases.setdefault((r["model"], r["geometry"], r["threads"]), []).append(r)
med = lambda rs, k: statistics.median(r[k] for r in rs)
head = ["model", "prims", "thr", "Embree ms"]
for a in ("bvh", "lbvh"):
    head += [f"{a} ms ({k + 1})" for k in range(nbins)] + [f"{a} / Embree ({nbins})"]
print("| " + " | ".join(head) + " |")
print("|" + "---|" * 3 + "--:|" * (len(head) - 3))
for (m, g, t), rs in cases.items():
    e = med(rs, "embree")
    cells = [m, g, str(t), f"{e:.1f}"]
    for a in ("bvh", "lbvh"):
        cells += [f"{med(rs, f'{a}{k}'):.1f}" for k in range(nbins)] + [f"{med(rs, f'{a}{nbins - 1}') / e:.2f}"]
    print("| " + " | ".join(cells) + " |")
print(f"\n{len(rows) // max(len(cases), 1)} round(s); binaries: {nbins} (the ratio is the last one's).")
PY

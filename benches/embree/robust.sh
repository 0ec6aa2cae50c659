#!/usr/bin/env bash
# The Embree kit's comparison (../shared/peers/embree/compare.sh) against Embree in its robust mode:
# RTC_SCENE_FLAG_ROBUST, Embree's conservative box tests and watertight triangle tests, the guarantees every
# raylab query has (its default mode, which compare.sh measures, has neither). The kit's harness is compiled
# once more with that one flag set on its scene; the meshes, ray sets, rounds and table are the kit's.
#
# Usage, from the checkout, after the kit's setup.sh has prepared OUT and `cargo build --release`:
#   bash benches/embree/robust.sh [OUT] [MODEL...]     (OUT: $PEERS_OUT, else ./target/peers)
# Same environment as compare.sh (MODELS, THREADS, ROUNDS, REPS, IDLE_WAIT, ACCEL, RAYLAB). Writes
# OUT-robust/compare.md (OUT-robust links to OUT's data and holds the robust harness and its runs).
set -euo pipefail
KIT=$(cd "${EMBREE_KIT:-$(dirname "$0")/../../../shared/peers/embree}" && pwd)
OUT=${1:-${PEERS_OUT:-./target/peers}}
[ $# -gt 0 ] && shift
[ -x "$OUT/venv/bin/python" ] && [ -f "$OUT/cases.json" ] || {
  echo "robust.sh: $OUT is not set up; run: bash $KIT/setup.sh $OUT" >&2
  exit 1
}
OUT=$(cd "$OUT" && pwd)
ROBUST=$OUT-robust
mkdir -p "$ROBUST/bin"
# Links from an earlier run go first (OUT may have changed); -T refuses to link into a real directory.
find "$ROBUST" -maxdepth 1 -type l -delete
for f in "$OUT"/*; do
  case $(basename "$f") in
    bin | runs | compare.md | compare.jsonl) ;;
    *) ln -sfnT "$f" "$ROBUST/$(basename "$f")" ;;
  esac
done
LIB=$("$OUT/venv/bin/python" - <<'PY'
import glob, os, embreex
libs = glob.glob(os.path.join(os.path.dirname(embreex.__file__), "..", "embreex.libs", "libembree4-*.so.4"))
print(os.path.realpath(libs[0]) if libs else "")
PY
)
[ -n "$LIB" ] || { echo "robust.sh: libembree4 not found in $OUT/venv" >&2; exit 1; }
SRC=$ROBUST/bin/embree_rays_robust.c
sed 's/^\( *\)scene = rtcNewScene(dev);/&\n\1rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);/' "$KIT/embree_rays.c" >"$SRC"
grep -q "rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);" "$SRC" || {
  echo "robust.sh: $KIT/embree_rays.c no longer creates its scene as expected; nothing patched" >&2
  exit 1
}
gcc -O3 -march=native -std=c11 -Wall -Wextra -pthread -I"$OUT/include" "$SRC" "$LIB" \
  -Wl,-rpath,"$(dirname "$LIB")" -lm -o "$ROBUST/bin/embree_rays"
bash "$KIT/compare.sh" "$ROBUST" "$@"
sed -i '1s/Embree 4\.4\.0/Embree 4.4.0 with RTC_SCENE_FLAG_ROBUST/' "$ROBUST/compare.md"
echo "robust.sh: table in $ROBUST/compare.md"

#!/usr/bin/env bash
# Reproduces the acceleration-structure figures of BENCHMARKS.md: the built-in sphereflake at level 5 (66,430
# spheres), 640x480, 2 samples per pixel, every structure, on all cores; `none` is rendered on an evenly spread
# 1 % of the pixels (64x48 with the same camera) and its render time scaled by 100. Then the build of 1,000,000
# random spheres. Each figure is the median of RUNS runs (default 3).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/raylab
runs=${RUNS:-3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
accels=$($bin accels | grep -v '^ ' | cut -d: -f1)

median() { python3 -c 'import sys,statistics; print(statistics.median(float(x) for x in sys.argv[1:]))' "$@"; }
field() { python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(eval("d"+sys.argv[2]))' "$1" "$2"; }

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
printf '| structure | build s | render s | rays | Mrays/s | nodes/ray | tests/ray |\n'
printf '|---|---:|---:|---:|---:|---:|---:|\n'
declare -A render
for a in $accels; do
  size=(--width 640 --height 480); scale=1
  if [ "$a" = none ]; then size=(--width 64 --height 48); scale=100; fi
  b=(); r=()
  for i in $(seq "$runs"); do
    $bin render -q -D level=5 "${size[@]}" --spp 2 --accel "$a" -o "$tmp/$a.png" --stats-json "$tmp/$a.json"
    b+=("$(field "$tmp/$a.json" '["phases"]["build"]')")
    r+=("$(field "$tmp/$a.json" '["phases"]["render"]')")
  done
  rs=$(python3 -c "print($(median "${r[@]}") * $scale)")
  render[$a]=$rs
  rays=$(python3 -c "print(int($(field "$tmp/$a.json" '["rays"]["total"]') * $scale))")
  printf '| %s%s | %.3f | %.3f | %s | %.2f | %.1f | %.1f |\n' "$a" "$( [ $scale = 1 ] || echo ' (1 % of pixels, x100)')" \
    "$(median "${b[@]}")" "$rs" "$rays" "$(python3 -c "print($rays / $rs / 1e6)")" \
    "$(field "$tmp/$a.json" '["accel_stats"]["nodes_visited_per_ray"]')" \
    "$(field "$tmp/$a.json" '["accel_stats"]["intersection_tests_per_ray"]')"
done
echo
for a in $accels; do
  printf '%s render time / bvh render time: %.3f\n' "$a" "$(python3 -c "print(${render[$a]} / ${render[bvh]})")"
done
echo
echo "1,000,000 random spheres (--scene random -D count=1000000), build seconds, median of $runs:"
for a in $accels; do
  [ "$a" = none ] && continue
  b=()
  for i in $(seq "$runs"); do
    $bin render -q --scene random -D count=1000000 --width 8 --height 8 --spp 1 --accel "$a" -o "$tmp/r.png" --stats-json "$tmp/r.json"
    b+=("$(field "$tmp/r.json" '["phases"]["build"]')")
  done
  printf '  %-8s %.3f s\n' "$a" "$(median "${b[@]}")"
done

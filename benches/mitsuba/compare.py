"""Times raylab's path tracer beside Mitsuba 3 (scalar_rgb and llvm_ad_rgb) on the same scenes, resolution,
samples per pixel and threads, alternating the renderers in each round, and prints a Markdown table of the
median render times and their ratios (BENCHMARKS.md, "raylab against Mitsuba 3").

Run from the checkout, with Mitsuba installed (`pip install mitsuba`) and raylab built (`cargo build --release`):

    python benches/mitsuba/compare.py [--rounds 5] [--threads 2] [--raylab target/release/raylab]
                                      [--accel-param KEY=VALUE ...]

`--accel-param` is passed on to raylab (e.g. `traversal_cost=1` for the BVH's SAH). After the time table comes
one of raylab's rays per second by kind (camera, shadow, BSDF-sampled), from the `--stats-json` of its median
run.

Mitsuba's `llvm_ad_rgb` variant needs LLVM: on Debian, `apt install libllvm19` and
`DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1`; without it that column is left out.
Render time is the render alone: Mitsuba's `mi.render` after a warm-up render (the LLVM variant compiles its
kernels on the first one), raylab's render phase (`--stats-json`), scene loading excluded for both.
"""
import argparse, json, os, statistics, subprocess, sys, tempfile, time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SHARED = os.environ.get("RAYLAB_DATA", os.path.join(ROOT, "..", "shared"))
SCENES = [
    ("cbox-rgb.xml, 256x256, 64 spp", os.path.join(SHARED, "scenes/mitsuba-data/scenes/cbox/cbox-rgb.xml"), 64),
    ("bunny triangles, 640x480, 16 spp, depth 8", os.path.join(HERE, "bunny-path.xml"), 16),
    # The bunny scene without the bunny: its time is the paths' cost apart from the mesh, so the difference
    # between the two rows is each renderer's traversal of the bunny.
    ("the same without the bunny (floor-path.xml)", os.path.join(HERE, "floor-path.xml"), 16),
]

MITSUBA = r'''
import sys, time, mitsuba as mi
variant, path, spp, threads, rounds = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
mi.set_variant(variant)
import drjit as dr
dr.set_thread_count(threads)  # the pool both variants render on
scene = mi.load_file(path)
def once():
    t = time.perf_counter()
    img = mi.render(scene, spp=spp, seed=1)
    dr.eval(img)
    dr.sync_thread()
    return time.perf_counter() - t
once()
for _ in range(rounds):
    print(once(), flush=True)
'''


def mitsuba_times(variant, path, spp, threads, runs):
    out = subprocess.run([sys.executable, "-c", MITSUBA, variant, path, str(spp), str(threads), str(runs)],
                         capture_output=True, text=True)
    if out.returncode != 0:
        return None, out.stderr.strip().splitlines()[-1:] or ["failed"]
    return [float(x) for x in out.stdout.split()], None


def raylab_runs(binary, path, spp, threads, runs, accel_params):
    """The statistics (`--stats-json`) of `runs` renders, after one that warms the caches."""
    out = []
    extra = [a for kv in accel_params for a in ("--accel-param", kv)]
    with tempfile.TemporaryDirectory() as d:
        for _ in range(runs + 1):
            stats = os.path.join(d, "stats.json")
            subprocess.run([binary, "render", path, "--spp", str(spp), "--threads", str(threads), "-q",
                            "-o", os.path.join(d, "out.exr"), "--stats-json", stats] + extra, check=True)
            with open(stats) as f:
                out.append(json.load(f))
    return out[1:]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--raylab", default=os.path.join(ROOT, "target/release/raylab"))
    ap.add_argument("--accel-param", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    llvm = bool(os.environ.get("DRJIT_LIBLLVM_PATH"))
    print(f"| scene | raylab path | Mitsuba scalar_rgb | Mitsuba llvm_ad_rgb | scalar / raylab | llvm / raylab |")
    print("|---|--:|--:|--:|--:|--:|")
    rates = []
    for name, path, spp in SCENES:
        r, s, l, runs = [], [], [], []
        for _ in range(a.rounds):
            # One run of each per round, alternating, so that a change in the machine's speed hits all alike.
            runs += raylab_runs(a.raylab, path, spp, a.threads, 1, a.accel_param)
            r.append(runs[-1]["phases"]["render"])
            t, err = mitsuba_times("scalar_rgb", path, spp, a.threads, 1)
            s += t or []
            if llvm:
                t, err = mitsuba_times("llvm_ad_rgb", path, spp, a.threads, 1)
                l += t or []
        med = lambda xs: statistics.median(xs) if xs else float("nan")
        mr, ms, ml = med(r), med(s), med(l)
        print(f"| {name} | {mr:.3f} s | {ms:.3f} s | {ml:.3f} s | {ms / mr:.2f}x | {ml / mr:.2f}x |", flush=True)
        median_run = sorted(runs, key=lambda x: x["phases"]["render"])[len(runs) // 2]
        rates.append((name, median_run))
    print()
    print("| scene (raylab, median run) | camera rays/s | shadow rays/s | BSDF rays/s | all rays/s | rays |")
    print("|---|--:|--:|--:|--:|--:|")
    for name, st in rates:
        k = st["rays_per_second_by_kind"]
        m = lambda x: f"{x / 1e6:.2f} M"
        print(f"| {name} | {m(k['camera'])} | {m(k['shadow'])} | {m(k['bsdf'])} | {m(st['rays_per_second'])} | "
              f"{st['rays']['total']:,} |")


if __name__ == "__main__":
    main()

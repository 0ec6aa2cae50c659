"""Times raylab's path tracer beside Mitsuba 3 (scalar_rgb and llvm_ad_rgb) on the same scenes, resolution,
samples per pixel and threads, alternating the renderers in each round, and prints a Markdown table of the
median render times and their ratios (BENCHMARKS.md, "raylab against Mitsuba 3").

Run from the checkout, with Mitsuba installed (`pip install mitsuba`) and raylab built (`cargo build --release`):

    python benches/mitsuba/compare.py [--rounds 5] [--threads 2] [--raylab target/release/raylab]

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


def raylab_times(binary, path, spp, threads, runs):
    times = []
    with tempfile.TemporaryDirectory() as d:
        for _ in range(runs + 1):
            stats = os.path.join(d, "stats.json")
            subprocess.run([binary, "render", path, "--spp", str(spp), "--threads", str(threads), "-q",
                            "-o", os.path.join(d, "out.exr"), "--stats-json", stats], check=True)
            with open(stats) as f:
                times.append(json.load(f)["phases"]["render"])
    return times[1:]  # the first run warms the caches


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--raylab", default=os.path.join(ROOT, "target/release/raylab"))
    a = ap.parse_args()
    llvm = bool(os.environ.get("DRJIT_LIBLLVM_PATH"))
    print(f"| scene | raylab path | Mitsuba scalar_rgb | Mitsuba llvm_ad_rgb | scalar / raylab | llvm / raylab |")
    print("|---|--:|--:|--:|--:|--:|")
    for name, path, spp in SCENES:
        r, s, l = [], [], []
        for _ in range(a.rounds):
            # One run of each per round, alternating, so that a change in the machine's speed hits all alike.
            r += raylab_times(a.raylab, path, spp, a.threads, 1)
            t, err = mitsuba_times("scalar_rgb", path, spp, a.threads, 1)
            s += t or []
            if llvm:
                t, err = mitsuba_times("llvm_ad_rgb", path, spp, a.threads, 1)
                l += t or []
        med = lambda xs: statistics.median(xs) if xs else float("nan")
        mr, ms, ml = med(r), med(s), med(l)
        print(f"| {name} | {mr:.3f} s | {ms:.3f} s | {ml:.3f} s | {ms / mr:.2f}x | {ml / mr:.2f}x |", flush=True)


if __name__ == "__main__":
    main()

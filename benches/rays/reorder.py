"""Writes a ray file (the kit's format: 8-byte magic, uint64 count, then ox oy oz tmin dx dy dz tmax as float32)
with its rays reordered, to measure how the packet traversal copes with batches the way a ray-sorting renderer
would hand them over (BENCHMARKS.md, "Packets of incoherent rays"). Needs numpy (the Embree kit's venv has it).

    python benches/rays/reorder.py IN OUT --key origin|octant-origin|direction-origin|coarse-direction-origin

Keys: `origin`, the Morton code of the origin (10 bits an axis over the origins' box); `octant-origin`, the
direction's octant, then the origin's code; `direction-origin`, the Morton code of the unit direction, then the
origin's; `coarse-direction-origin`, the direction code's top 9 bits, then the origin's. Ties keep file order.
"""
import argparse
import os

import numpy as np

from common import read_rays


def morton(p):
    """Morton codes over the box of the finite points (a non-finite coordinate is clamped into it)."""
    finite = np.isfinite(p).all(axis=1)
    box = p[finite] if finite.any() else np.zeros((1, 3), dtype=p.dtype)
    lo, hi = box.min(0), box.max(0)
    p = np.clip(np.nan_to_num(p, nan=0.0), lo, hi)
    q = ((p - lo) / np.where(hi > lo, hi - lo, 1.0) * 1023).astype(np.uint64)

    def spread(x):
        x = x & 0x3FF
        x = (x | (x << 16)) & 0x30000FF
        x = (x | (x << 8)) & 0x300F00F
        x = (x | (x << 4)) & 0x30C30C3
        return (x | (x << 2)) & 0x9249249

    return spread(q[:, 0]) | (spread(q[:, 1]) << 1) | (spread(q[:, 2]) << 2)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--key", required=True,
                    choices=["origin", "octant-origin", "direction-origin", "coarse-direction-origin"])
    a = ap.parse_args()
    header, rays = read_rays(a.input)
    o, d = rays[:, 0:3], rays[:, 4:7]
    mo, md = morton(o), morton(d / np.linalg.norm(d, axis=1, keepdims=True))
    # Signs as raylab takes them: -0.0 is negative.
    octant = sum(np.signbit(d[:, k]).astype(np.uint64) << k for k in range(3))
    order = {
        "origin": lambda: np.argsort(mo, kind="stable"),
        "octant-origin": lambda: np.lexsort((mo, octant)),
        "direction-origin": lambda: np.lexsort((mo, md)),
        "coarse-direction-origin": lambda: np.argsort(((md >> 21) << 30) | mo, kind="stable"),
    }[a.key]()
    part = a.output + ".part"
    try:
        with open(part, "wb") as f:
            f.write(header + rays[order].tobytes())
            f.flush()
            os.fsync(f.fileno())
        os.replace(part, a.output)
    except BaseException:
        if os.path.exists(part):
            os.remove(part)
        raise


if __name__ == "__main__":
    main()

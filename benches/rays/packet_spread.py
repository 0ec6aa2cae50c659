"""How spread the packets of a ray file are, as `raylab trace` hands its rays over (16 consecutive rays at a
time): for the groups whose rays share their direction signs, percentiles of the largest angle between the
first ray's direction and another's, and of the origins' extent over the extent of all the file's origins
(BENCHMARKS.md, "Packets of incoherent rays"). Needs numpy (the Embree kit's venv has it).

    python benches/rays/packet_spread.py FILE...
"""
import sys

import numpy as np

from common import read_rays


def main():
    for path in sys.argv[1:]:
        _, r = read_rays(path)
        n = len(r) // 16 * 16
        o, d = r[:n, 0:3], r[:n, 4:7]
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        extent = (o.max(0) - o.min(0)).max()
        o, d = o.reshape(-1, 16, 3), d.reshape(-1, 16, 3)
        same = (np.signbit(d) == np.signbit(d[:, :1, :])).all(axis=(1, 2))
        angle = np.degrees(np.arccos(np.clip((d * d[:, :1, :]).sum(2).min(1), -1, 1)))[same]
        spread = ((o.max(1) - o.min(1)).max(1) / (extent if extent > 0 else 1))[same]
        pct = [50, 90, 99, 100]
        line = f"{path}: {len(same)} groups, {same.sum()} of one sign"
        if same.any():
            line += "; angle (deg) p50/p90/p99/max " + " ".join(f"{x:.2f}" for x in np.percentile(angle, pct))
            line += "; origin spread / extent " + " ".join(f"{x:.3f}" for x in np.percentile(spread, pct))
        print(line)


if __name__ == "__main__":
    main()

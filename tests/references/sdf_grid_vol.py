"""Writes sdf_grid_torus.vol: the signed distance to a torus (major radius 0.3, minor 0.12, about the z axis
through the unit cube's centre) sampled on 20 x 20 x 20 points spanning the unit cube (the corners of 19^3
voxels), Mitsuba's .vol format (x fastest), for tests/references/sdf_grid.xml (run in tests/references)."""
import math, struct

N = 20
with open("sdf_grid_torus.vol", "wb") as f:
    f.write(b"VOL" + bytes([3]))
    f.write(struct.pack("<5i", 1, N, N, N, 1))
    f.write(struct.pack("<6f", 0, 0, 0, 1, 1, 1))
    for k in range(N):
        for j in range(N):
            for i in range(N):
                x, y, z = (i / (N - 1) - 0.5, j / (N - 1) - 0.5, k / (N - 1) - 0.5)
                f.write(struct.pack("<f", math.hypot(math.hypot(x, y) - 0.3, z) - 0.12))

"""Writes media_grid_sigma_t.vol (8 x 6 x 4 voxels, one channel) and media_grid_albedo.vol (4 x 4 x 4, three
channels), Mitsuba's .vol format (x fastest), for tests/references/media_grid.xml (run in tests/references)."""
import math, struct

def write(name, res, channels, value):
    with open(name, "wb") as f:
        f.write(b"VOL" + bytes([3]))
        f.write(struct.pack("<5i", 1, res[0], res[1], res[2], channels))
        f.write(struct.pack("<6f", 0, 0, 0, 1, 1, 1))
        for z in range(res[2]):
            for y in range(res[1]):
                for x in range(res[0]):
                    p = ((x + 0.5) / res[0], (y + 0.5) / res[1], (z + 0.5) / res[2])
                    f.write(struct.pack("<%df" % channels, *value(p)))

write("media_grid_sigma_t.vol", (8, 6, 4), 1, lambda p: [4.0 * p[0] * (0.5 + 0.5 * math.sin(9 * p[1])) + (3.0 if p[2] > 0.6 and p[0] < 0.4 else 0.0)])
write("media_grid_albedo.vol", (4, 4, 4), 3, lambda p: [0.9, 0.3 + 0.6 * p[1], 0.95 - 0.5 * p[0]])

"""Reading the kit's ray files (8-byte magic, uint64 count, then ox oy oz tmin dx dy dz tmax as float32), as
`src/bench/rayfile.rs` does: the magic and the count are checked against the file."""
import struct
import sys

import numpy as np

MAGIC = b"RAYS\0\0\0\1"


def read_rays(path):
    """The header (16 bytes) and the rays as an (n, 8) float32 array; exits naming the file if it is not one."""
    data = open(path, "rb").read()
    if len(data) < 16 or data[:8] != MAGIC:
        sys.exit(f"{path}: not a ray file (the first 8 bytes are not the magic RAYS\\0\\0\\0\\1)")
    (n,) = struct.unpack("<Q", data[8:16])
    if len(data) != 16 + 32 * n:
        sys.exit(f"{path}: the header claims {n} rays, the file holds {(len(data) - 16) / 32:g}")
    return data[:16], np.frombuffer(data[16:], dtype="<f4").reshape(-1, 8)

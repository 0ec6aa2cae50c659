"""Writes the shapes of a Mitsuba 3 scene, in world space, as one triangle mesh in the Embree kit's MESH.bin
format (../shared/peers/embree/embree_rays.c: uint32 vertex count, uint32 face count, float32 xyz per vertex,
int32 three indices per face), so that the kit's harness traces the same triangles as `raylab trace SCENE`.

    python benches/embree/scene_mesh.py SCENE.xml OUT.bin      (a python with `mitsuba` installed)

Only triangle meshes are written (Mitsuba loads rectangles, cubes and OBJ/PLY files as meshes); a scene with
other shapes (spheres, disks, cylinders) is refused, as the harness could not trace them.
"""
import sys

import numpy as np


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    scene = mi.load_file(sys.argv[1])
    vertices, faces, base = [], [], 0
    # By id: Mitsuba's own order of the shapes changes from one load to the next.
    for shape in sorted(scene.shapes(), key=lambda s: s.id()):
        if not shape.is_mesh():
            sys.exit(f"scene_mesh.py: {sys.argv[1]}: shape '{shape.id()}' is not a triangle mesh")
        v = np.array(shape.vertex_positions_buffer(), np.float32).reshape(-1, 3)
        f = np.array(shape.faces_buffer(), np.int32).reshape(-1, 3)
        vertices.append(v)
        faces.append(f + base)
        base += len(v)
    v, f = np.concatenate(vertices), np.concatenate(faces)
    with open(sys.argv[2], "wb") as out:
        np.array([len(v), len(f)], np.uint32).tofile(out)
        v.tofile(out)
        f.tofile(out)
    print(f"{sys.argv[2]}: {len(v)} vertices, {len(f)} triangles")


if __name__ == "__main__":
    main()

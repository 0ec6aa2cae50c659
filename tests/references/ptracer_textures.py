# Writes the textures of the lights in tests/ptracer.rs (needs mitsuba and numpy): python3 ptracer_textures.py
#   ptracer_sky.exr      a 16 x 8 latitude-longitude sky, a blue gradient with a warm patch;
#   ptracer_checks.exr   an 8 x 8 two-colour checkerboard with one brighter corner, for the textured lights (a
#                        bitmap: Mitsuba's particle tracer cannot sample a procedural texture's spectrum).
import numpy as np, mitsuba as mi
mi.set_variant('scalar_rgb')
sky = np.zeros((8, 16, 3), dtype=np.float32)
for y in range(8):
    sky[y, :, :] = [0.10 + 0.02 * y, 0.14 + 0.02 * y, 0.30 - 0.02 * y]
sky[2:4, 3:6, :] = [2.0, 1.4, 0.6]
mi.Bitmap(sky).write('ptracer_sky.exr')
checks = np.zeros((8, 8, 3), dtype=np.float32)
for y in range(8):
    for x in range(8):
        checks[y, x, :] = [0.9, 0.5, 0.15] if (x // 2 + y // 2) % 2 else [0.2, 0.5, 0.9]
checks[0:2, 0:2, :] = [1.0, 1.0, 0.9]
mi.Bitmap(checks).write('ptracer_checks.exr')

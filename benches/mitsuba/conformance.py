"""Compares raylab's path tracer with Mitsuba 3 feature by feature, more finely than Mitsuba's z-test: for each
small scene below (one plugin or parameter varied on a fixed stage of two spheres on a floor), R renders of
raylab and R of Mitsuba's `llvm_ad_rgb`, each with its own seed, give every pixel channel's two means and the
variance of each mean as measured across the renders; a channel whose difference is more than 5 standard
errors (a Welch t statistic with about 2R − 2 degrees of freedom) is counted. Where the two renderers agree a
few channels in 3,072 pass 4 and almost none pass 5, and the ratio of the two images' means is 1 within a few
parts in 10,000; a plugin raylab evaluates differently shows hundreds, or a ratio off by a percent.

Run from the checkout, with Mitsuba installed (`pip install mitsuba`; its `llvm_ad_rgb` variant needs
`DRJIT_LIBLLVM_PATH`, see compare.py) and raylab built (`cargo build --release`):

    python benches/mitsuba/conformance.py [--renders 8] [--spp 512] [--only SUBSTRING] [--raylab BINARY]

About 10 s a scene on two cores. BENCHMARKS.md ("Agreement with Mitsuba, feature by feature") has the table
and what it found.
"""
import argparse, os, subprocess, sys, tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SHARED = os.environ.get("RAYLAB_DATA", os.path.join(ROOT, "..", "shared"))
TEX = os.path.join(SHARED, "scenes/mitsuba-data/common/textures") + "/"
MESH = os.path.join(SHARED, "scenes/mitsuba-data/common/meshes") + "/"

SENSOR = '<sensor type="perspective"><float name="fov" value="40"/>'
FILM = '<integer name="width" value="32"/><integer name="height" value="32"/>'
HEAD = '''<scene version="3.0.0">
  <default name="spp" value="512"/>
  <integrator type="%(integrator)s">%(iparams)s</integrator>
  %(sensor)s
    <transform name="to_world">%(pre)s<lookat origin="0, 1.2, 5" target="0, 0.5, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm">%(film)s<rfilter type="box"/></film>
  </sensor>
  <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="-90"/><scale value="8"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>
'''
SPHERES = '''  <shape type="sphere"><point name="center" x="-0.6" y="0.5" z="0"/><float name="radius" value="0.5"/>%s</shape>
  <shape type="sphere"><point name="center" x="0.6" y="0.5" z="0"/><float name="radius" value="0.5"/>%s</shape>
'''
AREA = '''  <shape type="rectangle"><transform name="to_world"><scale value="1.5"/><rotate x="1" angle="90"/>
    <translate x="-1" y="4" z="2"/></transform><bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
    <emitter type="area"><rgb name="radiance" value="6"/></emitter></shape>
'''
SKY = '  <emitter type="constant"><rgb name="radiance" value="0.25"/></emitter>\n'
D = '<bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.3, 0.2"/></bsdf>'
RC = '<bsdf type="roughconductor"><string name="material" value="Cu"/><float name="alpha" value="0.2"/></bsdf>'
RP = '<bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.2, 0.4, 0.7"/><float name="alpha" value="0.15"/></bsdf>'


def bitmap(name, file, extra=""):
    return '<texture type="bitmap" name="%s"><string name="filename" value="%s%s"/>%s</texture>' % (name, TEX, file, extra)


# name: (first sphere's bsdf, second's, the rest of the scene, integrator, its parameters, sensor, film, pre)
BSDFS = {
    "diffuse": D,
    "conductor": '<bsdf type="conductor"><string name="material" value="Au"/></bsdf>',
    "roughconductor ggx": RC,
    "roughconductor beckmann anisotropic": '<bsdf type="roughconductor"><string name="distribution" value="beckmann"/><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.4"/></bsdf>',
    "roughconductor without visible sampling": '<bsdf type="roughconductor"><float name="alpha" value="0.3"/><boolean name="sample_visible" value="false"/></bsdf>',
    "dielectric": '<bsdf type="dielectric"/>',
    "thindielectric": '<bsdf type="thindielectric"><rgb name="specular_transmittance" value="0.5, 0.8, 0.9"/><string name="int_ior" value="water"/></bsdf>',
    "roughdielectric textured": '<bsdf type="roughdielectric"><texture type="checkerboard" name="alpha"><float name="color0" value="0.02"/><float name="color1" value="0.3"/></texture><float name="int_ior" value="1.33"/></bsdf>',
    "plastic nonlinear": '<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.2, 0.4, 0.7"/><boolean name="nonlinear" value="true"/></bsdf>',
    "roughplastic": RP,
    "roughplastic beckmann": '<bsdf type="roughplastic"><string name="distribution" value="beckmann"/><float name="alpha" value="0.3"/></bsdf>',
    "blendbsdf diffuse and mirror": '<bsdf type="blendbsdf"><float name="weight" value="0.3"/><bsdf type="diffuse"/><bsdf type="conductor"/></bsdf>',
    "mask textured": '<bsdf type="mask">%s<bsdf type="diffuse"/></bsdf>' % bitmap("opacity", "leaf_mask.png"),
    "principled": '<bsdf type="principled"><rgb name="base_color" value="0.8, 0.3, 0.2"/><float name="metallic" value="0.3"/><float name="roughness" value="0.4"/><float name="clearcoat" value="0.5"/><float name="sheen" value="0.3"/></bsdf>',
    "principledthin": '<bsdf type="principledthin"><float name="diff_trans" value="0.5"/><float name="spec_trans" value="0.3"/></bsdf>',
    "bitmap bilinear": '<bsdf type="diffuse">%s</bsdf>' % bitmap("reflectance", "wood.jpg"),
    "bitmap nearest mirror": '<bsdf type="diffuse">%s</bsdf>' % bitmap("reflectance", "flower.bmp", '<string name="filter_type" value="nearest"/><string name="wrap_mode" value="mirror"/><transform name="to_uv"><scale x="3" y="2"/></transform>'),
    "normalmap": '<bsdf type="normalmap">%s<bsdf type="roughplastic"/></bsdf>' % bitmap("normalmap", "floor_tiles_normalmap.jpg", '<boolean name="raw" value="true"/>'),
    "bumpmap": '<bsdf type="bumpmap">%s<float name="scale" value="0.5"/><bsdf type="diffuse"/></bsdf>' % bitmap("bump", "floor_tiles_bumpmap.png", '<boolean name="raw" value="true"/>'),
    "spectra": '<bsdf type="diffuse"><spectrum name="reflectance" value="400:0.1, 500:0.8, 600:0.3, 700:0.6"/></bsdf>',
}
CASES = {("bsdf " + k): (v, D, AREA + SKY) for k, v in BSDFS.items()}
LIGHTS = {
    "point": '<emitter type="point"><point name="position" x="1" y="3" z="2"/><rgb name="intensity" value="20"/></emitter>',
    "spot with a texture, lookat without up": '<emitter type="spot"><transform name="to_world"><lookat origin="1, 3, 2" target="0, 0.5, 0"/></transform><rgb name="intensity" value="30"/><float name="cutoff_angle" value="30"/>%s</emitter>' % bitmap("texture", "flower.bmp") + SKY,
    "directional": '<emitter type="directional"><vector name="direction" x="-0.3" y="-1" z="-0.4"/><rgb name="irradiance" value="2"/></emitter>',
    "envmap rotated": '<emitter type="envmap"><string name="filename" value="%smuseum.exr"/><float name="scale" value="0.5"/><transform name="to_world"><rotate y="1" angle="70"/></transform></emitter>' % TEX,
    "area light without a bsdf": AREA.replace('<bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>', "") + SKY,
    "sphere light": '<shape type="sphere"><point name="center" x="1" y="2.5" z="1.5"/><float name="radius" value="0.3"/><emitter type="area"><rgb name="radiance" value="10"/></emitter></shape>' + SKY,
    "disk light": '<shape type="disk"><transform name="to_world"><scale value="0.7"/><rotate x="1" angle="120"/><translate x="1" y="2.5" z="2"/></transform><emitter type="area"><rgb name="radiance" value="10"/></emitter></shape>',
    "textured area light": '<shape type="rectangle"><transform name="to_world"><scale value="0.8"/><rotate y="1" angle="20"/><translate y="1.2" z="-1.2"/></transform><emitter type="area">%s</emitter></shape>' % bitmap("radiance", "museum.exr") + '<emitter type="constant"><rgb name="radiance" value="0.1"/></emitter>',
    "mesh light": '<shape type="obj"><string name="filename" value="%ssphere.obj"/><transform name="to_world"><scale value="0.3"/><translate x="1" y="2.5" z="1.5"/></transform><emitter type="area"><rgb name="radiance" value="10"/></emitter></shape>' % MESH + SKY,
    "projector with a texture": '<emitter type="projector"><transform name="to_world"><lookat origin="1, 3, 2" target="0, 0.5, 0" up="0, 1, 0"/></transform><float name="fov" value="50"/><float name="scale" value="4"/>%s</emitter>' % bitmap("irradiance", "flower.bmp") + SKY,
}
CASES.update({("light " + k): (D, RC, "  " + v + "\n") for k, v in LIGHTS.items()})
CASES.update({
    "shape cube": ("", "", '  <shape type="cube"><transform name="to_world"><scale value="0.4"/><rotate y="1" angle="30"/><translate y="0.4"/></transform>%s</shape>\n' % RP + AREA + SKY),
    "shape teapot ply": ("", "", '  <shape type="ply"><string name="filename" value="%steapot.ply"/><transform name="to_world"><scale value="0.03"/><rotate x="1" angle="-90"/></transform>%s</shape>\n' % (MESH, RP) + AREA + SKY),
    "shape obj with texture": ("", "", '  <shape type="obj"><string name="filename" value="%ssphere.obj"/><transform name="to_world"><scale value="0.5"/><translate y="0.5"/></transform><bsdf type="diffuse">%s</bsdf></shape>\n' % (MESH, bitmap("reflectance", "wood.jpg")) + AREA + SKY),
    "shape ply with mesh attributes": ("", "", '  <shape type="ply"><string name="filename" value="%s"/><transform name="to_world"><scale value="0.5"/><translate y="0.5"/></transform><bsdf type="blendbsdf"><texture type="mesh_attribute" name="weight"><string name="name" value="face_weight"/></texture><bsdf type="diffuse"><texture type="mesh_attribute" name="reflectance"><string name="name" value="vertex_color"/></texture></bsdf><bsdf type="roughconductor"><texture type="mesh_attribute" name="alpha"><string name="name" value="vertex_rough"/></texture><texture type="mesh_attribute" name="specular_reflectance"><string name="name" value="face_tint_color"/></texture></bsdf></bsdf></shape>\n' % os.path.join(ROOT, "tests/references/mesh_attributes.ply") + AREA + SKY),
    "shape flipped twosided": ("", "", '  <shape type="rectangle"><boolean name="flip_normals" value="true"/><transform name="to_world"><scale value="0.6"/><rotate y="1" angle="150"/><translate y="0.7"/></transform><bsdf type="twosided"><bsdf type="diffuse"/><bsdf type="roughconductor"/></bsdf></shape>\n' + AREA + SKY),
    "medium chromatic hg in a null sphere, grey in glass": ('<bsdf type="null"/><medium type="homogeneous" name="interior"><rgb name="sigma_t" value="1, 0.4, 0.7"/><float name="scale" value="2.5"/><rgb name="albedo" value="0.9, 0.8, 0.95"/><phase type="hg"><float name="g" value="0.6"/></phase></medium>', '<bsdf type="dielectric"/><medium type="homogeneous" name="interior"><float name="sigma_t" value="1.5"/><rgb name="albedo" value="0.7"/></medium>', AREA + SKY, "volpath", '<integer name="max_depth" value="12"/>'),
    "medium heterogeneous grid in a null sphere": ('<bsdf type="null"/><medium type="heterogeneous" name="interior"><float name="scale" value="3"/><volume type="gridvolume" name="sigma_t"><string name="filename" value="%s"/><transform name="to_world"><rotate z="1" angle="30"/><translate x="-1.1" y="0" z="-0.5"/></transform></volume><rgb name="albedo" value="0.8, 0.6, 0.9"/></medium>' % os.path.join(ROOT, "tests/references/media_grid_sigma_t.vol"), D, AREA + SKY, "volpath", '<integer name="max_depth" value="12"/>'),
    "medium thindielectric, absorbing": ('<bsdf type="thindielectric"/><medium type="homogeneous" name="interior"><rgb name="sigma_t" value="0.25, 0.5, 1"/><float name="scale" value="2"/><rgb name="albedo" value="0.2"/></medium>', D, AREA + SKY, "volpath", '<integer name="max_depth" value="12"/>'),
    "integrator direct": (RP, RC, AREA + SKY, "direct", '<integer name="emitter_samples" value="3"/><integer name="bsdf_samples" value="2"/>'),
    "integrator max_depth 2": (RP, '<bsdf type="dielectric"/>', AREA + SKY, "path", '<integer name="max_depth" value="2"/>'),
    "integrator unbounded, rr_depth 1": (D, '<bsdf type="dielectric"/>', AREA + SKY, "path", '<integer name="max_depth" value="-1"/><integer name="rr_depth" value="1"/>'),
    "integrator hide_emitters": (D, RC, LIGHTS["envmap rotated"], "path", '<boolean name="hide_emitters" value="true"/>'),
    "sensor thinlens": (D, RC, AREA + SKY, "path", "", '<sensor type="thinlens"><float name="fov" value="40"/><float name="aperture_radius" value="0.15"/><float name="focus_distance" value="4"/>'),
    "sensor orthographic": (D, RC, AREA + SKY, "path", "", '<sensor type="orthographic">', FILM, '<scale x="1.5" y="1.5" z="1"/>'),
    "sensor fov diagonal, wide film": (D, RC, AREA + SKY, "path", "", '<sensor type="perspective"><float name="fov" value="45"/><string name="fov_axis" value="diagonal"/>', '<integer name="width" value="40"/><integer name="height" value="24"/>'),
    "film crop": (D, RC, AREA + SKY, "path", "", SENSOR, '<integer name="width" value="40"/><integer name="height" value="24"/><integer name="crop_offset_x" value="8"/><integer name="crop_offset_y" value="4"/><integer name="crop_width" value="20"/><integer name="crop_height" value="14"/>'),
})

MITSUBA = r'''
import sys, mitsuba as mi
mi.set_variant('llvm_ad_rgb')
path, out, renders, spp = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
scene = mi.load_file(path, spp=spp)
for s in range(renders):
    mi.Bitmap(mi.render(scene, seed=100 + s, spp=spp)).write(out % s)
'''

STATS = r'''
import sys, numpy as np, mitsuba as mi
mi.set_variant('scalar_rgb')
def read(p):
    return np.array(mi.Bitmap(p).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False))
a_pat, b_pat, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
a = np.stack([read(a_pat % s) for s in range(n)]); b = np.stack([read(b_pat % s) for s in range(n)])
d = a.mean(0) - b.mean(0)
v = a.var(0, ddof=1) / n + b.var(0, ddof=1) / n
t = np.abs(d) / np.sqrt(np.maximum(v, 1e-12))
print("%d %d %d %.5f %.1f" % ((t > 5).sum(), (t > 4).sum(), t.size, a.mean() / b.mean(), d.sum() / np.sqrt(v.sum())))
'''


def scene_xml(case):
    first, second, rest, integrator, iparams, sensor, film, pre = (list(case) + [None] * 8)[:8]
    head = HEAD % dict(integrator=integrator or "path",
                       iparams='<integer name="max_depth" value="6"/>' if iparams is None else iparams,
                       sensor=sensor or SENSOR, film=film or FILM, pre=pre or "")
    spheres = SPHERES % (first, second) if first else ""
    return head + spheres + rest + "</scene>\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--renders", type=int, default=8)
    ap.add_argument("--spp", type=int, default=512)
    ap.add_argument("--only", default="")
    ap.add_argument("--raylab", default=os.path.join(ROOT, "target/release/raylab"))
    args = ap.parse_args()
    print("| case | channels past 5 (4) standard errors | raylab / Mitsuba mean | z of the mean difference |")
    print("|---|--:|--:|--:|")
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, case) in enumerate(CASES.items()):
            if args.only not in name:
                continue
            path = os.path.join(tmp, "case%d.xml" % i)
            with open(path, "w") as f:
                f.write(scene_xml(case))
            rl, mi = os.path.join(tmp, "rl%d-%%d.exr" % i), os.path.join(tmp, "mi%d-%%d.exr" % i)
            try:
                for s in range(args.renders):
                    subprocess.run([args.raylab, "render", path, "-D", "spp=%d" % args.spp, "--seed", str(500 + s),
                                    "-q", "-o", rl % s], check=True, capture_output=True, text=True)
                subprocess.run([sys.executable, "-c", MITSUBA, path, mi, str(args.renders), str(args.spp)],
                               check=True, capture_output=True, text=True)
                out = subprocess.run([sys.executable, "-c", STATS, rl, mi, str(args.renders)],
                                     check=True, capture_output=True, text=True).stdout.split()
            except subprocess.CalledProcessError as e:
                print("| %s | failed: %s | | |" % (name, (e.stderr or "").strip().splitlines()[-1:]), flush=True)
                continue
            past5, past4, channels, ratio, z = out
            print("| %s | %s (%s) of %s | %s | %s |" % (name, past5, past4, channels, ratio, z), flush=True)


if __name__ == "__main__":
    main()

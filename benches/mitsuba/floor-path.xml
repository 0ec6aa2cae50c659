<?xml version="1.0" encoding="utf-8"?>
<!--
    benches/mitsuba/bunny-path.xml without the bunny: the floor, the rectangular area light and the dim sky, the
    same camera, film, sampler and integrator. Its render time is what the bunny scene's paths cost apart from
    the mesh (a few triangles to trace against), so comparing the two separates the renderers' traversal of the
    bunny from the rest of their work per sample (BENCHMARKS.md, "Where the time goes").

    raylab render benches/mitsuba/floor-path.xml -o floor.exr
    python benches/mitsuba/compare.py   (times it beside Mitsuba's scalar_rgb and llvm_ad_rgb)
-->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="max_depth" value="8"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="35"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="0.0, 1.4, 3.6" target="0.0, 0.9, 0.0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="640"/>
            <integer name="height" value="480"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="6"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.6"/>
            <rotate x="1" angle="90"/>
            <translate x="0.8" y="3.0" z="1.0"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="30"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.2"/>
    </emitter>
</scene>

<?xml version="1.0" encoding="utf-8"?>
<!--
    The Stanford bunny as triangles (69,451) on a floor, lit by a rectangular area light and a dim sky: the
    path-tracing comparison scene of BENCHMARKS.md, a plain Mitsuba 3 scene (no raylab extras), so that raylab
    and Mitsuba render exactly the same thing. The bunny comes from ../shared/models (the data folder beside the
    checkout).

    raylab render benches/mitsuba/bunny-path.xml -o bunny.exr
    python benches/mitsuba/compare.py   (times Mitsuba's scalar_rgb and llvm_ad_rgb beside raylab)
-->
<scene version="3.0.0">
    <path value="../../../shared/models"/>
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

    <shape type="obj">
        <string name="filename" value="bunny.obj"/>
        <transform name="to_world">
            <scale value="10"/>
            <translate y="-0.33"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.7, 0.6, 0.5"/>
        </bsdf>
    </shape>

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

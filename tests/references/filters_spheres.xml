<?xml version="1.0" encoding="utf-8"?>
<!--
    The spheres and checkered floor of `thinlens_spheres.xml` seen through a pinhole, the film reconstructed with
    the filter `$filter` (`mitchell`, `catmullrom` or `lanczos`, whose negative lobes ring at the squares'
    edges): the scene of `tests/mitsuba_refs.rs::negative_lobed_filters_pass_the_z_test_against_mitsuba`, whose
    references Mitsuba 3 rendered (`tests/references/README.md`). The light is out of view: next to a visible
    emitter, a filter's negative lobes make Mitsuba's own renders fail its z-test. A plain Mitsuba 3 scene.
-->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="40"/>
    <default name="filter" value="mitchell"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.2, 5" target="0, 0.5, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="$filter"/>
        </film>
    </sensor>

    <shape type="sphere">
        <point name="center" x="-0.9" y="0.45" z="2.6"/>
        <float name="radius" value="0.45"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.8, 0.2, 0.15"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.2" y="0.5" z="0.6"/>
        <float name="radius" value="0.5"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.7, 0.25"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.3" y="0.8" z="-2.5"/>
        <float name="radius" value="0.8"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.3, 0.8"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="8"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.15"/>
                <rgb name="color1" value="0.75"/>
                <transform name="to_uv">
                    <scale x="6" y="6"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="1.5"/>
            <rotate x="1" angle="90"/>
            <translate x="-1" y="4" z="2"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="6"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.25"/>
    </emitter>
</scene>

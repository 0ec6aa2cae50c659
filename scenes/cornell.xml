<?xml version="1.0" encoding="utf-8"?>
<!--
    A Cornell box (Goral et al. 1984), the scene-file twin of the built-in `cornell` scene: the room spans
    [-1, 1]^3, open towards the camera at +z; white floor, ceiling and back wall, red left and green right walls,
    a mirror sphere, a glass sphere and a spherical area light under the ceiling.

    Render: raylab render scenes/cornell.xml -o cornell.png
    Parameters: -D light_radius=0.15 -D ior=1.5 -D spp=4
-->
<scene version="3.0.0">
    <default name="spp" value="4"/>
    <default name="ior" value="1.5"/>
    <default name="light_radius" value="0.15"/>
    <!-- The lamp's radiance, in Mitsuba's units (raylab divides an emitting sphere's radiance by pi). -->
    <default name="radiance" value="216, 183.6, 129.6"/>

    <rgb name="raylab_ambient" value="0.05"/>

    <integrator type="phong">
        <integer name="max_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <string name="fov_axis" value="y"/>
        <float name="fov" value="37"/>
        <transform name="to_world">
            <lookat origin="0, 0, 3.9" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="stratified">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="640"/>
            <integer name="height" value="480"/>
        </film>
    </sensor>

    <bsdf type="diffuse" id="white">
        <rgb name="reflectance" value="0.73"/>
    </bsdf>
    <bsdf type="diffuse" id="red">
        <rgb name="reflectance" value="0.63, 0.065, 0.05"/>
    </bsdf>
    <bsdf type="diffuse" id="green">
        <rgb name="reflectance" value="0.14, 0.45, 0.091"/>
    </bsdf>

    <!-- Walls: Mitsuba's rectangle is [-1, 1]^2 at z = 0 facing +z, turned and moved into place. -->
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <translate y="-1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="ceiling">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <translate y="1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="back">
        <transform name="to_world">
            <translate z="-1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle" id="left">
        <transform name="to_world">
            <rotate y="1" angle="90"/>
            <translate x="-1"/>
        </transform>
        <ref id="red"/>
    </shape>
    <shape type="rectangle" id="right">
        <transform name="to_world">
            <rotate y="1" angle="-90"/>
            <translate x="1"/>
        </transform>
        <ref id="green"/>
    </shape>

    <shape type="sphere" id="mirror-sphere">
        <point name="center" x="-0.45" y="-0.62" z="-0.35"/>
        <float name="radius" value="0.38"/>
        <bsdf type="conductor">
            <rgb name="specular_reflectance" value="0.95"/>
        </bsdf>
    </shape>
    <shape type="sphere" id="glass-sphere">
        <point name="center" x="0.45" y="-0.62" z="0.25"/>
        <float name="radius" value="0.38"/>
        <bsdf type="dielectric">
            <float name="int_ior" value="$ior"/>
            <float name="ext_ior" value="1"/>
        </bsdf>
    </shape>

    <!-- The lamp: an emitting sphere, sampled as an area light (soft shadows). -->
    <shape type="sphere" id="lamp">
        <transform name="to_world">
            <scale value="$light_radius"/>
            <translate y="0.98"/>
            <translate y="-$light_radius"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="$radiance"/>
        </emitter>
    </shape>
</scene>

<?xml version="1.0" encoding="utf-8"?>
<!--
    The report's Igea: the Cyberware Igea head (134,345 vertices, about 0.1 units tall), as one sphere per
    vertex, on a floor, lit by one point light with shadows. 640x480, 2 samples per pixel.

    The model file is looked for beside this file, then in the folder given by the "models" option or
    $RAYLAB_MODELS, then in the cache filled by `raylab models fetch igea`.
    Render: raylab render scenes/igea.xml -o igea.png
    The raylab_* properties are raylab's extras (docs/scene-files.md); remove them to render this in Mitsuba.
-->
<scene version="3.0.0">
    <default name="spp" value="2"/>
    <default name="width" value="640"/>
    <default name="height" value="480"/>
    <!-- One sphere per vertex, as the report; -D spheres=false loads the mesh's triangles instead. -->
    <default name="spheres" value="true"/>

    <rgb name="raylab_background" value="0.55, 0.65, 0.8"/>
    <rgb name="raylab_ambient" value="0.06"/>

    <integrator type="phong">
        <integer name="max_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <string name="fov_axis" value="y"/>
        <float name="fov" value="30"/>
        <transform name="to_world">
            <lookat origin="0.03, 0.025, 0.23" target="0, 0.002, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="stratified">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="ply">
        <string name="filename" value="igea.ply"/>
        <boolean name="raylab_spheres" value="$spheres"/>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.8, 0.72, 0.62"/>
            <float name="raylab_shininess" value="40"/>
            <float name="raylab_specular" value="0.3"/>
        </bsdf>
    </shape>

    <!-- The floor, just under the lowest spheres. -->
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="0.4"/>
            <translate y="-0.0502"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.45, 0.45, 0.42"/>
        </bsdf>
    </shape>

    <emitter type="point">
        <point name="position" x="0.15" y="0.25" z="0.25"/>
        <rgb name="intensity" value="0.35"/>
    </emitter>
</scene>

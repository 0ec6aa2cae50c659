<?xml version="1.0" encoding="utf-8"?>
<!--
    The report's armadillo: the Stanford Armadillo, reduced (49,990 vertices, about 150 units tall), as one sphere
    per vertex, on a floor, lit by one point light with shadows. 640x480, 2 samples per pixel.

    The model file is looked for beside this file, then in the folder given by the "models" option or
    $RAYLAB_MODELS, then in the cache filled by `raylab models fetch armadillo`.
    Render: raylab render scenes/armadillo.xml -o armadillo.png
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
            <lookat origin="60, 80, -380" target="0, 20, 0" up="0, 1, 0"/>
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

    <shape type="obj">
        <string name="filename" value="armadillo.obj"/>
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
            <scale value="400"/>
            <translate y="-54.95"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.45, 0.45, 0.42"/>
        </bsdf>
    </shape>

    <emitter type="point">
        <point name="position" x="-230" y="420" z="-330"/>
        <rgb name="intensity" value="450000"/>
    </emitter>
</scene>

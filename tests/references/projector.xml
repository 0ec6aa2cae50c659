<scene version="3.0.0">
    <!-- A projector seen at an angle, projecting a checkerboard (a scale, the field of view along y) on a floor
         and a sphere. -->
    <default name="spp" value="64"/>
    <default name="res" value="40"/>
    <integrator type="moment">
        <integrator type="direct"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world">
            <lookat origin="0, 4, 5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="4"/>
        </transform>
        <bsdf type="diffuse"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.8" y="0.6" z="0.3"/>
        <float name="radius" value="0.6"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.7, 0.6, 0.4"/>
        </bsdf>
    </shape>
    <emitter type="projector">
        <transform name="to_world">
            <lookat origin="-2.5, 3, 1" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <float name="fov" value="40"/>
        <string name="fov_axis" value="y"/>
        <float name="scale" value="16"/>
        <texture type="checkerboard" name="irradiance">
            <rgb name="color0" value="0.9, 0.3, 0.1"/>
            <rgb name="color1" value="0.1, 0.4, 0.9"/>
            <transform name="to_uv">
                <scale x="4" y="3"/>
            </transform>
        </texture>
    </emitter>
</scene>

<scene version="3.0.0">
    <!-- Linear curves (linear_curves.txt): a zigzag tube of constant radius with a checkerboard along its
         texture coordinates, and a tapered one, on the floor of the conformance scenes with their area light
         and sky. -->
    <default name="spp" value="64"/>
    <default name="res" value="40"/>
    <integrator type="moment">
        <integrator type="path">
            <integer name="max_depth" value="6"/>
        </integrator>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0.5, 1.8, 4" target="0, 0.6, 0" up="0, 1, 0"/>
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
    <shape type="linearcurve">
        <string name="filename" value="linear_curves.txt"/>
        <transform name="to_world">
            <rotate y="1" angle="20"/><scale x="1.2" y="1" z="1"/><translate y="0.6"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture name="reflectance" type="checkerboard">
                    <transform name="to_uv"><scale x="2" y="10"/></transform>
                    <rgb name="color0" value="0.8, 0.7, 0.2"/>
                    <rgb name="color1" value="0.1, 0.2, 0.6"/>
                </texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="8"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="1.5"/><rotate x="1" angle="90"/><translate x="-1" y="4" z="2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="6"/></emitter>
    </shape>
    <emitter type="constant"><rgb name="radiance" value="0.25"/></emitter>
</scene>

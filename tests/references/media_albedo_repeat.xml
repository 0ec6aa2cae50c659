<scene version="3.0.0">
    <!-- A homogeneous medium whose albedo is a grid volume repeated (wrap_mode repeat, the grid of
         media_grid.xml at a third of its size), inside a null cube, on the floor of the conformance scenes with
         their area light and sky. -->
    <default name="spp" value="64"/>
    <default name="res" value="40"/>
    <integrator type="moment">
        <integrator type="volpath">
            <integer name="max_depth" value="12"/>
        </integrator>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0.5, 1.6, 4" target="0, 0.5, 0" up="0, 1, 0"/>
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
    <medium type="homogeneous" id="cloud">
        <rgb name="sigma_t" value="0.6, 0.8, 1"/>
        <float name="scale" value="2.5"/>
        <volume type="gridvolume" name="albedo">
            <string name="filename" value="media_grid_albedo.vol"/>
            <string name="wrap_mode" value="repeat"/>
            <transform name="to_world"><scale value="0.4"/><rotate y="1" angle="25"/><translate x="-0.3" z="-0.2"/></transform>
        </volume>
        <phase type="hg"><float name="g" value="0.3"/></phase>
    </medium>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="8"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world"><scale value="1.1"/><translate y="0.6"/></transform>
        <bsdf type="null"/>
        <ref name="interior" id="cloud"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="1.5"/><rotate x="1" angle="90"/><translate x="-1" y="4" z="2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="6"/></emitter>
    </shape>
    <emitter type="constant"><rgb name="radiance" value="0.25"/></emitter>
</scene>

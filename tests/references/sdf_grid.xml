<scene version="3.0.0">
    <!-- Signed distance grids (sdf_grid_torus.vol, made by sdf_grid_vol.py): a torus with smooth normals,
         rotated through an instance, and one with analytic normals scaled unevenly, on the floor of the
         conformance scenes with their area light and sky. -->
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
            <lookat origin="0.5, 1.8, 4" target="0, 0.4, 0" up="0, 1, 0"/>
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
    <shape type="shapegroup" id="torus">
        <shape type="sdfgrid">
            <string name="filename" value="sdf_grid_torus.vol"/>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.25, 0.7"/></bsdf>
        </shape>
    </shape>
    <shape type="instance">
        <ref id="torus"/>
        <transform name="to_world">
            <translate x="-0.5" y="-0.5" z="-0.5"/><scale value="2"/><rotate x="1" angle="-60"/>
            <rotate y="1" angle="30"/><translate x="-0.8" y="0.45" z="0"/>
        </transform>
    </shape>
    <shape type="sdfgrid">
        <string name="filename" value="sdf_grid_torus.vol"/>
        <string name="normals" value="analytic"/>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
        <transform name="to_world"><scale x="1.6" y="1.6" z="1"/><translate x="0.2" y="0" z="-0.9"/></transform>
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

<scene version="3.0.0">
    <!-- A rotated emitting sphere with a bitmap radiance, lighting a floor and a diffuse sphere (path, max_depth 3). -->
    <default name="spp" value="64"/>
    <default name="res" value="40"/>
    <integrator type="moment"><integrator type="path"><integer name="max_depth" value="3"/></integrator></integrator>
    <sensor type="perspective"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 1, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/><rfilter type="box"/></film></sensor>
    <shape type="sphere"><float name="radius" value="0.5"/>
        <transform name="to_world"><rotate x="1" angle="70"/><rotate y="1" angle="30"/><translate x="0.3"/></transform>
        <emitter type="area"><texture type="bitmap" name="radiance"><string name="filename" value="ptracer_checks.exr"/></texture></emitter></shape>
    <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="-90"/><scale value="3"/><translate y="-0.6"/></transform><bsdf type="diffuse"/></shape>
    <shape type="sphere"><point name="center" x="-1" y="-0.2" z="0.5"/><float name="radius" value="0.4"/><bsdf type="diffuse"/></shape>
</scene>

<scene version="3.0.0">
    <!-- Participating media: a chromatic homogeneous medium with a forward-scattering phase function inside a
         null sphere (an index-matched boundary), and a grey isotropic one inside a glass sphere, on a floor lit
         by an area light and a dim sky. -->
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
            <lookat origin="0, 1.2, 5" target="0, 0.5, 0" up="0, 1, 0"/>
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
    <medium type="homogeneous" id="smoke">
        <rgb name="sigma_t" value="1, 0.4, 0.7"/>
        <float name="scale" value="2.5"/>
        <rgb name="albedo" value="0.9, 0.8, 0.95"/>
        <phase type="hg">
            <float name="g" value="0.6"/>
        </phase>
    </medium>
    <medium type="homogeneous" id="fog">
        <float name="sigma_t" value="1.5"/>
        <rgb name="albedo" value="0.7"/>
    </medium>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="8"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.6" y="0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="dielectric"/>
        <ref name="interior" id="fog"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.6" y="0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="null"/>
        <ref name="interior" id="smoke"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="1.5"/><rotate x="1" angle="90"/><translate x="-1" y="4" z="2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="6"/></emitter>
    </shape>
    <emitter type="constant"><rgb name="radiance" value="0.25"/></emitter>
</scene>

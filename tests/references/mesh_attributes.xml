<scene version="3.0.0">
    <!-- A sphere whose BSDF reads the mesh attributes of mesh_attributes.ply: a blend, weighted by a face
         attribute, of a diffuse coloured by the vertex colours and a rough conductor whose roughness is a
         one-value vertex attribute and whose tint a face colour. -->
    <default name="spp" value="64"/>
    <default name="res" value="40"/>
    <integrator type="moment">
        <integrator type="direct"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world">
            <lookat origin="1.5, 1.2, -3.5" target="0, 0, 0" up="0, 1, 0"/>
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
    <emitter type="directional">
        <vector name="direction" value="0.3, -0.6, 1"/>
        <rgb name="irradiance" value="3"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.3"/>
    </emitter>
    <shape type="ply">
        <string name="filename" value="mesh_attributes.ply"/>
        <bsdf type="blendbsdf">
            <texture type="mesh_attribute" name="weight">
                <string name="name" value="face_weight"/>
            </texture>
            <bsdf type="diffuse">
                <texture type="mesh_attribute" name="reflectance">
                    <string name="name" value="vertex_color"/>
                </texture>
            </bsdf>
            <bsdf type="roughconductor">
                <texture type="mesh_attribute" name="alpha">
                    <string name="name" value="vertex_rough"/>
                </texture>
                <texture type="mesh_attribute" name="specular_reflectance">
                    <string name="name" value="face_tint_color"/>
                    <float name="scale" value="0.9"/>
                </texture>
            </bsdf>
        </bsdf>
    </shape>
</scene>

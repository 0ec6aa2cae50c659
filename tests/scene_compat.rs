//! What real Mitsuba scene files use beyond the basics: `<alias>`, files of Mitsuba 0.x upgraded in memory as
//! Mitsuba 3 does, `<path>` folders meant from the main scene's folder, a sampler declared at the top and
//! referenced from the sensor.

use raylab::scene::BsdfDesc;
use raylab::scene::xml::{LoadOptions, LoadedScene, load_scene, load_scene_str};
use std::path::Path;

fn load_text(text: &str) -> Result<LoadedScene, String> {
    load_scene_str(text, Path::new("/nonexistent-dir/test.xml"), &LoadOptions::default()).map_err(|e| e.to_string())
}

#[test]
fn alias_names_an_object_twice() {
    let s = load_text(
        r#"<scene version="3.0.0">
            <bsdf type="diffuse" id="a"><rgb name="reflectance" value="0.2"/></bsdf>
            <alias id="a" as="b"/>
            <alias id="b" as="c"/>
            <shape type="sphere"><ref id="c"/></shape>
        </scene>"#,
    )
    .unwrap()
    .scene;
    assert_eq!(s.spheres.len(), 1);
    let e = load_text(r#"<scene version="3.0.0"><alias id="nope" as="b"/></scene>"#).unwrap_err();
    assert!(e.contains("test.xml:1:24") && e.contains("unknown id 'nope'"), "{e}");
    let e = load_text(r#"<scene version="3.0.0"><bsdf type="diffuse" id="a"/><bsdf type="null" id="b"/><alias id="a" as="b"/></scene>"#)
        .unwrap_err();
    assert!(e.contains("already declared"), "{e}");
    let e =
        load_text(r#"<scene version="3.0.0"><shape type="sphere"><alias id="a" as="b"/></shape></scene>"#).unwrap_err();
    assert!(e.contains("only allowed directly inside <scene>"), "{e}");
}

#[test]
fn mitsuba_0x_files_are_upgraded_as_mitsuba_3_does() {
    let loaded = load_text(
        r#"<scene version="0.5.0">
            <integrator type="path"><integer name="maxDepth" value="3"/></integrator>
            <sensor type="perspective">
                <string name="fovAxis" value="y"/><float name="fov" value="30"/>
                <transform name="toWorld"><lookAt origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
                <sampler type="independent"><integer name="sampleCount" value="7"/></sampler>
                <film type="hdrfilm"><integer name="width" value="20"/><integer name="height" value="10"/></film>
            </sensor>
            <bsdf type="dielectric" id="_glass"><float name="intIOR" value="1.33"/><float name="extIOR" value="1"/></bsdf>
            <bsdf type="diffuse" id="d">
                <texture type="checkerboard" name="diffuseReflectance">
                    <float name="uscale" value="4"/><float name="voffset" value="0.5"/>
                </texture>
            </bsdf>
            <shape type="sphere"><ref id="_glass"/></shape>
            <shape type="rectangle"><ref id="d"/></shape>
        </scene>"#,
    )
    .unwrap();
    assert!(loaded.warnings.iter().any(|w| w.to_string().contains("upgraded in memory")));
    let s = loaded.scene;
    assert_eq!(s.settings.samples_per_pixel, 7);
    assert_eq!((s.settings.width, s.settings.height), (20, 10));
    assert!((s.camera.vfov_degrees - 30.0).abs() < 1e-4);
    assert_eq!(s.materials.len(), 2);
    assert!(
        s.materials
            .iter()
            .any(|m| matches!(m.bsdf, BsdfDesc::Dielectric { int_ior, .. } if (int_ior - 1.33).abs() < 1e-6))
    );
    assert_eq!(s.textures.len(), 1);
    // Names that are still unknown after the upgrade are reported as usual.
    let e =
        load_text(r#"<scene version="0.6.0"><shape type="sphere"><float name="fooBar" value="1"/></shape></scene>"#)
            .unwrap_err();
    assert!(e.contains("foo_bar"), "{e}");
}

#[test]
fn path_folders_are_also_looked_for_from_the_main_scene() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir_all(root.join("scenes/include")).unwrap();
    std::fs::create_dir_all(root.join("common/meshes")).unwrap();
    std::fs::write(root.join("common/meshes/tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    // `../common` is wrong from include/, right from the main scene's folder (as in Mitsuba's docs scenes).
    std::fs::write(
        root.join("scenes/include/part.xml"),
        r#"<scene version="3.0.0"><path value="../common"/>
            <shape type="obj"><string name="filename" value="meshes/tri.obj"/></shape></scene>"#,
    )
    .unwrap();
    std::fs::write(
        root.join("scenes/main.xml"),
        r#"<scene version="3.0.0"><include filename="include/part.xml"/></scene>"#,
    )
    .unwrap();
    let s = load_scene(&root.join("scenes/main.xml"), &LoadOptions::default()).unwrap().scene;
    assert_eq!(s.triangle_count(), 1);
}

#[test]
fn a_top_level_sampler_may_be_referenced_by_the_sensor() {
    let s = load_text(
        r#"<scene version="3.0.0">
            <sampler type="independent" id="spl"><integer name="sample_count" value="9"/></sampler>
            <sensor type="perspective"><ref id="spl"/></sensor>
        </scene>"#,
    )
    .unwrap()
    .scene;
    assert_eq!(s.settings.samples_per_pixel, 9);
    let e = load_text(r#"<scene version="3.0.0"><sampler type="independent"/></scene>"#).unwrap_err();
    assert!(e.contains("used by nothing"), "{e}");
}

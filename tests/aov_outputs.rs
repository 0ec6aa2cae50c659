//! Output variables (Mitsuba's `aov` integrator): the values at the first hit against the scene's geometry,
//! rendered from the image's camera samples, written as named channels of the `.exr` file beside its RGB, which
//! raylab (and Mitsuba) read back as the image.

use raylab::accel::AccelParams;
use raylab::geometry::Vec3;
use raylab::scene::xml::{LoadOptions, load_scene_str};
use raylab::scene::{AovKind, IntegratorDesc, RenderScene};
use std::path::Path;
use std::process::Command;

/// A camera looking straight down from height 3 at a floor of reflectance 0.25 (`rect`, scaled by 10), `aovs`
/// asked for, with or without an inner integrator.
fn scene(aovs: &str, inner: bool) -> String {
    let inner =
        if inner { r#"<integrator type="path"><integer name="max_depth" value="2"/></integrator>"# } else { "" };
    format!(
        r#"<scene version="3.0.0">
            <integrator type="aov"><string name="aovs" value="{aovs}"/>{inner}</integrator>
            <sensor type="perspective"><float name="fov" value="30"/>
                <transform name="to_world"><lookat origin="0, 3, 0" target="0, 0, 0" up="0, 0, -1"/></transform>
                <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
                <film type="hdrfilm"><integer name="width" value="9"/><integer name="height" value="9"/>
                    <rfilter type="box"/></film>
            </sensor>
            <shape type="rectangle">
                <transform name="to_world"><rotate x="1" angle="-90"/><scale value="10"/></transform>
                <bsdf type="diffuse"><rgb name="reflectance" value="0.25, 0.5, 0.75"/></bsdf>
            </shape>
            <emitter type="constant"/>
        </scene>"#
    )
}

#[test]
fn output_variables_hold_the_first_hits_values() {
    let text = scene("dd:depth, nn:sh_normal, p:position, alb:albedo, tc:uv, i:prim_index", true);
    let loaded = load_scene_str(&text, Path::new("aov.xml"), &LoadOptions::default()).unwrap();
    assert!(matches!(loaded.scene.integrator, IntegratorDesc::Path { .. }));
    let kinds: Vec<AovKind> = loaded.scene.aovs.iter().map(|a| a.kind).collect();
    assert_eq!(kinds[..2], [AovKind::Depth, AovKind::ShNormal]);
    let settings = loaded.scene.settings.clone();
    let rs = RenderScene::build(loaded.scene, "bvh", &AccelParams::default()).unwrap();
    let channels = raylab::render::render_aovs(&rs, &settings).unwrap();
    let names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["dd.T", "nn.X", "nn.Y", "nn.Z", "p.X", "p.Y", "p.Z", "alb.R", "alb.G", "alb.B", "tc.U", "tc.V", "i.I"]
    );
    let at = |name: &str, pixel: usize| channels.iter().find(|(n, _)| n == name).unwrap().1[pixel];
    let centre = 4 * 9 + 4;
    // Straight down: the depth is the height, within the pixel's spread of angles.
    assert!((at("dd.T", centre) - 3.0).abs() < 0.01, "{}", at("dd.T", centre));
    for p in 0..81 {
        assert!((at("nn.Y", p) - 1.0).abs() < 1e-5 && at("nn.X", p).abs() < 1e-5);
        assert!(at("p.Y", p).abs() < 1e-5);
        let albedo = Vec3::new(at("alb.R", p), at("alb.G", p), at("alb.B", p));
        assert!(albedo.abs_diff_eq(Vec3::new(0.25, 0.5, 0.75), 1e-6), "{albedo}");
        // The rectangle's (x + 1)/2 over the middle of a floor of half-width 10.
        assert!((at("tc.U", p) - 0.5).abs() < 0.06, "{}", at("tc.U", p));
        // The rectangle's two triangles (a pixel on their diagonal averages the two).
        assert!((0.0..=1.0).contains(&at("i.I", p)));
    }
    // Depth grows towards the corners as 3 / cos θ.
    assert!(at("dd.T", 0) > at("dd.T", centre) + 0.05);
}

#[test]
fn the_exr_file_holds_the_image_and_the_named_channels() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("aov.xml"), scene("dd:depth,nn:sh_normal", true)).unwrap();
    let raylab =
        |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_raylab")).args(args).current_dir(dir.path()).output().unwrap();
    let out = raylab(&["render", "aov.xml", "-o", "a.exr", "-q"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let image = exr::prelude::read_all_flat_layers_from_file(dir.path().join("a.exr")).unwrap();
    let names: Vec<String> = image.layer_data[0].channel_data.list.iter().map(|c| c.name.to_string()).collect();
    for want in ["R", "G", "B", "dd.T", "nn.X", "nn.Y", "nn.Z"] {
        assert!(names.iter().any(|n| n == want), "{want} missing from {names:?}");
    }
    // The RGB is the path tracer's image: the same as a render without the output variables.
    let plain = scene("dd:depth", true)
        .replace(r#"<string name="aovs" value="dd:depth"/>"#, "")
        .replace(r#"type="aov""#, r#"type="moment""#);
    std::fs::write(dir.path().join("plain.xml"), plain).unwrap();
    assert!(raylab(&["render", "plain.xml", "-o", "b.exr", "-q"]).status.success());
    let a = raylab::image::read_linear_image(&dir.path().join("a.exr")).unwrap();
    let b = raylab::image::read_linear_image(&dir.path().join("b.exr")).unwrap();
    assert_eq!(a.pixels, b.pixels);
    // A PNG holds the image alone, with a warning.
    let out = raylab(&["render", "aov.xml", "-o", "a.png"]);
    assert!(out.status.success() && String::from_utf8_lossy(&out.stderr).contains("written to .exr files only"));
}

#[test]
fn without_an_inner_integrator_the_image_is_the_first_variable_and_bad_entries_are_errors() {
    let load = |aovs: &str, inner: bool, lenient: bool| {
        let o = LoadOptions { lenient, ..Default::default() };
        load_scene_str(&scene(aovs, inner), Path::new("aov.xml"), &o).map_err(|e| e.to_string())
    };
    assert_eq!(load("dd:depth", false, false).unwrap().scene.integrator, IntegratorDesc::Depth);
    assert_eq!(load("nn:sh_normal,p:position", false, false).unwrap().scene.integrator, IntegratorDesc::Normals);
    assert_eq!(load("p:position", false, false).unwrap().scene.integrator, IntegratorDesc::Aov(AovKind::Position));
    assert!(load("depth", true, false).unwrap_err().contains("expected name:type"));
    assert!(load(":depth", true, false).unwrap_err().contains("name is empty"));
    let e = load("d:duv_dx", true, false).unwrap_err();
    assert!(e.contains("unsupported type") && e.contains("aov.xml:"), "{e}");
    // Under --lenient the entry is left out.
    assert_eq!(load("d:duv_dx,dd:depth", true, true).unwrap().scene.aovs.len(), 1);
    assert!(load("", false, false).unwrap_err().contains("needs an 'aovs' string"));
}

//! Participating media under `volpath`: a furnace test (a conservative medium under uniform light stays at the
//! light's radiance, whatever its phase function or chromatic extinction), Beer–Lambert absorption along a
//! chord, a camera inside a medium, `path` ignoring media as Mitsuba's does, and the loader's errors. The
//! agreement with Mitsuba's own renders is in `tests/mitsuba_refs.rs` (`tests/references/media.xml`).

use raylab::accel::AccelParams;
use raylab::geometry::Vec3;
use raylab::render::{self, Image, RenderOptions};
use raylab::scene::RenderScene;
use raylab::scene::xml::{LoadOptions, load_scene_str};
use std::path::Path;

fn load(xml: &str) -> Result<raylab::scene::Scene, String> {
    load_scene_str(xml, Path::new("media.xml"), &LoadOptions::default()).map(|l| l.scene).map_err(|e| e.to_string())
}

fn render_xml(xml: &str) -> Image {
    let s = load(xml).unwrap();
    let settings = s.settings.clone();
    let rs = RenderScene::build(s, "bvh", &AccelParams::default()).unwrap();
    let integrator = render::integrator::create(&rs.integrator, &settings);
    let out = render::render(&rs, &settings, integrator.as_ref(), RenderOptions::default()).unwrap();
    assert_eq!(out.nonfinite_samples, 0);
    out.image
}

/// A scene: `integrator` (its XML), a sphere of radius 1 at the origin with `bsdf` and the medium `medium`
/// inside, a constant sky of radiance 1, and a camera at `eye` looking at the origin.
fn scene(integrator: &str, bsdf: &str, medium: &str, eye: &str, extra: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
  {integrator}
  <sensor type="perspective"><float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="{eye}" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="512"/></sampler>
    <film type="hdrfilm"><integer name="width" value="12"/><integer name="height" value="12"/><rfilter type="box"/></film>
    {extra}
  </sensor>
  <medium type="homogeneous" id="m">{medium}</medium>
  <shape type="sphere"><float name="radius" value="1"/>{bsdf}<ref name="interior" id="m"/></shape>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
</scene>"#
    )
}

const VOLPATH: &str = r#"<integrator type="volpath"/>"#;

/// Every channel of every pixel within `tol` of `want`.
fn all_near(img: &Image, want: Vec3, tol: f32, what: &str) {
    for (i, p) in img.pixels.iter().enumerate() {
        assert!((*p - want).abs().max_element() < tol, "{what}: pixel {i} is {p}, want {want}");
    }
}

/// Inside a `null` (index-matched) sphere a medium that scatters all it stops (albedo 1) under a uniform sky
/// of radiance 1 leaves radiance 1 everywhere: what enters is what leaves, in every direction. This holds for
/// any phase function and any extinction, and fails when a collision's weight, a phase function's density or
/// the transmittance of shadow rays crossing the boundary is wrong.
#[test]
fn a_conservative_medium_in_uniform_light_is_invisible() {
    for medium in [
        r#"<rgb name="sigma_t" value="2"/><rgb name="albedo" value="1"/>"#,
        r#"<rgb name="sigma_t" value="3, 0.5, 1.5"/><rgb name="albedo" value="1"/><phase type="hg"><float name="g" value="0.7"/></phase>"#,
        r#"<rgb name="sigma_t" value="1"/><float name="scale" value="4"/><rgb name="albedo" value="1"/><phase type="hg"><float name="g" value="-0.5"/></phase>"#,
    ] {
        let xml = scene(VOLPATH, r#"<bsdf type="null"/>"#, medium, "0, 0, 4", "").replace("\"512\"", "\"2048\"");
        let img = render_xml(&xml);
        // Each pixel is noisy (a chromatic medium's collisions weigh the channels unequally), the mean is not.
        all_near(&img, Vec3::ONE, 0.35, medium);
        let mean = img.pixels.iter().fold(Vec3::ZERO, |a, p| a + *p) / img.pixels.len() as f32;
        assert!((mean - Vec3::ONE).abs().max_element() < 0.01, "{medium}: mean {mean}");
    }
}

/// A purely absorbing medium (albedo 0) lets through `exp(−σ_t d)` of the sky along a chord of length `d`:
/// the pixel at the centre of the view looks through the sphere's diameter, 2.
#[test]
fn an_absorbing_medium_attenuates_by_beer_lambert() {
    let sigma = Vec3::new(0.3, 0.8, 1.5);
    let medium =
        format!(r#"<rgb name="sigma_t" value="{}, {}, {}"/><rgb name="albedo" value="0"/>"#, sigma.x, sigma.y, sigma.z);
    // A narrow view so that every pixel's chord is within a percent of the diameter.
    let narrow =
        scene(VOLPATH, r#"<bsdf type="null"/>"#, &medium, "0, 0, 30", "").replace("value=\"50\"", "value=\"0.2\"");
    let img = render_xml(&narrow);
    let want = Vec3::new((-2.0 * sigma.x).exp(), (-2.0 * sigma.y).exp(), (-2.0 * sigma.z).exp());
    let mean = img.pixels.iter().fold(Vec3::ZERO, |a, p| a + *p) / img.pixels.len() as f32;
    assert!(((mean - want) / want).abs().max_element() < 0.02, "mean {mean}, want {want}");
    // `path` ignores media, as Mitsuba's does: the sky shows through the null sphere unchanged.
    let img = render_xml(&narrow.replace("volpath", "path"));
    all_near(&img, Vec3::ONE, 1e-5, "path");
}

/// A camera inside a medium (the sensor's `medium`) of albedo 1 that fills the sphere, under the sky: the
/// same radiance 1 as from outside; and of albedo 0, the sky dimmed by the transmittance to the sphere's wall.
#[test]
fn a_camera_inside_a_medium() {
    let medium = r#"<rgb name="sigma_t" value="1.5"/><rgb name="albedo" value="1"/>"#;
    let inside = scene(VOLPATH, r#"<bsdf type="null"/>"#, medium, "0.2, 0.1, 0.3", r#"<ref name="medium" id="m"/>"#);
    all_near(&render_xml(&inside), Vec3::ONE, 0.08, "camera in the medium");
    // An absorbing medium around the camera darkens the view by its transmittance to the sphere's wall.
    let dark = inside.replace(r#"<rgb name="albedo" value="1"/>"#, r#"<rgb name="albedo" value="0"/>"#);
    let img = render_xml(&dark);
    // The wall is 0.63 to 1.37 away; each pixel is the fraction of 512 samples that get through, within a few
    // binomial standard deviations (0.015 to 0.02) of its transmittance.
    let (lo, hi) = ((-1.5f32 * 1.4).exp(), (-1.5f32 * 0.6).exp());
    for p in &img.pixels {
        assert!(p.max_element() < hi + 0.1 && p.min_element() > lo - 0.1, "{p} outside [{lo}, {hi}]");
    }
    let mean = img.pixels.iter().fold(Vec3::ZERO, |a, p| a + *p) / img.pixels.len() as f32;
    assert!(mean.min_element() > lo && mean.max_element() < hi, "mean {mean} outside [{lo}, {hi}]");
}

#[test]
fn media_errors_name_the_file_and_line() {
    let bad = |medium_attrs: &str, body: &str| {
        let xml = format!(
            "<scene version=\"3.0.0\">\n<medium type=\"{medium_attrs}\" id=\"m\">\n{body}</medium>\n\
             <shape type=\"sphere\"><ref name=\"interior\" id=\"m\"/></shape>\n</scene>"
        );
        load(&xml).unwrap_err()
    };
    let e = bad("heterogeneous", "");
    assert!(e.contains("media.xml:2:1") && e.contains("unsupported medium type 'heterogeneous'"), "{e}");
    let e = bad("homogeneous", "<phase type=\"hg\"><float name=\"g\" value=\"1\"/></phase>\n");
    assert!(e.contains("media.xml:3:") && e.contains("g 1 must be strictly between -1 and 1"), "{e}");
    let e = bad("homogeneous", "<float name=\"scale\" value=\"-2\"/>\n");
    assert!(e.contains("media.xml:2:1") && e.contains("scale -2 must be finite and not negative"), "{e}");
    let e = bad("homogeneous", "<rgb name=\"sigma_t\" value=\"-1\"/>\n");
    assert!(e.contains("media.xml:3:"), "{e}");
    let xml = "<scene version=\"3.0.0\">\n<bsdf type=\"diffuse\" id=\"b\"/>\n<shape type=\"sphere\"><ref name=\"interior\" id=\"b\"/></shape>\n</scene>";
    let e = load(xml).unwrap_err();
    assert!(e.contains("media.xml:3:") && e.contains("'interior' must be a medium, found <bsdf>"), "{e}");
}

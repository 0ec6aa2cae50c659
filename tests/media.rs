//! Participating media under `volpath`: a furnace test (a conservative medium under uniform light stays at the
//! light's radiance, whatever its phase function or chromatic extinction), Beer–Lambert absorption along a
//! chord, a camera inside a medium, `path` ignoring media as Mitsuba's does, heterogeneous media (a constant
//! volume as a homogeneous medium, absorption through a grid), and the loader's errors. The
//! agreement with Mitsuba's own renders is in `tests/mitsuba_refs.rs` (`tests/references/media.xml`).

mod common;

use raylab::accel::AccelParams;
use raylab::geometry::Vec3;
use raylab::render::{self, Image, RenderOptions};
use raylab::scene::RenderScene;
use raylab::scene::xml::{LoadOptions, load_scene_str};
use std::path::Path;

fn load(xml: &str) -> Result<raylab::scene::Scene, String> {
    load_in(Path::new("."), xml)
}

/// Loads scene text as if it were `dir/media.xml`.
fn load_in(dir: &Path, xml: &str) -> Result<raylab::scene::Scene, String> {
    load_scene_str(xml, &dir.join("media.xml"), &LoadOptions::default()).map(|l| l.scene).map_err(|e| e.to_string())
}

fn render_xml(xml: &str) -> Image {
    render_scene(load(xml).unwrap())
}

fn render_scene(s: raylab::scene::Scene) -> Image {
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
    let e = bad("nested", "");
    assert!(e.contains("media.xml:2:1") && e.contains("unsupported medium type 'nested'"), "{e}");
    let e = bad("homogeneous", "<volume type=\"gridvolume\" name=\"sigma_t\"/>\n");
    assert!(e.contains("media.xml:3:1") && e.contains("a gridvolume needs a filename"), "{e}");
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

/// A Mitsuba `.vol` file of `res` voxels of one channel, x fastest.
fn vol(res: [usize; 3], values: &[f32]) -> Vec<u8> {
    common::vol_file(res, 1, values)
}

fn mean(img: &Image) -> Vec3 {
    img.pixels.iter().fold(Vec3::ZERO, |a, p| a + *p) / img.pixels.len() as f32
}

/// A `heterogeneous` medium of a constant volume covering the sphere renders as the `homogeneous` medium of the
/// same coefficients (delta tracking against a majorant equal to the extinction never takes a null collision).
#[test]
fn a_constant_heterogeneous_medium_is_the_homogeneous_one() {
    let light = r#"<shape type="rectangle"><transform name="to_world"><scale value="0.5"/><rotate x="1" angle="90"/><translate y="2"/></transform><emitter type="area"><rgb name="radiance" value="8"/></emitter></shape>"#;
    let homogeneous = r#"<rgb name="sigma_t" value="1.5, 0.8, 2"/><rgb name="albedo" value="0.8, 0.6, 0.9"/><phase type="hg"><float name="g" value="0.4"/></phase>"#;
    let heterogeneous = r#"<volume type="constvolume" name="sigma_t"><rgb name="value" value="1.5, 0.8, 2"/><transform name="to_world"><scale value="4"/><translate value="-2, -2, -2"/></transform></volume><volume type="constvolume" name="albedo"><rgb name="value" value="0.8, 0.6, 0.9"/></volume><phase type="hg"><float name="g" value="0.4"/></phase>"#;
    let a = mean(&render_xml(
        &scene(VOLPATH, r#"<bsdf type="null"/>"#, homogeneous, "0, 0, 4", "")
            .replace("</scene>", &format!("{light}</scene>")),
    ));
    let xml = scene(VOLPATH, r#"<bsdf type="null"/>"#, heterogeneous, "0, 0, 4", "")
        .replace(r#"type="homogeneous" id="m""#, r#"type="heterogeneous" id="m""#)
        .replace("</scene>", &format!("{light}</scene>"));
    let b = mean(&render_xml(&xml));
    assert!(((a - b) / a).abs().max_element() < 0.02, "homogeneous {a}, heterogeneous {b}");
}

/// Absorption through a grid: two voxels along x of extinction `a` and `b`, interpolated between their centres
/// (x = 1/4 and 3/4) and clamped beyond, integrate to `(a + b) / 2` across the unit cube, so a ray along x sees
/// the sky through it dimmed to `exp(−(a + b) / 2)`; the cube is a `null` shape whose interior is the medium.
#[test]
fn absorption_through_a_grid_volume() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (0.4f32, 2.0f32);
    std::fs::write(dir.path().join("g.vol"), vol([2, 1, 1], &[a, b])).unwrap();
    let xml = r#"<scene version="3.0.0">
  <integrator type="volpath"/>
  <sensor type="perspective"><float name="fov" value="0.5"/>
    <transform name="to_world"><lookat origin="-40, 0.5, 0.5" target="0.5, 0.5, 0.5" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="1024"/></sampler>
    <film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/><rfilter type="box"/></film>
  </sensor>
  <medium type="heterogeneous" id="m">
    <volume type="gridvolume" name="sigma_t"><string name="filename" value="g.vol"/></volume>
    <rgb name="albedo" value="0"/>
  </medium>
  <shape type="cube"><transform name="to_world"><scale value="0.5"/><translate value="0.5, 0.5, 0.5"/></transform>
    <bsdf type="null"/><ref name="interior" id="m"/></shape>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
</scene>"#;
    let img = render_scene(load_in(dir.path(), xml).unwrap());
    let want = (-(a + b) / 2.0).exp();
    let m = mean(&img);
    assert!((m - Vec3::splat(want)).abs().max_element() < 0.02, "mean {m}, want {want}");
    // A file shorter than its header says, or missing, is an error naming it.
    std::fs::write(dir.path().join("g.vol"), &vol([2, 1, 1], &[a, b])[..50]).unwrap();
    let e = load_in(dir.path(), xml).unwrap_err();
    assert!(e.contains("g.vol") && e.contains("but the file has 50"), "{e}");
    std::fs::remove_file(dir.path().join("g.vol")).unwrap();
    let e = load_in(dir.path(), xml).unwrap_err();
    assert!(e.contains("g.vol") && e.contains("not found"), "{e}");
}

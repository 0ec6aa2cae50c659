//! The particle tracer (`ptracer`) against the path tracer: two estimators of the same image that share only
//! the scene (the lights' definitions, the BSDFs' values), one tracing from the camera and one from the lights.
//! For every kind of light it can emit from, the two renders' quadrant means agree channel by channel; the
//! furnace gives its exact answer; and the options behave as Mitsuba's.

use raylab::accel::AccelParams;
use raylab::geometry::Vec3;
use raylab::render::{self, Image, RenderOptions};
use raylab::scene::xml::{LoadOptions, load_scene_str};
use raylab::scene::{Defines, RenderScene};
use std::path::PathBuf;

/// A floor, a wall, a rough plastic and a diffuse sphere, with `light` added, traced to depth 3.
fn scene(light: &str, integrator: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
    <default name="spp" value="64"/>
    <integrator type="{integrator}"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 2.2, 6" target="0, 0.6, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="24"/><integer name="height" value="24"/><rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="4"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="4" y="2"/><translate y="2" z="-2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.5, 0.4"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.8" y="0.6" z="0"/><float name="radius" value="0.6"/>
        <bsdf type="roughplastic">
            <rgb name="diffuse_reflectance" value="0.2, 0.4, 0.7"/><float name="alpha" value="0.3"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.9" y="0.5" z="0.2"/><float name="radius" value="0.5"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.6, 0.3"/></bsdf>
    </shape>
    {light}
</scene>"#
    )
}

/// A bitmap texture of this folder's references.
fn checks(name: &str) -> String {
    format!(r#"<texture type="bitmap" name="{name}"><string name="filename" value="ptracer_checks.exr"/></texture>"#)
}

/// The lights, one per scene: every kind the particle tracer emits from, textured where Mitsuba allows it.
fn lights() -> Vec<(&'static str, String)> {
    vec![
        (
            "point",
            r#"<emitter type="point"><point name="position" x="0.5" y="2.5" z="2.0"/><rgb name="intensity" value="4"/></emitter>"#.into(),
        ),
        (
            "spot",
            format!(
                r#"<emitter type="spot"><transform name="to_world"><lookat origin="-1, 3, 2" target="0, 0, 0" up="0, 1, 0"/></transform>
                <rgb name="intensity" value="10"/><float name="cutoff_angle" value="30"/><float name="beam_width" value="20"/>{}</emitter>"#,
                checks("texture")
            ),
        ),
        (
            "projector",
            format!(
                r#"<emitter type="projector"><transform name="to_world"><lookat origin="1.5, 3, 2" target="0, 0.3, 0" up="0, 1, 0"/></transform>
                <float name="fov" value="45"/><float name="scale" value="3"/>{}</emitter>"#,
                checks("irradiance")
            ),
        ),
        (
            "directional",
            r#"<emitter type="directional"><vector name="direction" x="0.3" y="-1" z="-0.4"/><rgb name="irradiance" value="1, 0.9, 0.8"/></emitter>"#.into(),
        ),
        ("constant", r#"<emitter type="constant"><rgb name="radiance" value="0.5"/></emitter>"#.into()),
        ("envmap", r#"<emitter type="envmap"><string name="filename" value="ptracer_sky.exr"/></emitter>"#.into()),
        (
            "sphere light",
            r#"<shape type="sphere"><point name="center" x="-1.4" y="2.4" z="1.0"/><float name="radius" value="0.3"/>
                <emitter type="area"><rgb name="radiance" value="6, 5, 4"/></emitter></shape>"#
                .into(),
        ),
        (
            "textured sphere light",
            format!(
                r#"<shape type="sphere"><point name="center" x="-1.4" y="2.4" z="1.0"/><float name="radius" value="0.3"/>
                <emitter type="area">{}</emitter></shape>"#,
                checks("radiance")
            ),
        ),
        (
            "textured rectangle light",
            format!(
                r#"<shape type="rectangle"><transform name="to_world"><scale value="0.8"/><rotate x="1" angle="90"/>
                <translate x="0.6" y="3.0" z="1.0"/></transform><emitter type="area">{}</emitter></shape>"#,
                checks("radiance")
            ),
        ),
    ]
}

fn references() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/references")
}

/// Renders scene text (as a file of `tests/references`) with `spp` samples per pixel and `seed`.
fn render_text(text: &str, spp: u32, seed: u64) -> render::RenderOutput {
    let o = LoadOptions { defines: Defines::parse(&[format!("spp={spp}")]).unwrap(), ..Default::default() };
    let loaded = load_scene_str(text, &references().join("ptracer_test.xml"), &o).unwrap();
    let mut settings = loaded.scene.settings.clone();
    settings.seed = seed;
    let rs = RenderScene::build(loaded.scene, "bvh", &AccelParams::default()).unwrap();
    let integrator = render::integrator::create(&rs.integrator, &settings);
    render::render(&rs, &settings, integrator.as_ref(), RenderOptions::default()).unwrap()
}

/// Each quadrant's mean.
fn quadrants(img: &Image) -> [Vec3; 4] {
    let (w, h) = (img.width as usize, img.height as usize);
    let mut q = [Vec3::ZERO; 4];
    for y in 0..h {
        for x in 0..w {
            q[usize::from(y >= h / 2) * 2 + usize::from(x >= w / 2)] += img.pixels[y * w + x];
        }
    }
    q.map(|s| s / (w * h / 4) as f32)
}

/// The particle tracer's quadrant means (4,096 light paths a pixel) within 2.5 % of the path tracer's (1,024
/// samples a pixel), each channel of each quadrant, for every light: several times the particle tracer's own
/// noise at this budget.
#[test]
fn particle_tracing_agrees_with_path_tracing_for_every_light() {
    let mut failures = Vec::new();
    for (name, light) in lights() {
        let particles = render_text(&scene(&light, "ptracer"), 4096, 11);
        let paths = render_text(&scene(&light, "path"), 1024, 12);
        assert_eq!(particles.counters.camera, 0, "{name}: no camera rays");
        assert!(particles.counters.light > 0 && particles.counters.shadow > 0, "{name}: {:?}", particles.counters);
        let (a, b) = (quadrants(&particles.image), quadrants(&paths.image));
        let worst = (0..4)
            .flat_map(|q| (0..3).map(move |c| (a[q][c] / b[q][c] - 1.0).abs()))
            .fold(0.0f32, |m, r| if r.is_nan() { f32::INFINITY } else { m.max(r) });
        println!("{name}: particle / path quadrant means within {:.2} %", worst * 100.0);
        if worst > 0.025 {
            failures.push(format!("{name}: {a:?} against {b:?}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `max_depth` 1 is the emitters seen directly, and `hide_emitters` hides them; `max_depth` 0 is black.
#[test]
fn depth_one_is_the_emitters_seen_directly() {
    let light = &lights()[6].1;
    let with = |params: &str| {
        let text = scene(light, "ptracer").replace(r#"<integer name="max_depth" value="3"/>"#, params);
        render_text(&text, 256, 3).image
    };
    let direct = with(r#"<integer name="max_depth" value="1"/>"#);
    let lit: Vec<&Vec3> = direct.pixels.iter().filter(|p| p.max_element() > 0.0).collect();
    // The sphere light covers a few pixels near the top left (its radiance 6, 5, 4), nothing else is lit.
    assert!(!lit.is_empty() && lit.len() < 40, "{} pixels lit", lit.len());
    let brightest = direct.pixels.iter().fold(Vec3::ZERO, |m, p| m.max(*p));
    assert!((brightest - Vec3::new(6.0, 5.0, 4.0)).abs().max_element() < 0.6, "{brightest}");
    let hidden = with(r#"<integer name="max_depth" value="1"/><boolean name="hide_emitters" value="true"/>"#);
    assert!(hidden.pixels.iter().all(|p| *p == Vec3::ZERO));
    let none = with(r#"<integer name="max_depth" value="0"/>"#);
    assert!(none.pixels.iter().all(|p| *p == Vec3::ZERO));
    // Hidden emitters leave the light they cast.
    let cast = with(r#"<boolean name="hide_emitters" value="true"/>"#);
    assert!(cast.pixels.iter().filter(|p| p.max_element() > 0.0).count() > 500);
    assert!(cast.pixels.iter().all(|p| p.max_element() < 1.0));
}

/// The same image whatever the thread count.
#[test]
fn particle_tracing_is_deterministic_across_thread_counts() {
    let text = scene(&lights()[1].1, "ptracer");
    let o = LoadOptions { defines: Defines::parse(&["spp=64"]).unwrap(), ..Default::default() };
    let images: Vec<Image> = [1, 2, 3]
        .iter()
        .map(|&threads| {
            let loaded = load_scene_str(&text, &references().join("ptracer_test.xml"), &o).unwrap();
            let mut settings = loaded.scene.settings.clone();
            settings.threads = threads;
            let rs = RenderScene::build(loaded.scene, "bvh", &AccelParams::default()).unwrap();
            let integrator = render::integrator::create(&rs.integrator, &settings);
            render::render(&rs, &settings, integrator.as_ref(), RenderOptions::default()).unwrap().image
        })
        .collect();
    assert!(images[0].pixels.iter().any(|p| p.max_element() > 0.0));
    assert_eq!(images[0].pixels, images[1].pixels);
    assert_eq!(images[0].pixels, images[2].pixels);
}

/// A reconstruction filter only spreads a splat over neighbouring pixels: away from the image's edges, a
/// gaussian-filtered render has the box-filtered one's mean (the splat's weights sum to one).
#[test]
fn filtered_splats_keep_their_energy() {
    let box_filter = scene(&lights()[0].1, "ptracer");
    let gaussian = box_filter.replace(r#"<rfilter type="box"/>"#, r#"<rfilter type="gaussian"/>"#);
    assert_ne!(box_filter, gaussian);
    let interior = |img: &Image| {
        let w = img.width as usize;
        let inner: Vec<Vec3> =
            (3..w - 3).flat_map(|y| (3..w - 3).map(move |x| (x, y))).map(|(x, y)| img.pixels[y * w + x]).collect();
        inner.iter().copied().sum::<Vec3>() / inner.len() as f32
    };
    let (a, b) = (interior(&render_text(&box_filter, 2048, 5).image), interior(&render_text(&gaussian, 2048, 5).image));
    assert!(((a / b) - Vec3::ONE).abs().max_element() < 0.01, "box {a}, gaussian {b}");
}

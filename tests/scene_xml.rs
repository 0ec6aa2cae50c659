//! Mitsuba-style scene files: the report's scenes and Mitsuba's own load and render recognisably; every XML
//! feature; every error names file:line:column.

mod common;

use raylab::accel::AccelParams;
use raylab::geometry::Vec3;
use raylab::render::{self, Image, PhongIntegrator, RenderOptions};
use raylab::scene::phong::{PhongKind, PhongView};
use raylab::scene::xml::{FieldOfView, FovAxis, LoadOptions, LoadedScene, load_scene, load_scene_str};
use raylab::scene::{
    BsdfDesc, Defines, EmitterDesc, FilterDesc, FloatParam, IntegratorDesc, Projection, RenderScene, Scene,
};
use std::path::{Path, PathBuf};

fn opts() -> LoadOptions {
    LoadOptions::default()
}

fn with_defines(d: &[&str]) -> LoadOptions {
    LoadOptions { defines: Defines::parse(d).unwrap(), ..Default::default() }
}

/// Loads scene text as if it were `dir/test.xml`.
fn load_in(dir: &Path, text: &str, o: &LoadOptions) -> Result<LoadedScene, String> {
    load_scene_str(text, &dir.join("test.xml"), o).map_err(|e| e.to_string())
}

fn load(text: &str) -> Result<LoadedScene, String> {
    load_in(Path::new("/nonexistent-dir"), text, &opts())
}

fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">\n{body}\n</scene>\n")
}

/// Renders `scene` small, by brute force.
fn render_small(mut scene: Scene, w: u32, h: u32) -> Image {
    scene.settings.width = w;
    scene.settings.height = h;
    scene.settings.samples_per_pixel = 1;
    scene.settings.light_samples = 4;
    let settings = scene.settings.clone();
    let rs = RenderScene::build(scene, "none", &AccelParams::parse::<&str>(&[]).unwrap()).unwrap();
    let integrator = PhongIntegrator { max_depth: settings.max_depth, light_samples: settings.light_samples };
    render::render(&rs, &settings, &integrator, RenderOptions::default()).unwrap().image
}

/// Mean colour of a rectangle of pixels given in fractions of the image.
fn mean(img: &Image, x0: f32, x1: f32, y0: f32, y1: f32) -> Vec3 {
    let (w, h) = (img.width as f32, img.height as f32);
    let mut sum = Vec3::ZERO;
    let mut n = 0;
    for y in (y0 * h) as u32..(y1 * h) as u32 {
        for x in (x0 * w) as u32..(x1 * w) as u32 {
            sum += img.pixels[(y * img.width + x) as usize];
            n += 1;
        }
    }
    sum / n.max(1) as f32
}

fn shared(rel: &str) -> Option<PathBuf> {
    common::data_file(rel)
}

#[test]
fn mitsuba_cbox_rgb_loads_and_renders() {
    let Some(path) = shared("scenes/mitsuba-data/scenes/cbox/cbox-rgb.xml") else { return };
    let l = load_scene(&path, &opts()).unwrap();
    let s = &l.scene;
    assert_eq!(s.meshes.len(), 8);
    assert_eq!((s.settings.width, s.settings.height, s.settings.samples_per_pixel), (256, 256, 256));
    assert_eq!(s.settings.max_depth, 5, "path max_depth 6 = raylab depth 5");
    assert_eq!(s.integrator, IntegratorDesc::Path { max_depth: 6, rr_depth: 5, hide_emitters: false });
    assert_eq!(PhongView::of(s).point_lights.len(), 1, "the luminaire's point light");
    assert!(s.materials.iter().any(|m| m.is_emissive()), "the luminaire is visible as an emitter");
    let img = render_small(l.scene, 48, 48);
    // Camera looks down +z: the red wall (x = 556) is on the left, the green one (x = 0) on the right.
    let left = mean(&img, 0.02, 0.12, 0.2, 0.6);
    let right = mean(&img, 0.88, 0.98, 0.2, 0.6);
    let back = mean(&img, 0.4, 0.6, 0.15, 0.3);
    assert!(left.x > 2.0 * left.y && left.x > 0.05, "red wall {left}");
    assert!(right.y > 2.0 * right.x && right.y > 0.05, "green wall {right}");
    assert!(back.min_element() > 0.05, "lit back wall {back}");
}

#[test]
fn mitsuba_simple_loads_and_renders() {
    let Some(path) = shared("scenes/mitsuba-tutorials/scenes/simple.xml") else { return };
    let l = load_scene(&path, &with_defines(&["spp=1", "res=32"])).unwrap();
    let s = &l.scene;
    assert_eq!(s.triangle_count(), 2256);
    assert_eq!((s.settings.width, s.settings.samples_per_pixel), (32, 1), "-D overrides the defaults");
    let view = PhongView::of(s);
    assert_eq!(view.point_lights.len(), 2);
    assert_eq!(view.point_lights[0].intensity, Vec3::splat(400.0), "Mitsuba intensity 100 = Phong 400");
    assert_eq!(s.settings.max_depth, 1, "direct integrator");
    assert!(s.meshes[0].mesh.normals.is_some(), "smooth normals computed as Mitsuba does");
    let img = render_small(l.scene, 32, 32);
    let teapot = mean(&img, 0.4, 0.6, 0.45, 0.6);
    assert!(teapot.x > 0.1 && teapot.y > 0.1 && teapot.z < 0.02, "a yellow teapot {teapot}");
    let corner = mean(&img, 0.0, 0.1, 0.0, 0.1);
    assert_eq!(corner, Vec3::ZERO, "black background");
}

fn report_scene(name: &str, spheres: usize) {
    let Some(data) = common::data_dir() else { return };
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes").join(format!("{name}.xml"));
    let o = LoadOptions { extra_folders: vec![data.join("models")], ..Default::default() };
    let l = load_scene(&path, &o).unwrap();
    let s = &l.scene;
    assert_eq!(s.spheres.len(), spheres, "{name}: one sphere per vertex");
    assert_eq!(s.triangle_count(), 2, "{name}: the floor");
    assert_eq!((s.settings.width, s.settings.height, s.settings.samples_per_pixel), (640, 480, 2));
    assert_eq!(PhongView::of(s).point_lights.len(), 1);
    assert_eq!(s.integrator, IntegratorDesc::Phong, "{name}: the report's integrator");
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    // The camera looks at the model: the model's centre projects near the image centre.
    let c = s.spheres.iter().fold(raylab::geometry::Aabb::EMPTY, |b, o| b.union(&o.sphere.bounds())).center();
    let view = (s.camera.look_at - s.camera.position).normalize();
    let to_c = (c - s.camera.position).normalize();
    assert!(view.dot(to_c) > 0.99, "{name}: model in view");
}

#[test]
fn report_scenes_load_every_vertex_as_a_sphere() {
    report_scene("bunny", 35_947);
    report_scene("armadillo", 49_990);
    report_scene("igea", 134_345);
}

#[test]
fn cornell_scene_file_matches_the_builtin() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell.xml");
    let l = load_scene(&path, &opts()).unwrap();
    let b = raylab::scene::builtin::build("cornell", &Defines::default()).unwrap();
    assert_eq!(l.scene.spheres.len(), b.spheres.len());
    assert_eq!(l.scene.triangle_count(), b.triangle_count());
    for (a, e) in l.scene.spheres.iter().zip(&b.spheres) {
        assert!(
            (a.sphere.center - e.sphere.center).length() < 1e-5 && (a.sphere.radius - e.sphere.radius).abs() < 1e-6
        );
        let (ma, me) = (&l.scene.materials[a.material as usize], &b.materials[e.material as usize]);
        let (ea, ee) = (ma.emission.unwrap_or(Vec3::ZERO), me.emission.unwrap_or(Vec3::ZERO));
        assert!((ea - ee).length() < 1e-2 * ee.length().max(1.0), "{ma:?} {me:?}");
    }
    assert!((l.scene.camera.vfov_degrees - b.camera.vfov_degrees).abs() < 1e-4);
    let bigger = load_scene(&path, &with_defines(&["light_radius=0.3"])).unwrap();
    assert!((bigger.scene.spheres[2].sphere.radius - 0.3).abs() < 1e-6);
}

#[test]
fn shapes_transforms_and_materials() {
    let l = load(&scene(
        r#"
    <bsdf type="twosided" id="mat"><bsdf type="diffuse"><rgb name="reflectance" value="0.2 0.4 0.6"/></bsdf></bsdf>
    <shape type="sphere">
        <transform name="to_world"><scale value="0.5"/><translate x="-0.3" y="-0.5" z="0.2"/></transform>
        <bsdf type="conductor"/>
    </shape>
    <shape type="sphere"><point name="center" value="1, 2, 3"/><float name="radius" value="2"/>
        <bsdf type="dielectric"><string name="int_ior" value="water"/><float name="ext_ior" value="1"/></bsdf></shape>
    <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="-90"/><scale x="2" y="1" z="3"/></transform><ref id="mat"/></shape>
    <shape type="cube"><transform name="to_world"><matrix value="1 0 0 5  0 1 0 0  0 0 1 0  0 0 0 1"/></transform>
        <bsdf type="roughconductor"><float name="alpha" value="0.2"/></bsdf></shape>
    <shape type="cube"><bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.3"/><float name="raylab_shininess" value="7"/></bsdf></shape>
    "#,
    ))
    .unwrap();
    let s = &l.scene;
    let view = PhongView::of(s);
    let sp = &s.spheres[0].sphere;
    assert!((sp.center - Vec3::new(-0.3, -0.5, 0.2)).length() < 1e-6 && (sp.radius - 0.5).abs() < 1e-6);
    assert!(matches!(s.materials[s.spheres[0].material as usize].bsdf, BsdfDesc::Conductor { eta: None, k: None, .. }));
    assert!(
        matches!(view.sphere_materials[s.spheres[0].material as usize].kind, PhongKind::Reflective { reflectance } if reflectance == Vec3::ONE)
    );
    assert!(
        matches!(s.materials[s.spheres[1].material as usize].bsdf, BsdfDesc::Dielectric { int_ior, ext_ior, .. } if int_ior == 1.333 && ext_ior == 1.0)
    );
    assert!(
        matches!(view.sphere_materials[s.spheres[1].material as usize].kind, PhongKind::Refractive { ior } if (ior - 1.333).abs() < 1e-4)
    );
    let rect = &s.meshes[0];
    assert!(matches!(s.materials[rect.material as usize].bsdf, BsdfDesc::TwoSided { .. }));
    assert_eq!(view.mesh_materials[rect.material as usize].color, Vec3::new(0.2, 0.4, 0.6));
    let b = rect.mesh.bounds();
    // Rotated to face +y, then scaled: x in [-2, 2], y = 0, z in [-3, 3].
    assert!(
        (b.min - Vec3::new(-2.0, 0.0, -3.0)).length() < 1e-5 && (b.max - Vec3::new(2.0, 0.0, 3.0)).length() < 1e-5,
        "{b:?}"
    );
    assert!(rect.mesh.triangle(0).normal().y > 0.99);
    assert_eq!(s.meshes[1].mesh.bounds().center(), Vec3::new(5.0, 0.0, 0.0));
    assert!(
        matches!(view.mesh_materials[s.meshes[1].material as usize].kind, PhongKind::Glossy { shininess, .. } if (shininess - 48.0).abs() < 1e-3)
    );
    assert!(
        matches!(view.mesh_materials[s.meshes[2].material as usize].kind, PhongKind::Glossy { shininess, .. } if shininess == 7.0)
    );
}

#[test]
fn lights_and_extras() {
    let l = load(&scene(
        r#"
    <rgb name="raylab_ambient" value="0.1"/>
    <shape type="sphere"><emitter type="area"><rgb name="radiance" value="3.14159265"/></emitter></shape>
    <shape type="rectangle"><emitter type="area"><rgb name="radiance" value="2"/></emitter></shape>
    <emitter type="point"><transform name="to_world"><translate x="1" y="2" z="3"/></transform><spectrum name="intensity" value="5"/></emitter>
    <emitter type="directional"><vector name="direction" x="0" y="-1" z="0"/><rgb name="irradiance" value="1"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.25"/></emitter>
    "#,
    ))
    .unwrap();
    let s = &l.scene;
    let view = PhongView::of(s);
    let e = view.sphere_materials[s.spheres[0].material as usize].emission;
    assert!((e - Vec3::ONE).length() < 1e-5, "sphere emission L/pi: {e}");
    assert_eq!(view.point_lights.len(), 3, "rectangle emitter, point, directional");
    // Rectangle of area 4 and radiance 2: Phong intensity 4 L A = 32, just in front of it.
    assert!((view.point_lights[0].intensity - Vec3::splat(32.0)).length() < 1e-3);
    assert!(view.point_lights[0].position.z > 0.0);
    assert_eq!(view.point_lights[1].position, Vec3::new(1.0, 2.0, 3.0));
    // A uniform spectrum on an emitter is a flat spectrum's sRGB colour (Mitsuba's RGB variants).
    let flat = raylab::scene::spectrum::uniform_spectrum(5.0, raylab::scene::spectrum::SpectrumUse::Emission);
    assert_eq!(view.point_lights[1].intensity, flat * 4.0);
    assert!(view.point_lights[2].position.y > 100.0, "the sun is far up");
    assert_eq!(s.settings.background, Vec3::splat(0.25));
    assert_eq!(view.ambient, Vec3::splat(0.1), "raylab_ambient wins over the constant emitter");
}

#[test]
fn sensor_film_sampler_and_integrator() {
    let l = load(&scene(
        r#"
    <integrator type="moment"><integrator type="path"><integer name="max_depth" value="-1"/><integer name="raylab_light_samples" value="3"/></integrator></integrator>
    <sensor type="perspective">
        <float name="fov" value="90"/><float name="near_clip" value="0.1"/>
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="7"/><integer name="seed" value="9"/></sampler>
        <film type="hdrfilm"><integer name="width" value="400"/><integer name="height" value="200"/><rfilter type="box"/></film>
    </sensor>
    <shape type="sphere"/>"#,
    ))
    .unwrap();
    let s = &l.scene;
    assert_eq!((s.settings.width, s.settings.height, s.settings.samples_per_pixel, s.settings.seed), (400, 200, 7, 9));
    assert_eq!((s.settings.max_depth, s.settings.light_samples), (16, 3));
    assert_eq!(s.integrator, IntegratorDesc::DEFAULT_PATH);
    assert_eq!((s.camera.near_clip, s.camera.far_clip), (0.1, 1e4));
    assert_eq!(s.camera.position, Vec3::new(0.0, 0.0, 5.0));
    assert!((s.camera.look_at - Vec3::new(0.0, 0.0, 4.0)).length() < 1e-6);
    // 90 degrees across a 2:1 image: tan(v/2) = 1/2.
    assert!((s.camera.vfov_degrees - 2.0 * 0.5f32.atan().to_degrees()).abs() < 1e-3, "{}", s.camera.vfov_degrees);
    let fov = l.fov.unwrap();
    assert!((fov.vertical(100, 100) - 90.0).abs() < 1e-3, "recomputed for another size");
}

#[test]
fn an_area_light_without_a_bsdf_reflects_nothing() {
    // Mitsuba's `Shape` gives a shape without a bsdf diffuse 0.5, and diffuse 0 when it has an area emitter.
    let l = load(&scene(
        r#"<shape type="rectangle"><emitter type="area"><rgb name="radiance" value="3"/></emitter></shape>
    <shape type="sphere"/>"#,
    ))
    .unwrap();
    let s = &l.scene;
    let light = &s.materials[s.meshes[0].material as usize];
    assert_eq!(light.emission, Some(Vec3::splat(3.0)));
    assert_eq!(light.bsdf, BsdfDesc::Diffuse { reflectance: Vec3::ZERO.into() });
    assert_eq!(s.materials[s.spheres[0].material as usize].bsdf, BsdfDesc::default_diffuse());
}

/// Values Mitsuba accepts that Bitterli's scenes use: a colour where one number is wanted (a `mask`'s opacity:
/// the mean of its channels, as Mitsuba's `eval_1` reads it), and a conductor's `eta` and `k` with a channel
/// below zero (an RGB fit of a measured spectrum; Mitsuba takes it as given). Other colours stay non-negative.
#[test]
fn colours_for_numbers_and_signed_conductor_indices() {
    let l = load(&scene(
        r#"<shape type="sphere"><bsdf type="mask"><rgb name="opacity" value="0.2, 0.6, 1.0"/><bsdf type="diffuse"/></bsdf></shape>
    <shape type="sphere"><bsdf type="roughconductor"><rgb name="eta" value="-0.0485226, 4.14275, 4.66977"/>
        <rgb name="k" value="-0.0363742, 2, 3"/></bsdf></shape>"#,
    ))
    .unwrap();
    let s = &l.scene;
    let opacity = match &s.materials[s.spheres[0].material as usize].bsdf {
        BsdfDesc::Mask { opacity: FloatParam::Constant(x), .. } => *x,
        other => panic!("{other:?}"),
    };
    assert!((opacity - 0.6).abs() < 1e-6, "{opacity}");
    let BsdfDesc::RoughConductor { eta: Some(raylab::scene::SpectrumParam::Constant(eta)), .. } =
        &s.materials[s.spheres[1].material as usize].bsdf
    else {
        panic!("{:?}", s.materials[s.spheres[1].material as usize].bsdf)
    };
    assert_eq!(eta.x, -0.0485226);
    let e = load(&scene(
        r#"<shape type="sphere"><bsdf type="diffuse"><rgb name="reflectance" value="-0.1, 0.5, 0.5"/></bsdf></shape>"#,
    ))
    .unwrap_err();
    assert!(e.contains("must not be negative"), "{e}");
}

#[test]
fn reconstruction_filters() {
    let filter = |f: &str| {
        load(&scene(&format!(
            r#"<sensor type="perspective"><film type="hdrfilm">{f}</film></sensor><shape type="sphere"/>"#
        )))
        .map(|l| l.scene.filter)
    };
    assert_eq!(filter("").unwrap(), FilterDesc::Gaussian { stddev: 0.5 }, "Mitsuba's default");
    assert_eq!(filter(r#"<rfilter type="mitchell"/>"#).unwrap(), FilterDesc::Mitchell { b: 1.0 / 3.0, c: 1.0 / 3.0 });
    assert_eq!(
        filter(r#"<rfilter type="mitchell"><float name="B" value="0.2"/><float name="C" value="0.4"/></rfilter>"#)
            .unwrap(),
        FilterDesc::Mitchell { b: 0.2, c: 0.4 }
    );
    assert_eq!(filter(r#"<rfilter type="catmullrom"/>"#).unwrap(), FilterDesc::CatmullRom);
    assert_eq!(filter(r#"<rfilter type="lanczos"/>"#).unwrap(), FilterDesc::Lanczos { lobes: 3 });
    assert_eq!(
        filter(r#"<rfilter type="lanczos"><integer name="lobes" value="2"/></rfilter>"#).unwrap(),
        FilterDesc::Lanczos { lobes: 2 }
    );
    for (f, want) in [
        (r#"<rfilter type="lanczos"><integer name="lobes" value="0"/></rfilter>"#, "lanczos lobes 0 must be"),
        (r#"<rfilter type="mitchell"><float name="A" value="0.2"/></rfilter>"#, "unused property 'A'"),
        (r#"<rfilter type="catmullrom"><float name="B" value="0.2"/></rfilter>"#, "unused property 'B'"),
        (r#"<rfilter type="sinc"/>"#, "unsupported reconstruction filter"),
    ] {
        let e = filter(f).unwrap_err();
        assert!(e.contains(want) && e.contains("test.xml:2:"), "{f}: {e}");
    }
}

#[test]
fn a_lookat_without_up_takes_mitsubas_default() {
    // Mitsuba's parser takes the first tangent of its coordinate system around the view direction; the
    // columns of its to_world here (`mi.load_file(...).sensors()[0].world_transform()`, Mitsuba 3.9.1):
    // left (−0.139212, 0.65197, −0.745356), up (0.944315, −0.139212, −0.298142).
    for up in ["", r#" up="0, 0, 0""#] {
        let l = load(&scene(&format!(
            r#"<sensor type="perspective"><transform name="to_world"><lookat origin="1, 3, 2" target="0, 0.5, 0"{up}/></transform></sensor>
    <shape type="sphere"/>"#
        )))
        .unwrap();
        let c = &l.scene.camera;
        assert!((c.up - Vec3::new(0.944315, -0.139212, -0.298142)).length() < 1e-5, "{up:?}: {}", c.up);
        let dir = (c.look_at - c.position).normalize();
        assert!((dir - Vec3::new(-0.298142, -0.745356, -0.596285)).length() < 1e-5, "{dir}");
    }
}

#[test]
fn thin_lens_sensor() {
    let sensor = |params: &str, transform: &str| {
        scene(&format!(
            r#"<sensor type="thinlens">{params}
        <transform name="to_world">{transform}<lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
    </sensor>
    <shape type="sphere"/>"#
        ))
    };
    let c = load(&sensor(r#"<float name="aperture_radius" value="0.1"/><float name="focus_distance" value="3"/>"#, ""))
        .unwrap()
        .scene
        .camera;
    assert_eq!((c.aperture_radius, c.focus_distance), (0.1, 3.0));
    // Mitsuba's default focus: the far plane; a perspective sensor is a pinhole whatever its focus_distance.
    let c = load(&sensor(r#"<float name="aperture_radius" value="0.1"/>"#, "")).unwrap().scene.camera;
    assert_eq!((c.aperture_radius, c.focus_distance), (0.1, 1e4));
    let pinhole = load(&scene(
        r#"<sensor type="perspective"><float name="focus_distance" value="3"/></sensor><shape type="sphere"/>"#,
    ))
    .unwrap()
    .scene
    .camera;
    assert_eq!(pinhole.aperture_radius, 0.0);
    for (params, transform, want) in [
        ("", "", "needs aperture_radius"),
        (r#"<float name="aperture_radius" value="-1"/>"#, "", "aperture_radius -1 must be"),
        (
            r#"<float name="aperture_radius" value="0.1"/><float name="focus_distance" value="0"/>"#,
            "",
            "focus_distance 0",
        ),
        (r#"<float name="aperture_radius" value="0.1"/>"#, r#"<scale value="2"/>"#, "must not scale"),
    ] {
        let e = load(&sensor(params, transform)).unwrap_err();
        assert!(e.contains("test.xml:2:1") && e.contains(want), "{e}");
    }
}

#[test]
fn orthographic_sensor() {
    let sensor = |params: &str| {
        scene(&format!(
            r#"<sensor type="orthographic">{params}
        <transform name="to_world"><scale x="1.5" y="2"/><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
    </sensor>
    <shape type="sphere"/>"#
        ))
    };
    let c = load(&sensor(r#"<float name="near_clip" value="1"/>"#)).unwrap().scene.camera;
    let Projection::Orthographic { x, y, z } = c.projection else { panic!("{:?}", c.projection) };
    // Mitsuba's look_at: camera x is the image's left (here the world's −x), y up, z the view direction; the
    // scale is applied first, in camera space.
    assert!((x - Vec3::new(-1.5, 0.0, 0.0)).length() < 1e-6, "{x}");
    assert!((y - Vec3::new(0.0, 2.0, 0.0)).length() < 1e-6, "{y}");
    assert!((z - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6, "{z}");
    assert_eq!((c.position, c.near_clip, c.aperture_radius), (Vec3::new(0.0, 0.0, 5.0), 1.0, 0.0));
    // A field of view means nothing to it: an unused property, as for any plugin.
    let e = load(&sensor(r#"<float name="fov" value="30"/>"#)).unwrap_err();
    assert!(e.contains("unused property 'fov'"), "{e}");
}

#[test]
fn normal_map_and_raw_constant() {
    let shape = |bsdf: &str| scene(&format!("<shape type=\"sphere\">\n{bsdf}</shape>"));
    let l = load(&shape(
        r#"<bsdf type="normalmap"><texture type="rawconstant" name="normalmap"><vector name="value" value="0.5, 0.5, 1"/></texture>
        <boolean name="flip_invalid_normals" value="false"/><bsdf type="diffuse"/></bsdf>"#,
    ))
    .unwrap();
    let BsdfDesc::NormalMap { normalmap, flip_invalid_normals, use_shadowing_function, bsdf } =
        &l.scene.materials[0].bsdf
    else {
        panic!("{:?}", l.scene.materials[0].bsdf)
    };
    assert_eq!((*flip_invalid_normals, *use_shadowing_function), (false, true));
    assert!(matches!(**bsdf, BsdfDesc::Diffuse { .. }));
    assert_eq!(l.scene.textures[*normalmap as usize].eval_rgb(glam::Vec2::ZERO.into()), Vec3::new(0.5, 0.5, 1.0));
    for (bsdf, want) in [
        (r#"<bsdf type="normalmap"><bsdf type="diffuse"/></bsdf>"#, "needs a texture named normalmap"),
        (
            r#"<bsdf type="normalmap"><texture type="rawconstant" name="normalmap"><float name="value" value="1"/></texture></bsdf>"#,
            "takes one nested bsdf",
        ),
        (
            r#"<bsdf type="normalmap"><texture type="rawconstant" name="normalmap"/><bsdf type="diffuse"/></bsdf>"#,
            "rawconstant needs a value",
        ),
    ] {
        let e = load(&shape(bsdf)).unwrap_err();
        assert!(e.contains("test.xml:3:") && e.contains(want), "{e}");
    }
}

#[test]
fn bump_map() {
    let shape = |bsdf: &str| scene(&format!("<shape type=\"sphere\">\n{bsdf}</shape>"));
    let l = load(&shape(
        r#"<bsdf type="bumpmap"><float name="scale" value="0.25"/><texture type="rawconstant" name="anything"><float name="value" value="0.5"/></texture>
        <boolean name="use_shadowing_function" value="false"/><bsdf type="diffuse"/></bsdf>"#,
    ))
    .unwrap();
    let BsdfDesc::BumpMap { texture, scale, flip_invalid_normals, use_shadowing_function, bsdf } =
        &l.scene.materials[0].bsdf
    else {
        panic!("{:?}", l.scene.materials[0].bsdf)
    };
    assert_eq!((*scale, *flip_invalid_normals, *use_shadowing_function), (0.25, true, false));
    assert!(matches!(**bsdf, BsdfDesc::Diffuse { .. }));
    assert_eq!(l.scene.textures[*texture as usize].eval_mono(glam::Vec2::ZERO.into()), 0.5);
    let height = r#"<texture type="rawconstant"><float name="value" value="1"/></texture>"#;
    for (bsdf, want) in [
        (r#"<bsdf type="bumpmap"><bsdf type="diffuse"/></bsdf>"#.to_string(), "takes one nested texture"),
        (format!(r#"<bsdf type="bumpmap">{height}{height}<bsdf type="diffuse"/></bsdf>"#), "takes one nested texture"),
        (format!(r#"<bsdf type="bumpmap">{height}</bsdf>"#), "takes one nested bsdf"),
        (
            format!(r#"<bsdf type="bumpmap"><float name="scale" value="inf"/>{height}<bsdf type="diffuse"/></bsdf>"#),
            "'inf' is not a finite number",
        ),
    ] {
        let e = load(&shape(&bsdf)).unwrap_err();
        assert!(e.contains("test.xml:3:") && e.contains(want), "{e}");
    }
}

#[test]
fn principled_parameters() {
    let shape = |bsdf: &str| scene(&format!("<shape type=\"sphere\">\n{bsdf}</shape>"));
    let principled = |l: &LoadedScene| match &l.scene.materials[0].bsdf {
        BsdfDesc::Principled(d) => (**d).clone(),
        other => panic!("{other:?}"),
    };
    // Mitsuba's defaults: specular 0.5 gives eta 2 / (1 − √0.04) − 1 = 1.5.
    let d = principled(&load(&shape(r#"<bsdf type="principled"/>"#)).unwrap());
    assert!((d.eta - 1.5).abs() < 1e-6 && !d.has_spec_trans, "{d:?}");
    assert_eq!((d.roughness, d.metallic, d.diffuse_rate), (FloatParam::Constant(0.5), FloatParam::Constant(0.0), 1.0));
    // Transmission given: an eta of 1 becomes 1.001; a spec_trans of the number 0 does not count as given.
    let d = principled(
        &load(&shape(
            r#"<bsdf type="principled"><float name="eta" value="1"/><float name="spec_trans" value="0.5"/></bsdf>"#,
        ))
        .unwrap(),
    );
    assert_eq!((d.eta, d.has_spec_trans), (1.001, true));
    let d =
        principled(&load(&shape(r#"<bsdf type="principled"><float name="spec_trans" value="0"/></bsdf>"#)).unwrap());
    assert!(!d.has_spec_trans);
    let d = principled(
        &load(&shape(
            r#"<bsdf type="principled"><texture type="checkerboard" name="metallic"/><rgb name="base_color" value="0.2, 0.3, 0.4"/></bsdf>"#,
        ))
        .unwrap(),
    );
    assert!(matches!(d.metallic, FloatParam::Texture(_)), "{d:?}");
    for (bsdf, want) in [
        (
            r#"<bsdf type="principled"><float name="eta" value="1.4"/><float name="specular" value="0.3"/></bsdf>"#,
            "eta or specular, not both",
        ),
        (r#"<bsdf type="principled"><float name="eta" value="-1"/></bsdf>"#, "must be positive"),
        (r#"<bsdf type="principled"><float name="specular" value="20"/></bsdf>"#, "must be in [0, 12.5)"),
        (
            r#"<bsdf type="principled"><float name="clearcoat_sampling_rate" value="-1"/></bsdf>"#,
            "must not be negative",
        ),
        (r#"<bsdf type="principled"><float name="shininess" value="3"/></bsdf>"#, "unused property 'shininess'"),
    ] {
        let e = load(&shape(bsdf)).unwrap_err();
        assert!(e.contains("test.xml:3:") && e.contains(want), "{e}");
    }
}

#[test]
fn fov_axes() {
    let v = |deg, axis, w, h| FieldOfView { degrees: deg, axis }.vertical(w, h);
    assert!((v(40.0, FovAxis::Y, 640, 480) - 40.0).abs() < 1e-4);
    assert!((v(40.0, FovAxis::Smaller, 640, 480) - 40.0).abs() < 1e-4);
    assert!((v(40.0, FovAxis::Larger, 480, 640) - 40.0).abs() < 1e-4);
    let x = v(40.0, FovAxis::X, 640, 480);
    assert!(((x.to_radians() / 2.0).tan() * 640.0 / 480.0 - (20f32).to_radians().tan()).abs() < 1e-5);
    let d = v(40.0, FovAxis::Diagonal, 300, 400);
    assert!(((d.to_radians() / 2.0).tan() * 500.0 / 400.0 - (20f32).to_radians().tan()).abs() < 1e-5);
}

#[test]
fn defaults_includes_paths_and_forward_refs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("frag")).unwrap();
    std::fs::create_dir(d.join("meshes")).unwrap();
    std::fs::write(d.join("meshes/tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 9 9 9\nf 1 2 3\n").unwrap();
    std::fs::write(
        d.join("frag/shapes.xml"),
        scene(r#"<shape type="$kind"><string name="filename" value="tri.obj"/><ref id="late"/></shape>"#),
    )
    .unwrap();
    let main = scene(
        r#"<default name="kind" value="obj"/><default name="r" value="0.5"/>
    <path value="meshes"/>
    <include filename="frag/shapes.xml"/>
    <shape type="obj"><string name="filename" value="meshes/tri.obj"/><boolean name="raylab_spheres" value="true"/>
        <float name="raylab_radius" value="$r"/></shape>
    <bsdf type="diffuse" id="late"><rgb name="reflectance" value="0.1"/></bsdf>"#,
    );
    let l = load_in(d, &main, &opts()).unwrap();
    assert_eq!(l.scene.meshes.len(), 1);
    assert_eq!(PhongView::of(&l.scene).mesh_materials[l.scene.meshes[0].material as usize].color, Vec3::splat(0.1));
    assert_eq!(l.scene.spheres.len(), 4, "every vertex, referenced or not");
    assert_eq!(l.scene.spheres[0].sphere.radius, 0.5);
    let l = load_in(d, &main, &with_defines(&["r=0.25"])).unwrap();
    assert_eq!(l.scene.spheres[0].sphere.radius, 0.25, "-D wins over <default>");
    // An include cycle.
    std::fs::write(d.join("frag/a.xml"), scene(r#"<include filename="frag/b.xml"/>"#)).unwrap();
    std::fs::write(d.join("frag/b.xml"), scene(r#"<include filename="frag/a.xml"/>"#)).unwrap();
    let e = load_in(d, &scene(r#"<include filename="frag/a.xml"/>"#), &opts()).unwrap_err();
    assert!(e.contains("includes itself") && e.contains("b.xml:2:"), "{e}");
}

/// Each bad input gives one error starting with file:line:column.
#[test]
fn errors_name_file_line_and_column() {
    let cases: &[(&str, &str, &str)] = &[
        ("<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n</scene>", "test.xml:3:", "malformed XML"),
        ("<scene>\n</scene>", "test.xml:1:1", "version"),
        ("<scene version=\"9.0.0\"/>", "test.xml:1:8", "unsupported scene version"),
        ("<foo version=\"3.0.0\"/>", "test.xml:1:1", "root element"),
        (
            &scene("<shape type=\"sphere\">\n  <float name=\"radius\" value=\"abc\"/></shape>"),
            "test.xml:3:3",
            "not a finite number",
        ),
        (
            &scene("<shape type=\"sphere\">\n  <rgb name=\"radius\" value=\"1\"/></shape>"),
            "test.xml:3:3",
            "must be a <float>",
        ),
        (
            &scene("<shape type=\"sphere\">\n  <float name=\"bogus\" value=\"1\"/></shape>"),
            "test.xml:3:3",
            "unused property 'bogus'",
        ),
        (&scene("<shape type=\"sphere\">\n  <ref id=\"nothing\"/></shape>"), "test.xml:3:8", "unknown id 'nothing'"),
        (&scene("<shape type=\"torus\"/>"), "test.xml:2:1", "unsupported shape type 'torus'"),
        (
            &scene("<emitter type=\"projector\">\n <float name=\"scale\" value=\"-1\"/></emitter>"),
            "test.xml:2:1",
            "projector scale -1 must be finite and not negative",
        ),
        (
            &scene("<emitter type=\"projector\">\n <float name=\"fov\" value=\"180\"/></emitter>"),
            "test.xml:2:1",
            "fov 180 must be between 0 and 180 degrees",
        ),
        (
            &scene(
                "<shape type=\"sphere\"><bsdf type=\"diffuse\">\n <texture type=\"mesh_attribute\" name=\"reflectance\">\n  <string name=\"name\" value=\"vertex_color\"/></texture></bsdf></shape>",
            ),
            "test.xml:3:2",
            "no mesh of the scene has the attribute 'vertex_color' (the meshes' attributes: none)",
        ),
        (
            &scene(
                "<shape type=\"sphere\"><bsdf type=\"diffuse\">\n <texture type=\"mesh_attribute\" name=\"reflectance\">\n  <string name=\"name\" value=\"color\"/></texture></bsdf></shape>",
            ),
            "test.xml:4:3",
            "bad mesh attribute name 'color': it starts with vertex_ or face_",
        ),
        (
            &scene(
                "<shape type=\"sphere\"><bsdf type=\"diffuse\">\n <texture type=\"bitmap\" name=\"reflectance\"/></bsdf></shape>",
            ),
            "test.xml:3:2",
            "a bitmap texture needs a filename",
        ),
        (
            &scene("<shape type=\"sphere\"><float name=\"radius\" value=\"$nope\"/></shape>"),
            "test.xml:2:43",
            "undefined parameter $nope",
        ),
        (
            &scene("<bsdf type=\"diffuse\" id=\"a\"/>\n<bsdf type=\"diffuse\" id=\"a\"/>"),
            "test.xml:3:1",
            "duplicate id",
        ),
        (
            &scene("<shape type=\"obj\"><string name=\"filename\" value=\"missing.obj\"/></shape>"),
            "test.xml:2:",
            "not found",
        ),
        (&scene("<shape type=\"sphere\" colour=\"red\"/>"), "test.xml:2:22", "unexpected attribute"),
        (&scene("<shape type=\"sphere\"><translate x=\"1\"/></shape>"), "test.xml:2:22", "inside a <transform>"),
        (
            &scene("<shape type=\"sphere\"><transform name=\"to_world\"><rotate angle=\"3\"/></transform></shape>"),
            "test.xml:2:",
            "non-zero axis",
        ),
        (
            &scene("<shape type=\"sphere\"><transform name=\"to_world\"><scale value=\"0\"/></transform></shape>"),
            "test.xml:2:1",
            "not invertible",
        ),
        (
            &scene("<sensor type=\"perspective\"><float name=\"fov\" value=\"200\"/></sensor>"),
            "test.xml:2:1",
            "between 0 and 180",
        ),
        (
            &scene(
                "<shape type=\"sphere\">\n<bsdf type=\"diffuse\"><spectrum name=\"reflectance\" value=\"500:0.1, 400:0.2\"/></bsdf></shape>",
            ),
            "test.xml:3:",
            "wavelengths must increase",
        ),
        (&scene("<integrator type=\"aov\"/>"), "test.xml:2:1", "needs an 'aovs' string"),
        (&scene("<integrator type=\"photonmapper\"/>"), "test.xml:2:1", "unsupported integrator"),
        (
            &scene("<boolean name=\"raylab_spheres\" value=\"maybe\"/>"),
            "test.xml:2:1",
            "unsupported or unused property",
        ),
        (
            &scene("<shape type=\"sphere\"><boolean name=\"flip_normals\" value=\"maybe\"/></shape>"),
            "test.xml:2:22",
            "not a boolean",
        ),
    ];
    for (text, at, what) in cases {
        let e = load(text).unwrap_err();
        let e = e.strip_prefix("/nonexistent-dir/").unwrap_or(&e);
        assert!(e.starts_with(at) && e.contains(what), "for {text:?}\n  got: {e}\n  want: {at} ... {what}");
    }
    let e = load_in(Path::new("/nonexistent-dir"), &scene(""), &with_defines(&["spp=3"])).unwrap_err();
    assert!(e.contains("no parameter 'spp'"), "{e}");
    let e = load_scene(Path::new("/nonexistent-dir/x.xml"), &opts()).unwrap_err().to_string();
    assert!(e.starts_with("/nonexistent-dir/x.xml: cannot open"), "{e}");
}

#[test]
fn lenient_warns_and_renders_what_it_can() {
    let text = scene(
        r#"<shape type="torus"/>
    <shape type="sphere"><float name="bogus" value="1"/>
      <bsdf type="measured"/></shape>
    <emitter type="sunsky"/>
    <shape type="obj"><string name="filename" value="missing.obj"/></shape>"#,
    );
    let strict = load(&text).unwrap_err();
    assert!(strict.contains("torus"), "{strict}");
    let o = LoadOptions { lenient: true, ..Default::default() };
    let l = load_in(Path::new("/nonexistent-dir"), &text, &o).unwrap();
    assert_eq!(l.scene.spheres.len(), 1);
    assert_eq!(l.warnings.len(), 5, "{:#?}", l.warnings);
    assert!(l.warnings.iter().all(|w| w.location.is_some()));
}

#[test]
fn merge_builds_its_shapes_as_they_stand() {
    let l = load(&scene(
        r#"<shape type="merge">
        <shape type="sphere"><float name="radius" value="2"/></shape>
        <shape type="cube"><bsdf type="conductor"/></shape>
        <shape type="rectangle"><emitter type="area"/></shape>
    </shape>"#,
    ))
    .unwrap();
    let s = &l.scene;
    assert_eq!((s.spheres.len(), s.meshes.len()), (1, 2));
    assert_eq!(s.spheres[0].sphere.radius, 2.0);
    assert_eq!(s.materials[s.meshes[0].material as usize].bsdf.plugin_name(), "conductor");
    assert_eq!(s.materials[s.meshes[1].material as usize].emission, Some(Vec3::ONE));
    let e = load(&scene(
        r#"<shape type="merge"><transform name="to_world"><scale value="2"/></transform><shape type="sphere"/></shape>"#,
    ))
    .unwrap_err();
    assert!(e.contains("to_world"), "{e}");
}

#[test]
fn textured_emitters() {
    // An area light on a mesh or a sphere takes a texture for its radiance (evaluated at the surface's uv);
    // raylab refuses one on the other emitters, and when lenient emits the texture's mean (the checkerboard's
    // default 0.4 and 0.2: 0.3).
    let textured = |shape: &str| {
        format!(
            r#"<shape type="{shape}"><emitter type="area"><texture type="checkerboard" name="radiance"/></emitter></shape>"#
        )
    };
    let l = load(&scene(&textured("rectangle"))).unwrap();
    let light = &l.scene.materials[l.scene.meshes[0].material as usize];
    assert_eq!((light.emission, light.emission_texture), (Some(Vec3::ONE), Some(0)));
    let l = load(&scene(&textured("sphere"))).unwrap();
    let light = &l.scene.materials[l.scene.spheres[0].material as usize];
    assert_eq!((light.emission, light.emission_texture), (Some(Vec3::ONE), Some(0)));
    let text = scene(r#"<emitter type="constant"><texture type="checkerboard" name="radiance"/></emitter>"#);
    let e = load(&text).unwrap_err();
    assert!(e.contains("test.xml:2:") && e.contains("textured radiance is not supported"), "{e}");
    let o = LoadOptions { lenient: true, ..Default::default() };
    let l = load_in(Path::new("/nonexistent-dir"), &text, &o).unwrap();
    assert_eq!(l.warnings.len(), 1, "{:#?}", l.warnings);
    let Some(EmitterDesc::Constant { radiance }) = l.scene.emitters.first() else { panic!("{:?}", l.scene.emitters) };
    assert_eq!(*radiance, Vec3::splat(0.3));
    // The Phong view's scene colours are constants too.
    let e =
        load(&scene(r#"<texture type="checkerboard" name="raylab_background"/><shape type="sphere"/>"#)).unwrap_err();
    assert!(e.contains("textured raylab_background is not supported"), "{e}");
}

#[test]
fn a_mesh_named_many_times_is_bounded_by_the_memory_limit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A 1,000-triangle strip, named by 50 shapes: each copy is transformed, so the shapes take 50 copies.
    let mut obj = String::new();
    for i in 0..1002 {
        obj.push_str(&format!("v {} {} 0\n", i / 2, i % 2));
    }
    for i in 1..1001 {
        obj.push_str(&format!("f {} {} {}\n", i, i + 1, i + 2));
    }
    std::fs::write(d.join("strip.obj"), &obj).unwrap();
    let shapes: String = (0..50)
        .map(|i| format!("<shape type=\"obj\"><string name=\"filename\" value=\"strip.obj\"/><transform name=\"to_world\"><translate z=\"{i}\"/></transform></shape>\n"))
        .collect();
    let text = scene(&shapes);
    let small = LoadOptions { memory_limit: Some(100_000), ..Default::default() };
    let e = load_in(d, &text, &small).unwrap_err();
    assert!(e.contains("over 4x the mesh files") && e.contains("--memory-limit"), "{e}");
    let l = load_in(d, &text, &opts()).unwrap();
    assert_eq!(l.scene.meshes.len(), 50);
}

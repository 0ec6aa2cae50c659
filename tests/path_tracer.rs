//! The physically based integrators' semantics (Mitsuba's): `max_depth`, `hide_emitters`, the film's filters
//! and variance, the AOVs, and images that do not depend on the thread count.

use raylab::accel::AccelParams;
use raylab::geometry::{Mesh, Sphere, Vec3};
use raylab::render::{self, RenderOptions, RenderOutput};
use raylab::scene::{
    CameraDesc, EmitterDesc, FilterDesc, IntegratorDesc, Material, MeshObject, RenderScene, SamplerKind, Scene,
    SphereObject, Texture,
};
use raylab::texture::Checkerboard;

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

/// A diffuse floor at y = 0 seen from above, a small emitting sphere above it, and optionally a sky.
fn scene(sky: Option<f32>) -> Scene {
    let mut s = Scene::new("test");
    let floor = s.add_material(Material::diffuse(Vec3::splat(0.5)));
    let mut mesh = Mesh::default();
    let e = 10.0;
    mesh.push_quad(v(-e, 0.0, e), v(e, 0.0, e), v(e, 0.0, -e), v(-e, 0.0, -e));
    s.meshes.push(MeshObject { mesh, material: floor });
    let lamp = s.add_material(Material::emissive(Vec3::splat(20.0)));
    s.spheres.push(SphereObject::new(Sphere::new(v(0.0, 1.0, 0.0), 0.3), lamp));
    if let Some(l) = sky {
        s.emitters.push(EmitterDesc::Constant { radiance: Vec3::splat(l) });
    }
    s.camera = CameraDesc::looking_at(v(0.0, 3.0, 0.01), Vec3::ZERO, Vec3::Y, 60.0);
    (s.settings.width, s.settings.height, s.settings.samples_per_pixel) = (16, 16, 16);
    s.filter = FilterDesc::Box;
    s
}

fn render_with(mut s: Scene, integrator: IntegratorDesc, threads: usize, variance: bool) -> RenderOutput {
    s.integrator = integrator;
    s.settings.threads = threads;
    let settings = s.settings.clone();
    let rs = RenderScene::build(s, "bvh", &AccelParams::default()).unwrap();
    let i = render::integrator::create(&rs.integrator, &settings);
    render::render(&rs, &settings, i.as_ref(), RenderOptions { variance, ..Default::default() }).unwrap()
}

fn path(max_depth: i32, hide_emitters: bool) -> IntegratorDesc {
    IntegratorDesc::Path { max_depth, rr_depth: 5, hide_emitters }
}

#[test]
fn max_depth_one_shows_only_emitters_and_zero_nothing() {
    let out = render_with(scene(None), path(1, false), 0, false);
    let centre = out.image.get(8, 8);
    let corner = out.image.get(0, 0);
    assert!(centre.x > 1.0, "the lamp is seen directly: {centre}");
    assert_eq!(corner, Vec3::ZERO, "the floor gets no light at depth 1");
    let lit = render_with(scene(None), path(2, false), 0, false);
    assert!(lit.image.get(0, 0).x > 0.0, "direct light at depth 2");
    let none = render_with(scene(None), path(0, false), 0, false);
    assert!(none.image.pixels.iter().all(|p| *p == Vec3::ZERO));
}

#[test]
fn hidden_emitters_still_light_the_scene() {
    let shown = render_with(scene(Some(0.25)), path(-1, false), 0, false);
    let hidden = render_with(scene(Some(0.25)), path(-1, true), 0, false);
    // The camera sees through the lamp to the floor below it, which the lamp lights.
    let (a, b) = (shown.image.get(8, 8), hidden.image.get(8, 8));
    assert!(a.x > 5.0 && b.x < a.x * 0.5 && b.x > 0.0, "lamp {a}, floor under it {b}");
    // The floor away from the lamp looks the same (up to noise): light still arrives from both emitters.
    let (c, d) = (shown.image.get(1, 14), hidden.image.get(1, 14));
    assert!((c - d).abs().max_element() < 0.3 * c.max_element(), "{c} vs {d}");
}

#[test]
fn images_do_not_depend_on_the_thread_count() {
    for (integrator, sampler) in [
        (path(-1, false), SamplerKind::Independent),
        (IntegratorDesc::DEFAULT_DIRECT, SamplerKind::Stratified),
        (path(4, false), SamplerKind::Multijitter),
    ] {
        let mut s = scene(Some(0.1));
        s.sampler = sampler;
        s.filter = FilterDesc::Gaussian { stddev: 0.5 };
        let one = render_with(s.clone(), integrator, 1, true);
        let two = render_with(s, integrator, 2, true);
        assert_eq!(one.image, two.image, "{integrator:?}");
        assert_eq!(one.variance, two.variance, "{integrator:?}");
    }
}

#[test]
fn filters_keep_a_uniform_image_uniform() {
    // Only a sky: every sample has the same value, so every filter gives it back exactly, at the borders too,
    // and the per-sample variance is zero.
    for filter in [
        FilterDesc::Box,
        FilterDesc::Tent { radius: 1.5 },
        FilterDesc::Gaussian { stddev: 0.5 },
        FilterDesc::Mitchell { b: 1.0 / 3.0, c: 1.0 / 3.0 },
        FilterDesc::CatmullRom,
        FilterDesc::Lanczos { lobes: 3 },
    ] {
        let mut s = Scene::new("sky");
        s.emitters.push(EmitterDesc::Constant { radiance: v(0.2, 0.4, 0.8) });
        (s.settings.width, s.settings.height, s.settings.samples_per_pixel) = (9, 7, 4);
        s.filter = filter;
        let out = render_with(s, path(-1, false), 0, true);
        for p in &out.image.pixels {
            assert!((*p - v(0.2, 0.4, 0.8)).abs().max_element() < 1e-6, "{filter:?}: {p}");
        }
        for p in out.variance.as_ref().unwrap().pixels.iter() {
            assert!(p.abs().max_element() < 1e-5, "{filter:?}: variance {p}");
        }
    }
}

#[test]
fn variance_is_the_samples_second_moment_minus_the_squared_mean() {
    // Two independent renders (seeds 0 and 1) of spp samples differ per pixel by 2 var / spp in squared error on
    // average: the variance image must predict that (checked on luminance, over the pixels that vary).
    let mut s = scene(None);
    (s.settings.width, s.settings.height) = (4, 4);
    s.settings.samples_per_pixel = 4096;
    let a = render_with(s.clone(), path(-1, false), 0, true);
    s.settings.seed = 1;
    let b = render_with(s, path(-1, false), 0, true);
    let var = a.variance.unwrap();
    let mut ratio_sum = 0.0f64;
    let mut n = 0;
    for i in 0..16 {
        let d = a.image.pixels[i] - b.image.pixels[i];
        let xyz_var = raylab::render::film_tile::srgb_to_xyz(var.pixels[i]).y;
        let lum = |c: Vec3| raylab::render::film_tile::srgb_to_xyz(c).y;
        if xyz_var > 0.0 {
            // E[(a − b)²] = 2 var / spp for two independent renders.
            ratio_sum += f64::from(lum(d).powi(2) / (2.0 * xyz_var / 4096.0));
            n += 1;
        }
    }
    assert!(n >= 8, "{n} pixels with variance");
    let mean_ratio = ratio_sum / f64::from(n);
    assert!((0.2..5.0).contains(&mean_ratio), "squared error over predicted: {mean_ratio}");
}

#[test]
fn depth_and_normal_aovs() {
    let d = render_with(scene(None), IntegratorDesc::Depth, 0, false);
    // The camera is 3 above the floor; the corner rays travel further.
    let corner = d.image.get(0, 0).x;
    assert!(corner > 3.0 && corner < 6.0, "{corner}");
    let n = render_with(scene(None), IntegratorDesc::Normals, 0, false);
    let p = n.image.get(0, 0);
    assert!((p - v(0.5, 1.0, 0.5)).abs().max_element() < 1e-5, "the floor faces +y: {p}");
}

/// A floor under a rectangular area light whose radiance is a checkerboard over its texture coordinates:
/// emitter sampling and BSDF sampling must see the same texture at the same points, so the `direct`
/// integrator with only one or only the other gives the same image (within the noise), and the light seen
/// directly shows the texture.
#[test]
fn a_textured_area_light_is_seen_alike_by_both_strategies() {
    let mut s = Scene::new("textured light");
    let floor = s.add_material(Material::diffuse(Vec3::splat(0.5)));
    let mut mesh = Mesh::default();
    mesh.push_quad(v(-4.0, 0.0, 4.0), v(4.0, 0.0, 4.0), v(4.0, 0.0, -4.0), v(-4.0, 0.0, -4.0));
    s.meshes.push(MeshObject { mesh, material: floor });
    s.textures.push(Texture::Checkerboard(Box::new(Checkerboard {
        color0: Texture::Rgb(v(8.0, 2.0, 0.5)),
        color1: Texture::Rgb(v(0.5, 1.0, 6.0)),
        ..Default::default()
    })));
    let lamp = s.add_material(Material { emission_texture: Some(0), ..Material::emissive(Vec3::ONE) });
    // Facing down (the quad's winding gives the normal −y), uv (0, 0) to (1, 1) across it.
    let mut light = Mesh::default();
    light.push_quad(v(-0.5, 1.0, -0.5), v(0.5, 1.0, -0.5), v(0.5, 1.0, 0.5), v(-0.5, 1.0, 0.5));
    light.uvs = Some(vec![
        glam::Vec2::new(0.0, 0.0),
        glam::Vec2::new(1.0, 0.0),
        glam::Vec2::new(1.0, 1.0),
        glam::Vec2::new(0.0, 1.0),
    ]);
    s.meshes.push(MeshObject { mesh: light, material: lamp });
    s.camera = CameraDesc::looking_at(v(0.0, 0.4, 2.5), v(0.0, 0.2, 0.0), Vec3::Y, 60.0);
    (s.settings.width, s.settings.height, s.settings.samples_per_pixel) = (12, 12, 4096);
    s.filter = FilterDesc::Box;
    let direct =
        |emitter_samples, bsdf_samples| IntegratorDesc::Direct { emitter_samples, bsdf_samples, hide_emitters: false };
    let by_light = render_with(s.clone(), direct(1, 0), 0, false).image;
    let by_bsdf = render_with(s.clone(), direct(0, 1), 0, false).image;
    let mean =
        |img: &raylab::render::Image| img.pixels.iter().fold(Vec3::ZERO, |a, p| a + *p) / img.pixels.len() as f32;
    let (a, b) = (mean(&by_light), mean(&by_bsdf));
    assert!(a.min_element() > 0.01, "the floor is lit: {a}");
    assert!(((a - b) / a).abs().max_element() < 0.02, "emitter sampling {a}, BSDF sampling {b}");
    // Region by region too: a texture looked up at other coordinates by one strategy (flipped, say) would
    // move colour between the quadrants of the floor.
    let quadrant = |img: &raylab::render::Image, qx: u32, qy: u32| {
        let mut sum = Vec3::ZERO;
        for y in qy * 6..qy * 6 + 6 {
            for x in qx * 6..qx * 6 + 6 {
                sum += img.get(x, y);
            }
        }
        sum
    };
    for (qx, qy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        let (a, b) = (quadrant(&by_light, qx, qy), quadrant(&by_bsdf, qx, qy));
        assert!(((a - b) / a).abs().max_element() < 0.04, "quadrant ({qx}, {qy}): {a} against {b}");
    }
    // Seen from below, the light shows its texture exactly.
    s.camera = CameraDesc::looking_at(v(0.0, 0.0, 0.0), v(0.0, 1.0, 0.0), Vec3::Z, 20.0);
    s.settings.samples_per_pixel = 1;
    let seen = render_with(s, direct(1, 1), 0, false).image;
    let colours = [v(8.0, 2.0, 0.5), v(0.5, 1.0, 6.0)];
    for p in &seen.pixels {
        assert!(colours.iter().any(|c| (*p - *c).abs().max_element() < 1e-4), "{p}");
    }
    assert!(
        colours.iter().all(|c| seen.pixels.iter().any(|p| (*p - *c).abs().max_element() < 1e-4)),
        "both squares seen"
    );
}

/// A projector facing a white diffuse plane at distance `d` along its axis lights a rectangle of it uniformly
/// (Mitsuba's projector is the reciprocal of its perspective camera: a constant irradiance projected onto a
/// plane stays constant), to radiance `scale · E / d²` (irradiance `π · scale · E / d²` times `1 / π`), and
/// nothing outside it; the rectangle's half-width is `d · tan(fov_x / 2)`, with `fov_x` from `fov` or from
/// `focal_length` (50 mm: a diagonal of 2 atan(43.27 / 100), Mitsuba's 35 mm film).
#[test]
fn a_projector_lights_a_facing_plane_uniformly_within_its_field_of_view() {
    let d = 2.0f32;
    let (scale, e) = (3.0f32, Vec3::new(0.5, 1.0, 2.0));
    for (fov, half_tan) in [
        (r#"<float name="fov" value="40"/>"#, (20f32).to_radians().tan()),
        (r#"<string name="focal_length" value="50mm"/>"#, 43.266_615 / 100.0 / 2f32.sqrt()),
    ] {
        let xml = format!(
            r#"<scene version="3.0.0">
  <integrator type="direct"/>
  <sensor type="perspective"><float name="fov" value="90"/>
    <transform name="to_world"><lookat origin="0, 0, {d}" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="1"/></sampler>
    <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="64"/><rfilter type="box"/></film>
  </sensor>
  <shape type="rectangle"><transform name="to_world"><scale value="10"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="1"/></bsdf></shape>
  <emitter type="projector">{fov}<float name="scale" value="{scale}"/>
    <rgb name="irradiance" value="{}, {}, {}"/>
    <transform name="to_world"><lookat origin="0, 0, {d}" target="0, 0, 0" up="0, 1, 0"/></transform>
  </emitter>
</scene>"#,
            e.x, e.y, e.z
        );
        let loaded = raylab::scene::xml::load_scene_str(
            &xml,
            std::path::Path::new("projector.xml"),
            &raylab::scene::xml::LoadOptions::default(),
        )
        .unwrap();
        let s = loaded.scene;
        let integrator = s.integrator;
        let img = render_with(s, integrator, 0, false).image;
        let lit = e * (scale / (d * d));
        // Pixel x spans the plane from d · (1 − 2x / 64) to d · (1 − 2(x + 1) / 64) (a 90° field of view).
        let edge = |k: u32| (d * (1.0 - 2.0 * k as f32 / 64.0)).abs();
        let half = d * half_tan;
        let (mut inside, mut outside) = (0, 0);
        for y in 0..64 {
            for x in 0..64 {
                let near = edge(x).min(edge(x + 1)).max(edge(y).min(edge(y + 1)));
                let far = edge(x).max(edge(x + 1)).max(edge(y).max(edge(y + 1)));
                let p = img.get(x, y);
                if far < half {
                    assert!(((p - lit) / lit).abs().max_element() < 1e-4, "{fov}: pixel ({x}, {y}) {p}, want {lit}");
                    inside += 1;
                } else if near > half {
                    assert_eq!(p, Vec3::ZERO, "{fov}: pixel ({x}, {y}) outside the projection");
                    outside += 1;
                }
            }
        }
        assert!(inside > 100 && outside > 100, "{fov}: {inside} pixels inside, {outside} outside");
    }
}

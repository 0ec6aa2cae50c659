//! The report's shading model against analytic values: Lambert's cosine law, the inverse-square law, Snell's
//! law and total internal reflection, and a rendered diffuse sphere.

use raylab::accel::AccelParams;
use raylab::geometry::{Mesh, Ray, Sphere, Vec3};
use raylab::render::{
    self, Integrator, PhongIntegrator, RayCounters, RenderOptions, Sampler, fresnel_dielectric, refract,
};
use raylab::scene::{CameraDesc, EmitterDesc, Material, MeshObject, RenderScene, SamplerKind, Scene, SphereObject};
use std::f32::consts::PI;

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

/// The sample stream of pixel 0, sample 0.
fn sampler() -> Sampler {
    let mut s = Sampler::new(SamplerKind::Independent, 1, 0);
    s.start(0, 0);
    s
}

const ALBEDO: f32 = 0.6;
const INTENSITY: f32 = 100.0;

/// A large diffuse floor at y = 0 and one point light.
fn floor_scene(light: Vec3) -> RenderScene {
    let mut scene = Scene::new("floor");
    let m = scene.add_material(Material::diffuse(Vec3::splat(ALBEDO)));
    let mut mesh = Mesh::default();
    let s = 1000.0;
    mesh.push_quad(v(-s, 0.0, s), v(s, 0.0, s), v(s, 0.0, -s), v(-s, 0.0, -s));
    scene.meshes.push(MeshObject { mesh, material: m });
    scene.emitters.push(EmitterDesc::report_point(light, Vec3::splat(INTENSITY)));
    RenderScene::build(scene, "bvh", &AccelParams::default()).unwrap()
}

/// Radiance seen looking straight down at the origin of the floor.
fn radiance_at_origin(scene: &RenderScene) -> f32 {
    let integrator = PhongIntegrator { max_depth: 1, light_samples: 1 };
    let ray = Ray::new(v(0.0, 1.0, 0.0), Vec3::NEG_Y);
    let l = integrator.radiance(scene, &ray, f32::INFINITY, &mut sampler(), &mut RayCounters::default());
    l.x
}

/// Light at distance `d` from the origin, at angle `theta` from the floor's normal.
fn light_at(theta: f32, d: f32) -> Vec3 {
    v(theta.sin() * d, theta.cos() * d, 0.0)
}

#[test]
fn lambert_full_at_normal_incidence() {
    let d = 2.0;
    let got = radiance_at_origin(&floor_scene(light_at(0.0, d)));
    let want = ALBEDO * INTENSITY / (4.0 * PI * d * d);
    assert!((got - want).abs() < 1e-4 * want, "{got} vs {want}");
}

#[test]
fn lambert_zero_at_grazing_incidence() {
    let got = radiance_at_origin(&floor_scene(light_at(PI / 2.0, 2.0)));
    assert!(got.abs() < 1e-6, "{got}");
}

#[test]
fn lambert_cosine_in_between() {
    let d = 3.0;
    for deg in [15.0f32, 30.0, 45.0, 60.0, 75.0] {
        let theta = deg.to_radians();
        let got = radiance_at_origin(&floor_scene(light_at(theta, d)));
        let want = ALBEDO * INTENSITY / (4.0 * PI * d * d) * theta.cos();
        assert!((got - want).abs() < 1e-3 * want, "{deg}°: {got} vs {want}");
    }
}

#[test]
fn doubling_the_distance_quarters_the_light() {
    let near = radiance_at_origin(&floor_scene(light_at(0.3, 2.0)));
    let far = radiance_at_origin(&floor_scene(light_at(0.3, 4.0)));
    assert!((far / near - 0.25).abs() < 1e-4, "{near} {far}");
}

#[test]
fn shadowed_point_gets_only_ambient() {
    let mut scene = Scene::new("shadow");
    let m = scene.add_material(Material::diffuse(Vec3::splat(ALBEDO)));
    let mut mesh = Mesh::default();
    mesh.push_quad(v(-10.0, 0.0, 10.0), v(10.0, 0.0, 10.0), v(10.0, 0.0, -10.0), v(-10.0, 0.0, -10.0));
    scene.meshes.push(MeshObject { mesh, material: m });
    scene.spheres.push(SphereObject::new(Sphere::new(v(0.0, 1.0, 0.0), 0.2), m));
    scene.emitters.push(EmitterDesc::report_point(v(0.0, 3.0, 0.0), Vec3::splat(INTENSITY)));
    scene.phong_ambient = Some(Vec3::splat(0.1));
    let rs = RenderScene::build(scene, "bvh", &AccelParams::default()).unwrap();
    let integrator = PhongIntegrator { max_depth: 1, light_samples: 1 };
    let ray = Ray::new(v(0.5, 0.5, 0.0), v(-0.5, -0.5, 0.0)); // oblique view of the point under the sphere
    let l = integrator.radiance(&rs, &ray, f32::INFINITY, &mut sampler(), &mut RayCounters::default());
    assert!((l.x - 0.1 * ALBEDO).abs() < 1e-6, "{l}");
}

#[test]
fn snell_law() {
    let n = Vec3::Y;
    for deg in [0.0f32, 10.0, 30.0, 45.0, 60.0, 80.0] {
        let ti = deg.to_radians();
        let d = v(ti.sin(), -ti.cos(), 0.0);
        let eta = 1.0 / 1.5;
        let t = refract(d, n, eta).unwrap();
        assert!((t.length() - 1.0).abs() < 1e-5);
        let sin_t = t.x; // the transmitted direction's tangential component
        assert!((sin_t - eta * ti.sin()).abs() < 1e-5, "{deg}°: sin θt {sin_t}");
        assert!(t.y < 0.0, "transmitted ray continues through the surface");
    }
}

#[test]
fn total_internal_reflection_past_the_critical_angle() {
    let n = Vec3::Y;
    let eta: f32 = 1.5; // from glass into air
    let critical = (1.0 / eta).asin();
    for deg in [45.0f32, 60.0, 89.0] {
        let ti = deg.to_radians();
        assert!(ti > critical);
        let d = v(ti.sin(), -ti.cos(), 0.0);
        assert!(refract(d, n, eta).is_none(), "{deg}°");
        assert_eq!(fresnel_dielectric(ti.cos(), eta), 1.0);
    }
    let below = (critical - 0.05).cos();
    assert!(fresnel_dielectric(below, eta) < 1.0);
    // Normal incidence: ((n1 − n2) / (n1 + n2))² = 0.04 for glass.
    assert!((fresnel_dielectric(1.0, 1.0 / 1.5) - 0.04).abs() < 1e-6);
}

#[test]
fn rendered_diffuse_sphere_matches_the_analytic_value() {
    // A diffuse sphere of albedo ρ, the camera and a point light at the same place on its axis: the pixel at
    // the centre of the image faces the light, so it shows ρ I / (4 π d²) with d the distance to the surface.
    let mut scene = Scene::new("analytic");
    let m = scene.add_material(Material::diffuse(Vec3::splat(ALBEDO)));
    scene.spheres.push(SphereObject::new(Sphere::new(Vec3::ZERO, 1.0), m));
    let eye = v(0.0, 0.0, 5.0);
    scene.emitters.push(EmitterDesc::report_point(eye, Vec3::splat(INTENSITY)));
    scene.camera = CameraDesc::looking_at(eye, Vec3::ZERO, Vec3::Y, 20.0);
    scene.settings.width = 31;
    scene.settings.height = 31;
    scene.settings.samples_per_pixel = 1;
    scene.settings.max_depth = 1;
    let settings = scene.settings.clone();
    let rs = RenderScene::build(scene, "bvh", &AccelParams::default()).unwrap();
    let integrator = PhongIntegrator { max_depth: 1, light_samples: 1 };
    let out = render::render(&rs, &settings, &integrator, RenderOptions::default()).unwrap();
    let got = out.image.get(15, 15).x;
    let d = 4.0;
    let want = ALBEDO * INTENSITY / (4.0 * PI * d * d);
    // The jittered sample lands within the centre pixel, where n·l and d differ from the axis by < 0.1 %.
    assert!((got - want).abs() < 2e-3 * want, "{got} vs {want}");
    assert_eq!(out.counters.camera, 31 * 31);
}

#[test]
fn the_whitted_ray_tree_is_bounded() {
    // A glass sphere in a closed mirror box: every reflection and refraction spawns more, so the tree grows
    // geometrically with the depth; at depth 1000 the work per camera ray must stay bounded.
    let mut scene = Scene::new("mirror box");
    let mirror = scene.add_material(Material::reflective(Vec3::ZERO, Vec3::splat(0.99)));
    let glass = scene.add_material(Material::refractive(Vec3::ONE, 1.5));
    let mut walls = Mesh::default();
    let s = 2.0;
    let c = |x: f32, y: f32, z: f32| v(x * s, y * s, z * s);
    for [a, b, cc, d] in [
        [c(-1., -1., -1.), c(1., -1., -1.), c(1., 1., -1.), c(-1., 1., -1.)],
        [c(-1., -1., 1.), c(-1., 1., 1.), c(1., 1., 1.), c(1., -1., 1.)],
        [c(-1., -1., -1.), c(-1., 1., -1.), c(-1., 1., 1.), c(-1., -1., 1.)],
        [c(1., -1., -1.), c(1., -1., 1.), c(1., 1., 1.), c(1., 1., -1.)],
        [c(-1., -1., -1.), c(-1., -1., 1.), c(1., -1., 1.), c(1., -1., -1.)],
        [c(-1., 1., -1.), c(1., 1., -1.), c(1., 1., 1.), c(-1., 1., 1.)],
    ] {
        walls.push_quad(a, b, cc, d);
    }
    scene.meshes.push(MeshObject { mesh: walls, material: mirror });
    scene.spheres.push(SphereObject::new(Sphere::new(Vec3::ZERO, 0.8), glass));
    scene.emitters.push(EmitterDesc::report_point(v(0.0, 1.5, 0.0), Vec3::splat(INTENSITY)));
    scene.camera = CameraDesc::looking_at(v(0.0, 0.0, 1.9), Vec3::ZERO, Vec3::Y, 60.0);
    (scene.settings.width, scene.settings.height, scene.settings.samples_per_pixel) = (8, 6, 1);
    let settings = scene.settings.clone();
    let rs = RenderScene::build(scene, "bvh", &AccelParams::default()).unwrap();
    let integrator = PhongIntegrator { max_depth: 1000, light_samples: 1 };
    let out = render::render(&rs, &settings, &integrator, RenderOptions::default()).unwrap();
    let c = out.counters;
    let secondary = c.reflection + c.refraction;
    assert!(secondary <= 4096 * c.camera, "{secondary} secondary rays for {} camera rays", c.camera);
    assert!(secondary > 100 * c.camera, "the tree is still traced deep: {secondary}");
    assert!(out.image.pixels.iter().all(|p| p.is_finite()));
}

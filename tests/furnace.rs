//! pbrt-v4's furnace test for the path tracer: a camera inside a closed diffuse sphere of reflectance 1/2 sees
//! radiance exactly 1 everywhere when the sphere is lit by a point light of intensity π at its centre (direct
//! light 1/2, which the walls reflect with albedo 1/2 without end: 1/2 + 1/4 + ... = 1), or when its walls
//! emit radiance 1/2 themselves. Every pixel must be within 0.025 of 1, for every sampler. The particle tracer,
//! which starts its paths on the light (the point, or the walls) and joins every bounce to the camera, must
//! give the same.

use raylab::accel::AccelParams;
use raylab::geometry::{Mesh, Sphere, Vec3};
use raylab::render::{self, RenderOptions};
use raylab::scene::{
    BsdfDesc, CameraDesc, EmitterDesc, FilterDesc, IntegratorDesc, Material, MeshObject, RenderScene, SamplerKind,
    Scene, SphereObject,
};

const SIZE: u32 = 12;
const SPP: u32 = 1024;

fn camera() -> CameraDesc {
    CameraDesc::looking_at(Vec3::new(0.1, -0.2, 0.3), Vec3::new(0.5, 0.1, -1.0), Vec3::Y, 80.0)
}

fn render(scene: Scene, sampler: SamplerKind) -> Vec<f32> {
    render_with(scene, sampler, IntegratorDesc::DEFAULT_PATH, SPP)
}

/// The particle tracer's light paths per pixel. Its estimate of a pixel gathers the joins that land there, so at
/// the same noise it would need far more paths than the path tracer needs samples, more than a quick test can
/// trace; it is held to the furnace's 0.025 on 3 × 3 blocks of pixels instead, and its whole image's mean to
/// 0.005.
const PARTICLE_SPP: u32 = 8192;

fn render_with(mut scene: Scene, sampler: SamplerKind, integrator: IntegratorDesc, spp: u32) -> Vec<f32> {
    scene.integrator = integrator;
    scene.sampler = sampler;
    scene.filter = FilterDesc::Box;
    scene.camera = camera();
    (scene.settings.width, scene.settings.height, scene.settings.samples_per_pixel) = (SIZE, SIZE, spp);
    let settings = scene.settings.clone();
    let rs = RenderScene::build(scene, "bvh", &AccelParams::default()).unwrap();
    let integrator = render::integrator::create(&rs.integrator, &settings);
    let out = render::render(&rs, &settings, integrator.as_ref(), RenderOptions::default()).unwrap();
    assert_eq!(out.nonfinite_samples, 0);
    out.image.pixels.iter().flat_map(|p| p.to_array()).collect()
}

fn check(values: &[f32], what: &str) {
    assert!(values.len() == (SIZE * SIZE * 3) as usize);
    let worst = values.iter().map(|v| (v - 1.0).abs()).fold(0.0f32, f32::max);
    let mean = values.iter().sum::<f32>() / values.len() as f32;
    assert!(worst < 0.025, "{what}: worst pixel off by {worst} (mean {mean})");
}

/// A unit sphere of triangles whose faces point inwards (a latitude–longitude tessellation).
fn inward_sphere() -> Mesh {
    let (rings, segments) = (48u32, 96u32);
    let mut m = Mesh::default();
    for i in 0..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segments {
            let phi = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
            m.positions.push(Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin()));
        }
    }
    for i in 0..rings {
        for j in 0..segments {
            let a = i * segments + j;
            let b = i * segments + (j + 1) % segments;
            let (c, d) = (a + segments, b + segments);
            // Counter-clockwise seen from inside.
            m.indices.push([a, c, b]);
            m.indices.push([b, c, d]);
        }
    }
    m
}

/// Every sampler kind.
const SAMPLERS: [SamplerKind; 5] = [
    SamplerKind::Independent,
    SamplerKind::Stratified,
    SamplerKind::Multijitter,
    SamplerKind::LowDiscrepancy,
    SamplerKind::Orthogonal,
];

fn point_light_furnace() -> Scene {
    let mut scene = Scene::new("furnace");
    let walls = scene.add_material(Material {
        bsdf: BsdfDesc::TwoSided {
            front: Box::new(BsdfDesc::Diffuse { reflectance: Vec3::splat(0.5).into() }),
            back: Box::new(BsdfDesc::Diffuse { reflectance: Vec3::splat(0.5).into() }),
        },
        emission: None,
        emission_texture: None,
        media: Default::default(),
    });
    scene.spheres.push(SphereObject::new(Sphere::new(Vec3::ZERO, 1.0), walls));
    scene.emitters.push(EmitterDesc::Point { position: Vec3::ZERO, intensity: Vec3::splat(std::f32::consts::PI) });
    scene
}

fn emitting_walls_furnace() -> Scene {
    let mut scene = Scene::new("furnace");
    let walls = scene.add_material(Material {
        bsdf: BsdfDesc::Diffuse { reflectance: Vec3::splat(0.5).into() },
        emission: Some(Vec3::splat(0.5)),
        emission_texture: None,
        media: Default::default(),
    });
    scene.meshes.push(MeshObject { mesh: inward_sphere(), material: walls });
    scene
}

/// [`check`] on the means of 3 × 3 blocks of pixels, and the whole image's mean within 0.005.
fn check_blocks(values: &[f32], what: &str) {
    let n = SIZE as usize;
    let mut worst = 0.0f32;
    for (by, bx) in (0..n / 3).flat_map(|y| (0..n / 3).map(move |x| (y, x))) {
        for c in 0..3 {
            let sum: f32 = (0..9).map(|k| values[((by * 3 + k / 3) * n + bx * 3 + k % 3) * 3 + c]).sum();
            worst = worst.max((sum / 9.0 - 1.0).abs());
        }
    }
    let mean = values.iter().sum::<f32>() / values.len() as f32;
    assert!(worst < 0.025 && (mean - 1.0).abs() < 0.005, "{what}: worst block off by {worst}, mean {mean}");
}

#[test]
fn furnace_particle_tracer() {
    let ptracer = IntegratorDesc::ParticleTracer { max_depth: -1, rr_depth: 5, hide_emitters: false };
    let spp = PARTICLE_SPP;
    let point = render_with(point_light_furnace(), SamplerKind::Independent, ptracer, spp);
    check_blocks(&point, "particles, point light");
    let walls = render_with(emitting_walls_furnace(), SamplerKind::Independent, ptracer, spp);
    check_blocks(&walls, "particles, emitting walls");
}

#[test]
fn furnace_point_light_at_the_centre() {
    for sampler in SAMPLERS {
        check(&render(point_light_furnace(), sampler), &format!("point light, {sampler:?}"));
    }
}

#[test]
fn furnace_emitting_walls() {
    for sampler in SAMPLERS {
        check(&render(emitting_walls_furnace(), sampler), &format!("emitting walls, {sampler:?}"));
    }
}

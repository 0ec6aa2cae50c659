//! pbrt-v4's furnace test for the path tracer: a camera inside a closed diffuse sphere of reflectance 1/2 sees
//! radiance exactly 1 everywhere when the sphere is lit by a point light of intensity π at its centre (direct
//! light 1/2, which the walls reflect with albedo 1/2 without end: 1/2 + 1/4 + ... = 1), or when its walls
//! emit radiance 1/2 themselves. Every pixel must be within 0.025 of 1, for every sampler.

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

fn render(mut scene: Scene, sampler: SamplerKind) -> Vec<f32> {
    scene.integrator = IntegratorDesc::DEFAULT_PATH;
    scene.sampler = sampler;
    scene.filter = FilterDesc::Box;
    scene.camera = camera();
    (scene.settings.width, scene.settings.height, scene.settings.samples_per_pixel) = (SIZE, SIZE, SPP);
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

#[test]
fn furnace_point_light_at_the_centre() {
    for sampler in SAMPLERS {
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
        check(&render(scene, sampler), &format!("point light, {sampler:?}"));
    }
}

#[test]
fn furnace_emitting_walls() {
    for sampler in SAMPLERS {
        let mut scene = Scene::new("furnace");
        let walls = scene.add_material(Material {
            bsdf: BsdfDesc::Diffuse { reflectance: Vec3::splat(0.5).into() },
            emission: Some(Vec3::splat(0.5)),
            emission_texture: None,
            media: Default::default(),
        });
        scene.meshes.push(MeshObject { mesh: inward_sphere(), material: walls });
        check(&render(scene, sampler), &format!("emitting walls, {sampler:?}"));
    }
}

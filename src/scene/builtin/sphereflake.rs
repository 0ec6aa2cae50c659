//! Eric Haines' sphereflake, the "balls" scene of the Standard Procedural Databases (SPD, 1987): a sphere with
//! nine children of a third of its radius, recursively, on a square floor, lit by three lights.
//! Level L holds Σ_{i=0..L} 9^i spheres: level 4 = 7,381, level 5 = 66,430, level 6 = 597,871.

use crate::geometry::{Mesh, Sphere, Vec3};
use crate::scene::{CameraDesc, DefineError, Defines, EmitterDesc, Material, MeshObject, Scene, SphereObject};
use glam::{Mat3A, Quat};

/// Parameters: (name, default, help).
pub const PARAMS: &[(&str, &str, &str)] = &[("level", "4", "recursion depth, 0 to 7 (level 4 = 7,381 spheres)")];

/// Builds the scene.
pub fn build(defines: &Defines) -> Result<Scene, DefineError> {
    let level: u32 = defines.get("level", 4, 0, 7)?;
    let mut scene = Scene::new(&format!("sphereflake (level {level})"));
    // SPD's "UNC sky blue" background, viewpoint and 45° field of view.
    scene.settings.background = Vec3::new(0.078, 0.361, 0.753);
    scene.camera = CameraDesc::looking_at(Vec3::new(2.1, 1.3, 1.7), Vec3::ZERO, Vec3::Z, 45.0);
    // SPD lights have unit intensity scaled by 1/√3; our lights follow I/(4πd²), so the intensity is chosen to
    // give about that irradiance at the flake (the lights are 5.4 to 5.9 units away).
    let intensity = Vec3::splat(4.0 * std::f32::consts::PI * 30.0 / 3f32.sqrt());
    for p in [Vec3::new(4.0, 3.0, 2.0), Vec3::new(1.0, -4.0, 4.0), Vec3::new(-3.0, 1.0, 5.0)] {
        scene.emitters.push(EmitterDesc::report_point(p, intensity));
    }
    // The sky: the background colour of the Phong image, and for the physically based integrators an
    // environment of that radiance.
    scene.emitters.push(EmitterDesc::Constant { radiance: scene.settings.background });
    scene.phong_ambient = Some(Vec3::splat(0.1));

    // Floor: beige, diffuse 0.8, a 24×24 square at z = −0.5.
    let floor = scene.add_material(Material::diffuse(Vec3::new(1.0, 0.75, 0.33) * 0.8));
    let mut mesh = Mesh::default();
    let (s, z) = (12.0, -0.5);
    mesh.push_quad(Vec3::new(-s, -s, z), Vec3::new(s, -s, z), Vec3::new(s, s, z), Vec3::new(-s, s, z));
    scene.meshes.push(MeshObject { mesh, material: floor });

    // Spheres: SPD's "mirrored" surface, diffuse 0.5 and reflection 0.5 of colour (1, 0.9, 0.7).
    let ball = scene.add_material(Material::reflective(Vec3::new(1.0, 0.9, 0.7) * 0.5, Vec3::splat(0.5)));
    let children = child_directions();
    let mut spheres = Vec::with_capacity(sphere_count(level));
    flake(&mut spheres, Vec3::ZERO, 0.5, Vec3::Z, level, &children);
    scene.spheres = spheres.into_iter().map(|sphere| SphereObject::new(sphere, ball)).collect();
    Ok(scene)
}

/// Number of spheres at a level.
pub fn sphere_count(level: u32) -> usize {
    (0..=level).map(|i| 9usize.pow(i)).sum()
}

/// The nine child directions relative to a parent pointing along +z, as in SPD's `create_objset`: three trios,
/// each trio rotated 120° about z, six of the children lower and three higher on the parent.
fn child_directions() -> [Vec3; 9] {
    let d = std::f32::consts::FRAC_1_SQRT_2;
    let trio = [Vec3::new(d, d, 0.0), Vec3::new(d, 0.0, -d), Vec3::new(0.0, d, -d)];
    let tilt = Mat3A::from_axis_angle(Vec3::new(1.0, -1.0, 0.0).normalize().into(), (2.0 / 6f32.sqrt()).asin());
    let mut out = [Vec3::ZERO; 9];
    for set in 0..3 {
        let spin = Mat3A::from_rotation_z(set as f32 * 2.0 * std::f32::consts::PI / 3.0);
        for (k, t) in trio.iter().enumerate() {
            out[set * 3 + k] = spin * (tilt * *t);
        }
    }
    out
}

/// Emits the sphere at `center` and, recursively, its children: each of radius r/3, touching the parent, placed
/// in the parent's frame that maps +z to `dir`.
fn flake(out: &mut Vec<Sphere>, center: Vec3, radius: f32, dir: Vec3, level: u32, children: &[Vec3; 9]) {
    out.push(Sphere::new(center, radius));
    if level == 0 {
        return;
    }
    let rot = Mat3A::from_quat(Quat::from_rotation_arc(Vec3::Z.into(), dir.into()));
    let child_radius = radius / 3.0;
    let dist = radius + child_radius;
    for c in children {
        let d = rot * *c;
        flake(out, center + d * dist, child_radius, d, level - 1, children);
    }
}

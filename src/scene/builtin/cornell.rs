//! A Cornell box (Goral et al. 1984) of triangles: white floor, ceiling and back wall, red left and green right
//! walls, a mirror sphere, a glass sphere, and a spherical area light under the ceiling.

use crate::geometry::{Mesh, Sphere, Vec3};
use crate::scene::{CameraDesc, DefineError, Defines, Material, MeshObject, Scene, SphereObject};

/// Parameters: (name, default, help).
pub const PARAMS: &[(&str, &str, &str)] = &[
    ("light_radius", "0.15", "radius of the spherical area light (0.01 to 0.4)"),
    ("ior", "1.5", "index of refraction of the glass sphere (1 to 3)"),
];

/// Builds the scene: the room spans [−1, 1]³, open towards the camera at +z.
pub fn build(defines: &Defines) -> Result<Scene, DefineError> {
    let light_radius: f32 = defines.get("light_radius", 0.15, 0.01, 0.4)?;
    let ior: f32 = defines.get("ior", 1.5, 1.0, 3.0)?;
    let mut scene = Scene::new("cornell");
    scene.settings.background = Vec3::ZERO;
    scene.camera = CameraDesc::looking_at(Vec3::new(0.0, 0.0, 3.9), Vec3::ZERO, Vec3::Y, 37.0);
    scene.phong_ambient = Some(Vec3::splat(0.05));

    let white = scene.add_material(Material::diffuse(Vec3::splat(0.73)));
    let red = scene.add_material(Material::diffuse(Vec3::new(0.63, 0.065, 0.05)));
    let green = scene.add_material(Material::diffuse(Vec3::new(0.14, 0.45, 0.091)));
    let mirror = scene.add_material(Material::reflective(Vec3::ZERO, Vec3::splat(0.95)));
    let glass = scene.add_material(Material::refractive(Vec3::ONE, ior));
    // Radiance chosen so the floor under the light receives an irradiance of about 1.5.
    let radiance = Vec3::new(1.0, 0.85, 0.6) * (1.5 * 1.8 * 1.8 / (light_radius * light_radius));
    let lamp = scene.add_material(Material::emissive(radiance));

    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let mut whites = Mesh::default();
    whites.push_quad(v(-1.0, -1.0, 1.0), v(1.0, -1.0, 1.0), v(1.0, -1.0, -1.0), v(-1.0, -1.0, -1.0)); // floor
    whites.push_quad(v(-1.0, 1.0, -1.0), v(1.0, 1.0, -1.0), v(1.0, 1.0, 1.0), v(-1.0, 1.0, 1.0)); // ceiling
    whites.push_quad(v(-1.0, -1.0, -1.0), v(1.0, -1.0, -1.0), v(1.0, 1.0, -1.0), v(-1.0, 1.0, -1.0)); // back
    let mut left = Mesh::default();
    left.push_quad(v(-1.0, -1.0, 1.0), v(-1.0, -1.0, -1.0), v(-1.0, 1.0, -1.0), v(-1.0, 1.0, 1.0));
    let mut right = Mesh::default();
    right.push_quad(v(1.0, -1.0, -1.0), v(1.0, -1.0, 1.0), v(1.0, 1.0, 1.0), v(1.0, 1.0, -1.0));
    scene.meshes.push(MeshObject { mesh: whites, material: white });
    scene.meshes.push(MeshObject { mesh: left, material: red });
    scene.meshes.push(MeshObject { mesh: right, material: green });

    scene.spheres.push(SphereObject::new(Sphere::new(v(-0.45, -0.62, -0.35), 0.38), mirror));
    scene.spheres.push(SphereObject::new(Sphere::new(v(0.45, -0.62, 0.25), 0.38), glass));
    scene.spheres.push(SphereObject::new(Sphere::new(v(0.0, 0.98 - light_radius, 0.0), light_radius), lamp));
    Ok(scene)
}

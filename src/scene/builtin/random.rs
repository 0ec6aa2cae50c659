//! Random spheres in a cube: the scaling scene (`-D count=N`), for measuring how build and render time grow
//! with the number of primitives.

use crate::geometry::{Sphere, Vec3};
use crate::render::Rng;
use crate::scene::{CameraDesc, DefineError, Defines, EmitterDesc, Material, Scene, SphereObject};

/// Parameters: (name, default, help).
pub const PARAMS: &[(&str, &str, &str)] =
    &[("count", "10000", "number of spheres (1 to 10,000,000)"), ("seed", "1", "seed of the positions and radii")];

/// Builds the scene: `count` spheres with centres uniform in [−1, 1]³ and radii such that they fill about a
/// tenth of the cube's volume whatever the count.
pub fn build(defines: &Defines) -> Result<Scene, DefineError> {
    let count: u32 = defines.get("count", 10_000, 1, 10_000_000)?;
    let seed: u64 = defines.get("seed", 1, 0, u64::MAX)?;
    let mut scene = Scene::new(&format!("random ({count} spheres)"));
    scene.settings.background = Vec3::new(0.1, 0.1, 0.15);
    scene.camera = CameraDesc::looking_at(Vec3::new(0.0, 0.5, 3.6), Vec3::ZERO, Vec3::Y, 40.0);
    scene.phong_ambient = Some(Vec3::splat(0.08));
    let intensity = Vec3::splat(4.0 * std::f32::consts::PI * 12.0);
    scene.emitters.push(EmitterDesc::report_point(Vec3::new(3.0, 4.0, 5.0), intensity));
    let material = scene.add_material(Material::glossy(Vec3::new(0.7, 0.5, 0.3), 0.3, 30.0));
    // Total volume ≈ 0.8 (a tenth of the cube): r = (0.8 / (count · 4π/3))^(1/3) on average.
    let mean_r = (0.8 / (count as f32 * 4.0 / 3.0 * std::f32::consts::PI)).cbrt();
    let mut rng = Rng::for_sample(seed, 0, seed);
    scene.spheres = (0..count)
        .map(|_| {
            let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - Vec3::ONE;
            let r = mean_r * (0.5 + rng.next_f32());
            SphereObject::new(Sphere::new(c, r), material)
        })
        .collect();
    Ok(scene)
}

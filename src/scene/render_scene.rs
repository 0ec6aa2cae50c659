use super::{CameraDesc, Geometry, Material, PointLight, Scene};
use crate::accel::{self, AccelError, AccelParams, AccelStats, Accelerator};
use crate::geometry::{Sphere, SupportedRange, Vec3};
use std::time::Instant;

/// A scene ready to render: flat geometry, the built acceleration structure, lights and materials.
pub struct RenderScene {
    /// The primitives.
    pub geometry: Geometry,
    /// The structure over them.
    pub accel: Box<dyn Accelerator<Geometry>>,
    /// Statistics of the structure, with its build time.
    pub accel_stats: AccelStats,
    /// Materials.
    pub materials: Vec<Material>,
    /// Point lights.
    pub point_lights: Vec<PointLight>,
    /// Emissive spheres, sampled as area lights: (sphere, emitted radiance).
    pub area_lights: Vec<(Sphere, Vec3)>,
    /// Ambient light.
    pub ambient: Vec3,
    /// Background colour.
    pub background: Vec3,
    /// Camera.
    pub camera: CameraDesc,
}

impl RenderScene {
    /// Flattens `scene` and builds the acceleration structure `accel_name` over it.
    pub fn build(scene: Scene, accel_name: &str, params: &AccelParams) -> Result<Self, AccelError> {
        let mut g = Geometry {
            spheres: scene.spheres.iter().map(|s| s.sphere).collect(),
            sphere_materials: scene.spheres.iter().map(|s| s.material).collect(),
            ..Default::default()
        };
        for (mi, m) in scene.meshes.into_iter().enumerate() {
            for f in 0..m.mesh.indices.len() {
                g.triangles.push(m.mesh.triangle(f));
                g.triangle_sources.push((mi as u32, f as u32));
            }
            g.meshes.push(m.mesh);
            g.mesh_materials.push(m.material);
        }
        // Queries are exact only within the supported range (see `geometry::robust`).
        let points: Vec<Vec3> =
            std::iter::once(scene.camera.position).chain(scene.point_lights.iter().map(|l| l.position)).collect();
        SupportedRange::check(&g.spheres, &g.triangles, &points).map_err(AccelError::OutOfRange)?;
        let area_lights = scene
            .spheres
            .iter()
            .filter(|s| scene.materials[s.material as usize].is_emissive())
            .map(|s| (s.sphere, scene.materials[s.material as usize].emission))
            .collect();
        let start = Instant::now();
        // The build runs as one task on rayon's pool, so that each of its parallel passes starts from a worker
        // thread instead of handing a job over from this one and sleeping until it is done (a wake-up per pass,
        // a visible share of a build that takes milliseconds).
        let accel = rayon::scope(|_| -> Result<_, AccelError> {
            let mut accel = accel::build(accel_name, &g, params)?;
            // Lay the primitives out in the structure's leaf order (part of the build, and timed with it).
            if let Some(order) = accel.leaf_order().filter(|o| o.len() == g.primitive_count()) {
                let new_id = g.reorder(&order);
                accel.remap_primitives(&new_id);
            }
            Ok(accel)
        })?;
        let build_seconds = start.elapsed().as_secs_f64();
        // Debug builds check every structure after every build; release builds rely on the test suite, which
        // validates each registered structure after each of its builds (`tests/accel_agreement.rs`).
        if cfg!(debug_assertions) {
            accel.validate(&g).map_err(|reason| AccelError::Invalid { name: accel_name.to_string(), reason })?;
        }
        let mut accel_stats = accel.stats();
        accel_stats.build_seconds = build_seconds;
        Ok(Self {
            geometry: g,
            accel,
            accel_stats,
            materials: scene.materials,
            point_lights: scene.point_lights,
            area_lights,
            ambient: scene.ambient,
            background: scene.settings.background,
            camera: scene.camera,
        })
    }
}

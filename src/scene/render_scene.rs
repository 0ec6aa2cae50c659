use super::phong::PhongView;
use super::{CameraDesc, EmitterDesc, FilterDesc, Geometry, IntegratorDesc, Material, SamplerKind, Scene, Texture};
use crate::accel::{self, AccelError, AccelParams, AccelStats, Accelerator};
use crate::geometry::{SupportedRange, Vec3};
use crate::light::{LightSet, NO_LIGHT};
use crate::render::material::PreparedBsdf;
use std::time::Instant;

/// A scene ready to render: flat geometry, the built acceleration structure, and what the integrators read.
pub struct RenderScene {
    /// The primitives.
    pub geometry: Geometry,
    /// The structure over them.
    pub accel: Box<dyn Accelerator<Geometry>>,
    /// Statistics of the structure, with its build time.
    pub accel_stats: AccelStats,
    /// The materials, in Mitsuba's terms.
    pub materials: Vec<Material>,
    /// The emitters that are not shapes.
    pub emitters: Vec<EmitterDesc>,
    /// The textures.
    pub textures: Vec<Texture>,
    /// The lights, for the physically based integrators.
    pub lights: LightSet,
    /// Each material's BSDF, prepared for evaluation.
    pub bsdfs: Vec<PreparedBsdf>,
    /// The report's view of the scene, for the `phong` integrator.
    pub phong: PhongView,
    /// Background colour of the `phong` integrator (the report's `Settings::background`).
    pub background: Vec3,
    /// Camera.
    pub camera: CameraDesc,
    /// The film's reconstruction filter.
    pub filter: FilterDesc,
    /// The sample generator of the physically based integrators.
    pub sampler: SamplerKind,
    /// The integrator the scene asked for.
    pub integrator: IntegratorDesc,
    /// The output variables to write beside the image.
    pub aovs: Vec<super::AovChannel>,
    /// The participating media ([`Material::media`] indexes them).
    pub media: Vec<crate::medium::Medium>,
    /// The medium the camera is in.
    pub camera_medium: Option<u32>,
}

/// Builds the structure `accel_name` over `g` and lays the primitives of `g` out in the structure's leaf order
/// (part of the build, and timed with it); returns the structure and its statistics with the build time. Runs
/// on the current rayon pool.
pub fn build_accel(
    g: &mut Geometry,
    accel_name: &str,
    params: &AccelParams,
) -> Result<(Box<dyn Accelerator<Geometry>>, AccelStats), AccelError> {
    let start = Instant::now();
    // The build runs as one task on rayon's pool, so that each of its parallel passes starts from a worker
    // thread instead of handing a job over from this one and sleeping until it is done (a wake-up per pass,
    // a visible share of a build that takes milliseconds).
    let accel = rayon::scope(|_| -> Result<_, AccelError> {
        let mut accel = accel::build(accel_name, &*g, params)?;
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
        accel.validate(g).map_err(|reason| AccelError::Invalid { name: accel_name.to_string(), reason })?;
    }
    let mut accel_stats = accel.stats();
    accel_stats.build_seconds = build_seconds;
    Ok((accel, accel_stats))
}

impl RenderScene {
    /// Flattens `scene` and builds the acceleration structure `accel_name` over it.
    pub fn build(mut scene: Scene, accel_name: &str, params: &AccelParams) -> Result<Self, AccelError> {
        // Mesh-attribute textures read the meshes by their index here, which is their index in the geometry.
        let meshes: Vec<&crate::geometry::Mesh> = scene.meshes.iter().map(|m| &m.mesh).collect();
        for t in &mut scene.textures {
            t.bind_meshes(&meshes);
        }
        let phong = PhongView::of(&scene);
        let (lights, sphere_lights, mesh_lights) = LightSet::new(&scene);
        let bsdfs = scene.materials.iter().map(|m| PreparedBsdf::new(&m.bsdf, &scene.textures)).collect();
        let mut g = Geometry {
            spheres: scene.spheres.iter().map(|s| s.sphere).collect(),
            sphere_materials: scene.spheres.iter().map(|s| s.material).collect(),
            sphere_lights: if sphere_lights.iter().any(|&l| l != NO_LIGHT) { sphere_lights } else { Vec::new() },
            mesh_lights,
            sphere_frames: if scene.spheres.iter().any(|s| s.to_local != glam::Mat3::IDENTITY) {
                scene.spheres.iter().map(|s| s.to_local).collect()
            } else {
                Vec::new()
            },
            ..Default::default()
        };
        for m in scene.meshes {
            g.push_mesh(m.mesh, m.material);
        }
        for o in scene.sdf_grids {
            g.push_sdf_grid(o.grid, o.material);
        }
        for o in scene.curves {
            g.push_curves(o.curves, o.material);
        }
        // Queries are exact only within the supported range (see `geometry::robust`).
        let aspect = scene.settings.width as f32 / scene.settings.height.max(1) as f32;
        let points: Vec<Vec3> = scene
            .camera
            .origin_extremes(aspect)
            .into_iter()
            .chain(scene.emitters.iter().filter_map(|e| match e {
                crate::scene::EmitterDesc::Point { position, .. } => Some(*position),
                crate::scene::EmitterDesc::Spot { to_world, .. }
                | crate::scene::EmitterDesc::Projector { to_world, .. } => {
                    Some(to_world.transform_point3(glam::Vec3::ZERO).into())
                }
                _ => None,
            }))
            .collect();
        SupportedRange::check(&g.spheres, &g.triangles, &points).map_err(AccelError::OutOfRange)?;
        let (accel, accel_stats) = build_accel(&mut g, accel_name, params)?;
        // After the build, which lays the triangles out in its leaf order.
        g.store_normals();
        Ok(Self {
            geometry: g,
            accel,
            accel_stats,
            materials: scene.materials,
            emitters: scene.emitters,
            textures: scene.textures,
            lights,
            bsdfs,
            phong,
            background: scene.settings.background,
            camera: scene.camera,
            filter: scene.filter,
            sampler: scene.sampler,
            integrator: scene.integrator,
            aovs: scene.aovs,
            media: scene.media.iter().map(crate::medium::Medium::new).collect(),
            camera_medium: scene.camera_medium,
        })
    }
}

//! Scenes: the editable description ([`Scene`]), the render-ready form that owns the built acceleration
//! structure ([`RenderScene`], Tungsten's `Scene` / `TraceableScene` split), and the built-in scenes.

pub mod builtin;
mod defines;
mod emitter;
pub mod error;
mod geometry_set;
mod integrator;
mod material;
mod medium;
pub mod mesh_io;
pub mod models;
pub mod phong;
mod render_scene;
mod sensor;
pub mod spectrum;
pub mod vertex_spheres;
pub mod xml;

pub use crate::texture::Texture;
pub use defines::{DefineError, Defines};
pub use emitter::EmitterDesc;
pub use error::{LoadError, Location, Position};
pub use geometry_set::{Geometry, Interaction, Leaving, PACKED_MIN_TRIANGLES, PackPolicy, SurfacePoint, sphere_uv};
pub use integrator::{AovChannel, AovKind, INTEGRATORS, IntegratorDesc, IntegratorInfo};
pub use material::{
    BsdfDesc, FloatParam, Material, MicrofacetKind, PhongHint, PrincipledDesc, PrincipledThinDesc, SpectrumParam,
};
pub use medium::{HeterogeneousDesc, MediumDesc, PhaseDesc, ShapeMedia, VolumeDesc, VolumeValues};
pub use render_scene::{RenderScene, build_accel};
pub use sensor::{CameraDesc, FilterDesc, Projection, SamplerKind};

use crate::geometry::{Aabb, Mesh, Sphere, Vec3};
use crate::settings::Settings;

/// A sphere in a scene, with its material and its local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereObject {
    /// The shape.
    pub sphere: Sphere,
    /// Index into [`Scene::materials`].
    pub material: u32,
    /// The linear map taking an offset from the centre to the sphere's local frame (Mitsuba's `to_object`
    /// without its translation, scaled by the radius), in which its texture coordinates and tangent are
    /// defined: the inverse of the rotation (or reflection) of its `to_world`, the identity for a sphere that
    /// was not rotated.
    pub to_local: glam::Mat3,
}

impl SphereObject {
    /// A sphere whose local frame is the world's.
    pub fn new(sphere: Sphere, material: u32) -> Self {
        Self { sphere, material, to_local: glam::Mat3::IDENTITY }
    }
}

/// A mesh in a scene, with its material.
#[derive(Clone, Debug)]
pub struct MeshObject {
    /// The shape, in world space.
    pub mesh: Mesh,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// A signed distance grid in a scene (Mitsuba's `sdfgrid`), with its material.
#[derive(Clone, Debug)]
pub struct SdfGridObject {
    /// The shape, placed in the world.
    pub grid: crate::geometry::SdfGrid,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// Linear curves in a scene (Mitsuba's `linearcurve`), with their material.
#[derive(Clone, Debug)]
pub struct CurvesObject {
    /// The shape, in the world.
    pub curves: crate::geometry::LinearCurves,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// An editable scene, described in Mitsuba 3's terms and units: shapes with their materials (BSDF and area
/// emission), the other emitters, textures, the sensor, film and sampler, the integrator, and the settings the
/// scene suggests. The report's Phong terms are a view of it ([`phong::PhongView`]).
#[derive(Clone, Debug)]
pub struct Scene {
    /// Display name.
    pub name: String,
    /// Settings the scene was designed for; command-line options override them.
    pub settings: Settings,
    /// Camera.
    pub camera: CameraDesc,
    /// The film's reconstruction filter.
    pub filter: FilterDesc,
    /// The sample generator of the physically based integrators.
    pub sampler: SamplerKind,
    /// The integrator the scene asks for.
    pub integrator: IntegratorDesc,
    /// Output variables of the first hit to write beside the image (Mitsuba's `aov` integrator), each
    /// rendered from the same camera samples.
    pub aovs: Vec<AovChannel>,
    /// Materials, referenced by index.
    pub materials: Vec<Material>,
    /// Spheres. Those whose material emits are area lights.
    pub spheres: Vec<SphereObject>,
    /// Triangle meshes. Those whose material emits are area lights.
    pub meshes: Vec<MeshObject>,
    /// Signed distance grids (they do not emit).
    pub sdf_grids: Vec<SdfGridObject>,
    /// Linear curves (they do not emit).
    pub curves: Vec<CurvesObject>,
    /// Emitters that are not shapes.
    pub emitters: Vec<EmitterDesc>,
    /// Textures, referenced by index.
    pub textures: Vec<Texture>,
    /// Participating media, referenced by index (from [`Material::media`] and `camera_medium`).
    pub media: Vec<MediumDesc>,
    /// The medium the camera is in (`None`: vacuum).
    pub camera_medium: Option<u32>,
    /// Ambient light `I_a` of the report's Phong model (its eq. 6), when the scene sets it; otherwise the
    /// Phong view uses the constant emitters' radiance.
    pub phong_ambient: Option<Vec3>,
}

impl Scene {
    /// An empty scene with default settings, the `phong` integrator, a box-filtered film and a camera at
    /// `z = 5` looking at the origin.
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            settings: Settings::default(),
            camera: CameraDesc::looking_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 40.0),
            filter: FilterDesc::Box,
            sampler: SamplerKind::Independent,
            integrator: IntegratorDesc::Phong,
            aovs: Vec::new(),
            materials: Vec::new(),
            spheres: Vec::new(),
            meshes: Vec::new(),
            sdf_grids: Vec::new(),
            curves: Vec::new(),
            emitters: Vec::new(),
            textures: Vec::new(),
            media: Vec::new(),
            camera_medium: None,
            phong_ambient: None,
        }
    }

    /// Adds a material and returns its index.
    pub fn add_material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        (self.materials.len() - 1) as u32
    }

    /// Number of triangles over all meshes.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.mesh.indices.len()).sum()
    }

    /// Bounds of all shapes.
    pub fn bounds(&self) -> Aabb {
        let s = self.spheres.iter().fold(Aabb::EMPTY, |b, s| b.union(&s.sphere.bounds()));
        let s = self.meshes.iter().fold(s, |b, m| b.union(&m.mesh.bounds()));
        let s = self.sdf_grids.iter().fold(s, |b, g| b.union(&g.grid.bounds()));
        self.curves.iter().fold(s, |b, c| b.union(&c.curves.all_bounds()))
    }
}

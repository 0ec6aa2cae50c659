//! Scenes: the editable description ([`Scene`]), the render-ready form that owns the built acceleration
//! structure ([`RenderScene`], Tungsten's `Scene` / `TraceableScene` split), and the built-in scenes.

pub mod builtin;
mod defines;
pub mod error;
mod geometry_set;
mod material;
pub mod mesh_io;
pub mod models;
mod render_scene;
pub mod vertex_spheres;
pub mod xml;

pub use defines::{DefineError, Defines};
pub use error::{LoadError, Location, Position};
pub use geometry_set::{Geometry, SurfacePoint};
pub use material::{Material, MaterialKind};
pub use render_scene::RenderScene;

use crate::geometry::{Aabb, Mesh, Sphere, Vec3};
use crate::settings::Settings;

/// A pinhole perspective camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraDesc {
    /// Eye position.
    pub position: Vec3,
    /// Point looked at.
    pub look_at: Vec3,
    /// Up direction (need not be perpendicular to the view direction).
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub vfov_degrees: f32,
}

/// A point light of intensity `I`: irradiance at distance `d` is `I / (4 π d²)` (the report's eq. 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Position.
    pub position: Vec3,
    /// Intensity `I` per RGB channel (radiant power).
    pub intensity: Vec3,
}

/// A sphere in a scene, with its material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereObject {
    /// The shape.
    pub sphere: Sphere,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// A mesh in a scene, with its material.
#[derive(Clone, Debug)]
pub struct MeshObject {
    /// The shape, in world space.
    pub mesh: Mesh,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// An editable scene: shapes, materials, lights, camera and the settings the scene suggests.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Display name.
    pub name: String,
    /// Settings the scene was designed for; command-line options override them.
    pub settings: Settings,
    /// Camera.
    pub camera: CameraDesc,
    /// Materials, referenced by index.
    pub materials: Vec<Material>,
    /// Spheres. Those whose material emits are area lights.
    pub spheres: Vec<SphereObject>,
    /// Triangle meshes.
    pub meshes: Vec<MeshObject>,
    /// Point lights.
    pub point_lights: Vec<PointLight>,
    /// Ambient light colour `I_a` of the Phong model (the report's eq. 6).
    pub ambient: Vec3,
}

impl Scene {
    /// An empty scene with default settings and a camera at `z = 5` looking at the origin.
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            settings: Settings::default(),
            camera: CameraDesc {
                position: Vec3::new(0.0, 0.0, 5.0),
                look_at: Vec3::ZERO,
                up: Vec3::Y,
                vfov_degrees: 40.0,
            },
            materials: Vec::new(),
            spheres: Vec::new(),
            meshes: Vec::new(),
            point_lights: Vec::new(),
            ambient: Vec3::ZERO,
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
        self.meshes.iter().fold(s, |b, m| b.union(&m.mesh.bounds()))
    }
}

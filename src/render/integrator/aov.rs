//! Debugging views of the first hit (Mitsuba's `depth` and `aov` integrators): its distance, or its shading
//! normal as a colour.

use super::{Integrator, RayCounters, TracedRay};
use crate::geometry::Vec3;
use crate::render::Sampler;
use crate::scene::RenderScene;

/// Which quantity to show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aov {
    /// Distance along the camera ray to the first hit (0 for a miss), in every channel.
    Depth,
    /// The shading normal `n` at the first hit as `(n + 1) / 2` (black for a miss).
    Normals,
}

/// The AOV integrator.
#[derive(Clone, Copy, Debug)]
pub struct AovIntegrator {
    /// What it shows.
    pub aov: Aov,
}

impl Integrator for AovIntegrator {
    fn radiance_traced(&self, scene: &RenderScene, camera: &TracedRay, _s: &mut Sampler, _c: &mut RayCounters) -> Vec3 {
        let (ray, Some(hit)) = (&camera.ray, camera.hit) else {
            return Vec3::ZERO;
        };
        match self.aov {
            Aov::Depth => Vec3::splat(hit.t * ray.dir.length()),
            Aov::Normals => (scene.geometry.interaction(ray, &hit).ns + Vec3::ONE) * 0.5,
        }
    }
}

//! Views of the first hit (Mitsuba's `depth` and `aov` integrators): its distance or its shading normal as a
//! colour, for debugging, and the output variables written beside an image (albedo, position, normals, ...).

use super::{Integrator, RayCounters, TracedRay};
use crate::geometry::Vec3;
use crate::render::Sampler;
use crate::scene::{AovKind, RenderScene};

/// Which quantity to show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aov {
    /// Distance along the camera ray to the first hit (0 for a miss), in every channel.
    Depth,
    /// The shading normal `n` at the first hit as `(n + 1) / 2` (black for a miss).
    Normals,
    /// An output variable's values, raw (channels beyond its count zero).
    Raw(AovKind),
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
            Aov::Raw(kind) => raw(scene, ray, &hit, kind),
        }
    }
}

/// Output variable `kind` at a camera ray's first hit.
fn raw(scene: &RenderScene, ray: &crate::geometry::Ray, hit: &crate::accel::Hit, kind: AovKind) -> Vec3 {
    let si = scene.geometry.interaction(ray, hit);
    match kind {
        AovKind::Depth => Vec3::new(hit.t * ray.dir.length(), 0.0, 0.0),
        AovKind::Position => si.p,
        AovKind::Uv => Vec3::new(si.uv.x, si.uv.y, 0.0),
        AovKind::GeoNormal => si.ng,
        AovKind::ShNormal => si.ns,
        AovKind::DpDu => si.dpdu,
        AovKind::DpDv => si.dpdv,
        AovKind::PrimIndex => Vec3::new(scene.geometry.index_in_shape(hit.prim) as f32, 0.0, 0.0),
        AovKind::Albedo => {
            let frame = super::shading::Frame::of(&si);
            let bsdf = scene.bsdfs[si.material as usize].at_surface(&si, &frame, &scene.textures);
            bsdf.diffuse_reflectance(frame.to_local(-ray.dir))
        }
    }
}

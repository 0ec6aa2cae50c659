//! Integrators: what radiance arrives along a camera ray. The report's Whitted/Phong tracer (`phong`), and
//! the physically based ones in Mitsuba's terms.

mod aov;
mod direct;
mod path;
mod phong;
pub mod ptracer;
pub mod shading;
mod volpath;

pub use aov::{Aov, AovIntegrator};
pub use direct::DirectIntegrator;
pub use path::PathIntegrator;
pub use phong::{PhongIntegrator, fresnel_dielectric, reflect, refract};
pub use ptracer::ParticleTracer;
pub use volpath::VolPathIntegrator;

use super::Sampler;
use crate::accel::{Hit, RayQuery, TraversalCounters};
use crate::geometry::{Ray, Vec3};
use crate::scene::{IntegratorDesc, RenderScene};
use crate::settings::Settings;
use serde::Serialize;

/// Rays by kind, plus the traversal work they caused; one per thread, merged at the end.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RayCounters {
    /// Primary rays from the camera.
    pub camera: u64,
    /// Shadow (occlusion) rays.
    pub shadow: u64,
    /// Mirror and Fresnel reflection rays.
    pub reflection: u64,
    /// Refraction rays.
    pub refraction: u64,
    /// Rays continuing a path in a direction its BSDF sampled.
    pub bsdf: u64,
    /// Rays leaving the lights (the particle tracer's).
    pub light: u64,
    /// Traversal work of all of them.
    #[serde(skip)]
    pub traversal: TraversalCounters,
}

impl RayCounters {
    /// All rays together.
    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.reflection + self.refraction + self.bsdf + self.light
    }
}

impl std::ops::AddAssign for RayCounters {
    fn add_assign(&mut self, o: Self) {
        self.camera += o.camera;
        self.shadow += o.shadow;
        self.reflection += o.reflection;
        self.refraction += o.refraction;
        self.bsdf += o.bsdf;
        self.light += o.light;
        self.traversal += o.traversal;
    }
}

/// A camera ray and its closest hit before the far clip, traced already: the renderer traces the camera rays of
/// neighbouring samples together ([`crate::accel::Accelerator::closest_hits`], packets in the BVHs).
#[derive(Clone, Copy, Debug)]
pub struct TracedRay {
    /// The ray.
    pub ray: Ray,
    /// Its closest hit.
    pub hit: Option<Hit>,
}

/// Computes the radiance arriving along a camera ray: one call per camera sample, the extension point of the
/// renderer (one dynamic call per sample; everything inside is monomorphic).
pub trait Integrator: Sync {
    /// Radiance (linear RGB) arriving along the camera ray of `camera`, whose first hit is traced already,
    /// drawing its random numbers from `sampler`.
    fn radiance_traced(
        &self,
        scene: &RenderScene,
        camera: &TracedRay,
        sampler: &mut Sampler,
        c: &mut RayCounters,
    ) -> Vec3;

    /// Radiance (linear RGB) arriving along `ray` from distances up to `t_max` (the far clip; the report's
    /// camera has none, and its renders pass `∞`): traces its first hit, then [`Integrator::radiance_traced`].
    fn radiance(&self, scene: &RenderScene, ray: &Ray, t_max: f32, sampler: &mut Sampler, c: &mut RayCounters) -> Vec3 {
        let hit = scene.accel.closest_hit(&scene.geometry, ray, 0.0, t_max, &mut c.traversal);
        self.radiance_traced(scene, &TracedRay { ray: *ray, hit }, sampler, c)
    }

    /// The radiance of each sample of `group`, whose camera rays are traced already. The default shades them
    /// one by one ([`Integrator::radiance_traced`]); integrators may trace the group's next rays together, with
    /// the same results.
    fn radiance_group(&self, scene: &RenderScene, group: SampleGroup, c: &mut RayCounters) {
        shade_each(self, scene, group, c);
    }

    /// The particle tracer this is, if it is one: its render traces paths from the lights, not camera samples,
    /// and [`crate::render::render`] hands it over whole.
    fn particle_tracer(&self) -> Option<&ParticleTracer> {
        None
    }

    /// True for the report's integrator, which keeps the report's stratified pixel pattern and random stream
    /// (so its images do not change).
    fn report_pattern(&self) -> bool {
        false
    }
}

/// Neighbouring camera samples shaded together ([`Integrator::radiance_group`]): sample `i` has camera ray
/// `cameras[i]` (its ray and far clip) with closest hit `hits[i]`, draws from `samplers[i]`, and its radiance
/// goes to `out[i]`.
pub struct SampleGroup<'a> {
    /// The camera rays, traced.
    pub cameras: &'a [RayQuery],
    /// Their closest hits.
    pub hits: &'a [Option<Hit>],
    /// Each sample's random stream, where the camera left it.
    pub samplers: &'a mut [Sampler],
    /// Each sample's radiance, written by the integrator.
    pub out: &'a mut [Vec3],
}

/// [`Integrator::radiance_group`] sample by sample.
fn shade_each<I: Integrator + ?Sized>(integrator: &I, scene: &RenderScene, g: SampleGroup, c: &mut RayCounters) {
    let samples = g.cameras.iter().zip(g.hits).zip(g.samplers.iter_mut()).zip(g.out.iter_mut());
    for (((camera, &hit), sampler), o) in samples {
        *o = integrator.radiance_traced(scene, &TracedRay { ray: camera.ray, hit }, sampler, c);
    }
}

/// Mitsuba's `max_depth` as a limit on vertices: −1 (or any negative value) is unbounded, `u32::MAX`.
fn depth_limit(max_depth: i32) -> u32 {
    u32::try_from(max_depth).unwrap_or(u32::MAX)
}

/// The integrator `desc` describes; the report's `phong` takes its depth and light samples from `settings`.
pub fn create(desc: &IntegratorDesc, settings: &Settings) -> Box<dyn Integrator> {
    match *desc {
        IntegratorDesc::Phong => {
            Box::new(PhongIntegrator { max_depth: settings.max_depth, light_samples: settings.light_samples })
        }
        IntegratorDesc::Path { max_depth, rr_depth, hide_emitters } => {
            Box::new(PathIntegrator::new(max_depth, rr_depth, hide_emitters))
        }
        IntegratorDesc::VolPath { max_depth, rr_depth, hide_emitters } => {
            Box::new(VolPathIntegrator { path: PathIntegrator::new(max_depth, rr_depth, hide_emitters) })
        }
        IntegratorDesc::ParticleTracer { max_depth, rr_depth, hide_emitters } => {
            Box::new(ParticleTracer::new(max_depth, rr_depth, hide_emitters))
        }
        IntegratorDesc::Direct { emitter_samples, bsdf_samples, hide_emitters } => {
            Box::new(DirectIntegrator { emitter_samples, bsdf_samples, hide_emitters })
        }
        IntegratorDesc::Depth => Box::new(AovIntegrator { aov: Aov::Depth }),
        IntegratorDesc::Normals => Box::new(AovIntegrator { aov: Aov::Normals }),
        IntegratorDesc::Aov(kind) => Box::new(AovIntegrator { aov: Aov::Raw(kind) }),
    }
}

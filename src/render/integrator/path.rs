//! `path`: unidirectional path tracing with next-event estimation, multiple importance sampling of emitter
//! and BSDF sampling (power heuristic) and Russian roulette, in Mitsuba 3's semantics (its `path` plugin):
//!
//! | parameter | default | meaning |
//! |---|---|---|
//! | `max_depth` | −1 | longest path in vertices; −1 unbounded, 1 only emitters seen directly, 0 black |
//! | `rr_depth` | 5 | depth from which Russian roulette may end a path |
//! | `hide_emitters` | false | hide emitters seen directly: the camera ray passes through area emitters, and the environment is black |
//!
//! Each vertex adds the emission it sees (weighted against the previous vertex's emitter sampling), samples
//! one light (weighted against BSDF sampling), then continues in a BSDF-sampled direction. Passing through a
//! `mask`'s transparent part or a `null` surface counts as a vertex, as in Mitsuba. Russian roulette keeps a
//! path with probability `min(max(throughput) η², 0.95)` from `rr_depth` on.

use super::shading::{Frame, emitted, mis_weight, sample_light};
use super::{Integrator, RayCounters, TracedRay};
use crate::bsdf::Lobes;
use crate::geometry::Vec3;
use crate::light::NO_LIGHT;
use crate::render::Sampler;
use crate::scene::RenderScene;

/// Camera rays skip at most this many emitters when emitters are hidden.
const MAX_EMITTER_SKIPS: u32 = 64;

/// The path tracer.
#[derive(Clone, Copy, Debug)]
pub struct PathIntegrator {
    /// Longest path in vertices (`u32::MAX` for unbounded).
    pub max_depth: u32,
    /// First depth at which Russian roulette applies.
    pub rr_depth: u32,
    /// Hide directly visible emitters.
    pub hide_emitters: bool,
}

impl PathIntegrator {
    /// From Mitsuba's parameters (`max_depth` −1 for unbounded).
    pub fn new(max_depth: i32, rr_depth: u32, hide_emitters: bool) -> Self {
        Self { max_depth: super::depth_limit(max_depth), rr_depth, hide_emitters }
    }
}

impl Integrator for PathIntegrator {
    fn radiance_traced(
        &self,
        scene: &RenderScene,
        camera: &TracedRay,
        sampler: &mut Sampler,
        c: &mut RayCounters,
    ) -> Vec3 {
        if self.max_depth == 0 {
            return Vec3::ZERO;
        }
        let lights = &scene.lights;
        let mut ray = camera.ray;
        let mut next = camera.hit;
        let mut throughput = Vec3::ONE;
        let mut result = Vec3::ZERO;
        let mut eta = 1.0f32;
        let mut depth = 0u32;
        let mut valid = !self.hide_emitters && !lights.environment.is_empty();
        // The previous vertex: position, the density its BSDF sampled this ray with, and whether that lobe was
        // a delta (no MIS with emitter sampling then).
        let mut prev_p = ray.origin;
        let mut prev_pdf = 1.0f32;
        let mut prev_delta = true;
        if self.hide_emitters {
            // The camera ray passes through emitters.
            let mut skips = 0;
            while let Some(h) = next {
                let si = scene.geometry.interaction(&ray, &h);
                if si.light == NO_LIGHT || skips == MAX_EMITTER_SKIPS {
                    break;
                }
                skips += 1;
                ray = si.spawn_ray(ray.dir);
                next = scene.accel.closest_hit(&scene.geometry, &ray, 0.0, f32::INFINITY, &mut c.traversal);
            }
        }
        loop {
            // Unit already: camera rays are normalised, and BSDF-sampled directions are unit in an orthonormal
            // frame.
            let dir = ray.dir;
            let Some(hit) = next else {
                // The ray escaped: the environment's radiance.
                if !lights.environment.is_empty() {
                    let l = lights.environment_radiance(dir);
                    let mis = if prev_delta { 1.0 } else { mis_weight(prev_pdf, lights.environment_pdf(dir)) };
                    result += throughput * l * mis;
                }
                break;
            };
            let si = scene.geometry.interaction(&ray, &hit);
            if si.light != NO_LIGHT {
                let l = emitted(scene, &si, -dir);
                if l != Vec3::ZERO {
                    let em_pdf = if prev_delta { 0.0 } else { lights.pdf(si.light, prev_p, dir, si.p, si.ns) };
                    result += throughput * l * mis_weight(prev_pdf, em_pdf);
                }
            }
            if depth.saturating_add(1) >= self.max_depth {
                valid |= si.light != NO_LIGHT && !self.hide_emitters;
                break;
            }
            let frame = Frame::of(&si);
            let bsdf = scene.bsdfs[si.material as usize].at_surface(&si, &frame, &scene.textures);
            let wi = frame.to_local(-dir);
            if bsdf.lobes().intersects(Lobes::SMOOTH) && !lights.is_empty() {
                let u = sampler.next_2d();
                result += throughput * sample_light(scene, &si, &frame, &bsdf, wi, u, (1.0, 1.0), c);
            }
            let (u1, u2) = (sampler.next_1d(), sampler.next_2d());
            let Some(bs) = bsdf.sample(wi, u1, u2) else { break };
            let wo = frame.to_world(bs.wo);
            ray = si.spawn_ray(wo);
            c.bsdf += 1;
            throughput *= bs.weight;
            eta *= bs.eta;
            valid |= !bs.lobe.intersects(Lobes::NULL);
            prev_p = si.p;
            prev_pdf = bs.pdf;
            prev_delta = bs.lobe.intersects(Lobes::DELTA);
            depth += 1;
            let t_max_component = throughput.max_element();
            if t_max_component.is_nan() || t_max_component <= 0.0 {
                break;
            }
            if depth >= self.rr_depth {
                let q = (t_max_component * eta * eta).min(0.95);
                if sampler.next_1d() >= q {
                    break;
                }
                throughput /= q;
            }
            next = scene.accel.closest_hit(&scene.geometry, &ray, 0.0, f32::INFINITY, &mut c.traversal);
        }
        if valid { result } else { Vec3::ZERO }
    }
}

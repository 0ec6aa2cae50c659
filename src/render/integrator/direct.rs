//! `direct`: direct illumination only, Mitsuba 3's `direct` plugin — emitter and BSDF sampling combined by
//! multiple importance sampling (power heuristic, each technique weighted by its share of the samples).
//!
//! | parameter | default | meaning |
//! |---|---|---|
//! | `emitter_samples` | `shading_samples` (1) | light samples per shading point |
//! | `bsdf_samples` | `shading_samples` (1) | BSDF samples per shading point |
//! | `hide_emitters` | false | hide emitters seen directly from the camera |

use super::shading::{Frame, emitted, mis_weight, sample_light};
use super::{Integrator, RayCounters, TracedRay};
use crate::bsdf::Lobes;
use crate::geometry::Vec3;
use crate::light::NO_LIGHT;
use crate::render::Sampler;
use crate::scene::RenderScene;

/// The direct-illumination integrator.
#[derive(Clone, Copy, Debug)]
pub struct DirectIntegrator {
    /// Light samples per shading point.
    pub emitter_samples: u32,
    /// BSDF samples per shading point.
    pub bsdf_samples: u32,
    /// Hide directly visible emitters.
    pub hide_emitters: bool,
}

impl Integrator for DirectIntegrator {
    fn radiance_traced(
        &self,
        scene: &RenderScene,
        camera: &TracedRay,
        sampler: &mut Sampler,
        c: &mut RayCounters,
    ) -> Vec3 {
        let lights = &scene.lights;
        let mut ray = camera.ray;
        let mut hit = camera.hit;
        let mut result = Vec3::ZERO;
        if self.hide_emitters {
            let mut skips = 0;
            while let Some(h) = hit {
                let si = scene.geometry.interaction(&ray, &h);
                if si.light == NO_LIGHT || skips == 64 {
                    break;
                }
                skips += 1;
                ray = si.spawn_ray(ray.dir);
                hit = scene.accel.closest_hit(&scene.geometry, &ray, 0.0, f32::INFINITY, &mut c.traversal);
            }
        }
        let dir = ray.dir.normalize();
        let Some(hit) = hit else {
            if !self.hide_emitters {
                result += lights.environment_radiance(dir);
            }
            return result;
        };
        let si = scene.geometry.interaction(&ray, &hit);
        if !self.hide_emitters && si.light != NO_LIGHT {
            result += emitted(scene, &si, -dir);
        }
        let frame = Frame::of(&si);
        let bsdf = scene.bsdfs[si.material as usize].at_surface(&si, &frame, &scene.textures);
        let wi = frame.to_local(-dir);
        let total = (self.emitter_samples + self.bsdf_samples) as f32;
        let (frac_light, frac_bsdf) = (self.emitter_samples as f32 / total, self.bsdf_samples as f32 / total);
        if bsdf.lobes().intersects(Lobes::SMOOTH) && !lights.is_empty() {
            let w = 1.0 / self.emitter_samples as f32;
            for _ in 0..self.emitter_samples {
                let u = sampler.next_2d();
                result += sample_light(scene, &si, &frame, &bsdf, wi, u, (frac_light, frac_bsdf), c) * w;
            }
        }
        for _ in 0..self.bsdf_samples {
            let (u1, u2) = (sampler.next_1d(), sampler.next_2d());
            let Some(bs) = bsdf.sample(wi, u1, u2) else { continue };
            if bs.weight == Vec3::ZERO {
                continue;
            }
            let wo = frame.to_world(bs.wo);
            let r = si.spawn_ray(wo);
            c.bsdf += 1;
            let delta = bs.lobe.intersects(Lobes::DELTA);
            let (l, em_pdf) = match scene.accel.closest_hit(&scene.geometry, &r, 0.0, f32::INFINITY, &mut c.traversal) {
                None => (lights.environment_radiance(wo), if delta { 0.0 } else { lights.environment_pdf(wo) }),
                Some(h) => {
                    let e = scene.geometry.interaction(&r, &h);
                    if e.light == NO_LIGHT {
                        continue;
                    }
                    let pdf = if delta { 0.0 } else { lights.pdf(e.light, si.p, wo, e.p, e.ns) };
                    (emitted(scene, &e, -wo), pdf)
                }
            };
            result += bs.weight * l * mis_weight(bs.pdf * frac_bsdf, em_pdf * frac_light) / self.bsdf_samples as f32;
        }
        result
    }
}

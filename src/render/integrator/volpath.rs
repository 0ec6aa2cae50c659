//! `volpath`: Mitsuba 3's volumetric path tracer (its `volpath` plugin), with the parameters of `path`
//! (`max_depth`, `rr_depth`, `hide_emitters`). In a scene without media it is `path`.
//!
//! In a homogeneous medium, free-flight distances are drawn with the extinction of one colour channel, chosen
//! at random for each distance, and weighted by the mean of the three channels' densities (one-sample MIS
//! with the balance heuristic, Veach 1997): the same image as Mitsuba's `volpath`, which keeps one channel per
//! path and divides by its density alone, with far less noise in chromatic media, as its `volpathmis` (also
//! rendered this way). A heterogeneous medium is crossed by delta tracking against its grey majorant, and
//! shadow rays by ratio tracking (`delta_tracking` and `ratio_tracking` below). A collision scatters by the
//! medium's phase function after next-event estimation (when the medium samples emitters); a collision counts
//! as a vertex of the path, as a surface does, and passing through a `null` surface does not. Shadow rays
//! carry the transmittance of the media they cross and pass through `null` surfaces, thin dielectrics (their
//! transmittance) and the transparent part of a `mask`, switching media there; any other surface blocks them.
//! An emitter found by a BSDF or phase-function sample is weighted against emitter sampling from the last
//! scattering vertex; after a chain of delta lobes from the camera it counts fully.
//! Which medium a ray is in follows the surfaces it crosses ([`crate::scene::ShapeMedia::target`]).

use super::shading::{Frame, emitted, mis_weight, shadow_target};
use super::{Integrator, PathIntegrator, RayCounters, TracedRay};
use crate::accel::Hit;
use crate::bsdf::Lobes;
use crate::geometry::{Ray, Vec3};
use crate::light::{LightSample, NO_LIGHT};
use crate::medium::Medium;
use crate::render::Sampler;
use crate::render::sampler::ONE_MINUS_EPSILON;
use crate::scene::{HeterogeneousDesc, Interaction, RenderScene};

/// Most `null` surfaces a shadow ray crosses before it counts as blocked.
const MAX_NULL_CROSSINGS: u32 = 256;

/// The volumetric path tracer.
#[derive(Clone, Copy, Debug)]
pub struct VolPathIntegrator {
    /// Its parameters, and the integrator for scenes without media.
    pub path: PathIntegrator,
}

/// Where a shadow ray starts: a surface (whose own primitive it must not hit again) or a point in a medium.
enum From<'a> {
    Surface(&'a Interaction),
    Medium(Vec3),
}

/// One path's state between its vertices.
struct PathState {
    ray: Ray,
    hit: Option<Hit>,
    medium: Option<u32>,
    throughput: Vec3,
    result: Vec3,
    eta: f32,
    depth: u32,
    valid: bool,
    /// Whether an emitter reached now counts without MIS: from the camera, or after delta lobes only.
    specular_chain: bool,
    /// The last scattering vertex and the density of the direction it sampled.
    last_p: Vec3,
    last_pdf: f32,
    /// Emitters the camera ray has passed through (when they are hidden).
    skips: u32,
}

/// What a path does after an event.
enum Next {
    /// Goes on from its new ray.
    Continue,
    /// Ends.
    End,
    /// Reaches the surface its ray hits (no collision in the medium before it).
    Surface,
}

impl PathState {
    /// Traces the path's new ray.
    fn trace(&mut self, scene: &RenderScene, c: &mut RayCounters) {
        self.hit = scene.accel.closest_hit(&scene.geometry, &self.ray, 0.0, f32::INFINITY, &mut c.traversal);
    }

    /// False once the throughput is zero or not a number.
    fn alive(&self) -> bool {
        let m = self.throughput.max_element();
        !(m.is_nan() || m <= 0.0)
    }
}

impl Integrator for VolPathIntegrator {
    fn radiance_traced(
        &self,
        scene: &RenderScene,
        camera: &TracedRay,
        sampler: &mut Sampler,
        c: &mut RayCounters,
    ) -> Vec3 {
        if scene.media.is_empty() {
            return self.path.radiance_traced(scene, camera, sampler, c);
        }
        let PathIntegrator { max_depth, rr_depth, hide_emitters } = self.path;
        if max_depth == 0 {
            return Vec3::ZERO;
        }
        let mut s = PathState {
            ray: camera.ray,
            hit: camera.hit,
            medium: scene.camera_medium,
            throughput: Vec3::ONE,
            result: Vec3::ZERO,
            eta: 1.0,
            depth: 0,
            valid: !hide_emitters && !scene.lights.environment.is_empty(),
            specular_chain: !hide_emitters,
            last_p: camera.ray.origin,
            last_pdf: 1.0,
            skips: 0,
        };
        loop {
            if !s.alive() {
                break;
            }
            if s.depth > rr_depth {
                let q = (s.throughput.max_element() * s.eta * s.eta).min(0.95);
                if sampler.next_1d() >= q {
                    break;
                }
                s.throughput /= q;
            }
            if s.depth >= max_depth {
                break;
            }
            let next = match s.medium {
                Some(m) => self.medium_event(scene, &scene.media[m as usize], &mut s, sampler, c),
                None => Next::Surface,
            };
            let next = match next {
                Next::Surface => self.surface_event(scene, &mut s, sampler, c),
                other => other,
            };
            match next {
                Next::End => break,
                _ => continue,
            }
        }
        if s.valid { s.result } else { Vec3::ZERO }
    }
}

impl VolPathIntegrator {
    /// The path's ray crossing medium `med` up to its surface: a free flight, and at a collision before the
    /// surface next-event estimation (when the medium samples emitters) and a direction from the phase
    /// function.
    fn medium_event(
        &self,
        scene: &RenderScene,
        med: &Medium,
        s: &mut PathState,
        sampler: &mut Sampler,
        c: &mut RayCounters,
    ) -> Next {
        let lights = &scene.lights;
        let dir = s.ray.dir;
        let t_surface = s.hit.map_or(f32::INFINITY, |h: Hit| h.t);
        let collision = match &med.heterogeneous {
            None => homogeneous_flight(med, &s.ray, t_surface, &mut s.throughput, sampler),
            Some((h, majorant)) => delta_tracking(med, h, *majorant, &s.ray, t_surface, &mut s.throughput, sampler),
        };
        if !s.alive() {
            return Next::End;
        }
        // Without a collision before the surface (or the end of the ray), on to the surface.
        let Some(p) = collision else { return Next::Surface };
        s.depth += 1;
        if s.depth >= self.path.max_depth {
            return Next::End;
        }
        s.valid = true;
        s.specular_chain = !med.sample_emitters;
        if med.sample_emitters && !lights.is_empty() {
            let u = sampler.next_2d();
            if let Some(ls) = lights.sample(p, u, &scene.textures) {
                let f = med.phase.eval(dir, ls.wi);
                if ls.pdf > 0.0 && ls.weight != Vec3::ZERO {
                    let tr = shadow_transmittance(scene, From::Medium(p), s.medium, &ls, sampler, c);
                    let mis = if ls.delta { 1.0 } else { mis_weight(ls.pdf, f) };
                    s.result += s.throughput * ls.weight * tr * (f * mis);
                }
            }
        }
        let (wo, pdf) = med.phase.sample(dir, sampler.next_2d());
        (s.last_p, s.last_pdf) = (p, pdf);
        s.ray = Ray::new(p, wo);
        c.bsdf += 1;
        s.trace(scene, c);
        Next::Continue
    }

    /// The surface the path's ray hits (or the environment it escapes to): the emission seen there,
    /// next-event estimation, and the BSDF's sample, switching media where the surface bounds one.
    fn surface_event(
        &self,
        scene: &RenderScene,
        s: &mut PathState,
        sampler: &mut Sampler,
        c: &mut RayCounters,
    ) -> Next {
        let PathIntegrator { max_depth, hide_emitters, .. } = self.path;
        let lights = &scene.lights;
        let dir = s.ray.dir;
        let Some(h) = s.hit else {
            let hidden = hide_emitters && s.depth == 0;
            if !lights.environment.is_empty() && !hidden {
                let l = lights.environment_radiance(dir);
                let w = if s.depth == 0 || s.specular_chain {
                    1.0
                } else {
                    mis_weight(s.last_pdf, lights.environment_pdf(dir))
                };
                s.result += s.throughput * l * w;
            }
            return Next::End;
        };
        let si = scene.geometry.interaction(&s.ray, &h);
        if si.light != NO_LIGHT {
            if hide_emitters && s.depth == 0 && s.skips < 64 {
                // The camera ray passes through emitters it sees directly.
                s.skips += 1;
                s.ray = si.spawn_ray(dir);
                s.trace(scene, c);
                return Next::Continue;
            }
            let l = emitted(scene, &si, -dir);
            if l != Vec3::ZERO {
                let w = if s.depth == 0 || s.specular_chain {
                    1.0
                } else {
                    mis_weight(s.last_pdf, lights.pdf(si.light, s.last_p, dir, si.p, si.ns))
                };
                s.result += s.throughput * l * w;
            }
        }
        let media = scene.materials[si.material as usize].media;
        let frame = Frame::of(&si);
        let bsdf = scene.bsdfs[si.material as usize].at_surface(&si, &frame, &scene.textures);
        let wi = frame.to_local(-dir);
        if bsdf.lobes().intersects(Lobes::SMOOTH) && s.depth + 1 < max_depth && !lights.is_empty() {
            let u = sampler.next_2d();
            if let Some(ls) = lights.sample(si.p, u, &scene.textures)
                && ls.pdf > 0.0
                && ls.weight != Vec3::ZERO
            {
                let (f, pdf) = bsdf.eval_pdf(wi, frame.to_local(ls.wi));
                if f != Vec3::ZERO {
                    let start = if media.is_transition() { media.target(ls.wi, si.ng) } else { s.medium };
                    let tr = shadow_transmittance(scene, From::Surface(&si), start, &ls, sampler, c);
                    let mis = if ls.delta { 1.0 } else { mis_weight(ls.pdf, pdf) };
                    s.result += s.throughput * f * ls.weight * tr * mis;
                }
            }
        }
        let (u1, u2) = (sampler.next_1d(), sampler.next_2d());
        let Some(bs) = bsdf.sample(wi, u1, u2) else { return Next::End };
        let wo = frame.to_world(bs.wo);
        s.throughput *= bs.weight;
        s.eta *= bs.eta;
        if !bs.lobe.intersects(Lobes::NULL) {
            s.depth += 1;
            (s.last_p, s.last_pdf) = (si.p, bs.pdf);
            s.valid = true;
            s.specular_chain |= bs.lobe.intersects(Lobes::DELTA);
        }
        if bs.lobe.intersects(Lobes::SMOOTH) {
            s.specular_chain = false;
        }
        if media.is_transition() {
            s.medium = media.target(wo, si.ng);
        }
        s.ray = si.spawn_ray(wo);
        c.bsdf += 1;
        s.trace(scene, c);
        Next::Continue
    }
}

/// The fraction of the light sample `ls`'s light that reaches `from`, travelling from the light through the
/// media on the way (`medium` at the start) and across `null` surfaces; zero when any other surface blocks it.
fn shadow_transmittance(
    scene: &RenderScene,
    from: From,
    mut medium: Option<u32>,
    ls: &LightSample,
    sampler: &mut Sampler,
    c: &mut RayCounters,
) -> Vec3 {
    c.shadow += 1;
    // Towards a point, an unnormalised ray reaching the target at t = 1; else an infinitely long one.
    let target = shadow_target(ls);
    let segment = |o: Vec3| match target {
        Some(q) => (q - o, 1.0),
        None => (ls.wi, f32::INFINITY),
    };
    let mut ray = match from {
        From::Surface(si) => {
            let o = si.spawn_origin(ls.wi);
            si.ray_from(o, segment(o).0)
        }
        From::Medium(p) => Ray::new(p, segment(p).0),
    };
    let mut tr = Vec3::ONE;
    let mut along = |med: Option<u32>, t: f32, ray: &Ray| {
        med.map_or(Vec3::ONE, |m| {
            let media: &Medium = &scene.media[m as usize];
            match &media.heterogeneous {
                None => media.transmittance(t * ray.dir.length()),
                Some((h, majorant)) => ratio_tracking(media, h, *majorant, ray, t, sampler),
            }
        })
    };
    for _ in 0..MAX_NULL_CROSSINGS {
        let t_max = segment(ray.origin).1;
        let Some(h) = scene.accel.closest_hit(&scene.geometry, &ray, 0.0, t_max, &mut c.traversal) else {
            return tr * along(medium, t_max, &ray);
        };
        tr *= along(medium, h.t, &ray);
        let si = scene.geometry.interaction(&ray, &h);
        let wi = Frame::of(&si).to_local(-ray.dir.normalize_or_zero());
        tr *= scene.bsdfs[si.material as usize].null_transmission(si.tex_point(), wi, &scene.textures);
        if tr == Vec3::ZERO {
            return Vec3::ZERO;
        }
        let media = scene.materials[si.material as usize].media;
        if media.is_transition() {
            medium = media.target(ray.dir, si.ng);
        }
        let o = si.spawn_origin(ray.dir);
        ray = si.ray_from(o, segment(o).0);
    }
    Vec3::ZERO
}

/// A free flight through a homogeneous medium along `ray` (unit direction) towards a surface at `t_surface`:
/// the collision point, with `throughput` weighted by the transmittance over the density of stopping there
/// and by the scattering coefficient, or `None`, weighted by the transmittance over the probability of getting
/// through. The distance is drawn with the extinction of one colour channel, chosen anew for each distance,
/// so that its density is the mean of the three channels' (one-sample MIS, the balance heuristic).
fn homogeneous_flight(
    med: &Medium,
    ray: &Ray,
    t_surface: f32,
    throughput: &mut Vec3,
    sampler: &mut Sampler,
) -> Option<Vec3> {
    let u = sampler.next_1d() * 3.0;
    let channel = (u as usize).min(2);
    let t = med.sample_distance((u - channel as f32).min(ONE_MINUS_EPSILON), channel);
    if t < t_surface {
        let tr = med.transmittance(t);
        let pdf = (tr * med.sigma_t).element_sum() / 3.0;
        *throughput *= tr * med.sigma_s / pdf;
        return Some(ray.at(t));
    }
    let tr = med.transmittance(t_surface);
    *throughput *= tr / (tr.element_sum() / 3.0);
    None
}

/// Delta tracking through a heterogeneous medium (Woodcock et al. 1965; in Mitsuba's spectral form, Novák et
/// al. 2018): tentative collisions at the rate of the (grey) `majorant` within the medium's volume and before
/// `t_surface`; each is real with the probability `mean(σt) / majorant` (`throughput` then weighted by
/// `σs / mean(σt)`) or null (weighted by `σn / mean(σn)`, `σn = majorant − σt`). Returns the real collision.
fn delta_tracking(
    med: &Medium,
    h: &HeterogeneousDesc,
    majorant: f32,
    ray: &Ray,
    t_surface: f32,
    throughput: &mut Vec3,
    sampler: &mut Sampler,
) -> Option<Vec3> {
    let (t0, t1) = med.range(ray)?;
    if majorant <= 0.0 {
        return None;
    }
    let end = t1.min(t_surface);
    let mut t = t0;
    loop {
        t += -(1.0 - sampler.next_1d()).ln() / majorant;
        if t >= end {
            return None;
        }
        let p = ray.at(t);
        let (sigma_t, sigma_s) = Medium::coefficients(h, p);
        let sigma_n = (Vec3::splat(majorant) - sigma_t).max(Vec3::ZERO);
        let mean_n = sigma_n.element_sum() / 3.0;
        if sampler.next_1d() < mean_n / majorant {
            *throughput *= sigma_n / mean_n;
            continue;
        }
        *throughput *= sigma_s / (sigma_t.element_sum() / 3.0);
        return Some(p);
    }
}

/// Ratio tracking (Cramer 1978; Novák et al. 2014) of the transmittance along `ray` from 0 to parameter `t`:
/// the product of `1 − σt / majorant` at tentative collisions drawn at the majorant's rate, per channel.
fn ratio_tracking(
    med: &Medium,
    h: &HeterogeneousDesc,
    majorant: f32,
    ray: &Ray,
    t: f32,
    sampler: &mut Sampler,
) -> Vec3 {
    let Some((t0, t1)) = med.range(ray) else { return Vec3::ONE };
    if majorant <= 0.0 {
        return Vec3::ONE;
    }
    // Ray parameters to distances: the ray's direction need not be unit.
    let len = ray.dir.length();
    let (end, mut s) = (t1.min(t) * len, t0 * len);
    let mut tr = Vec3::ONE;
    loop {
        s += -(1.0 - sampler.next_1d()).ln() / majorant;
        if s >= end {
            return tr;
        }
        let (sigma_t, _) = Medium::coefficients(h, ray.at(s / len));
        tr *= (Vec3::ONE - sigma_t / majorant).max(Vec3::ZERO);
        if tr == Vec3::ZERO {
            return tr;
        }
    }
}

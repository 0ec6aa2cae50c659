//! What the physically based integrators share: the shading frame, emitted radiance, shadow rays and the
//! MIS weight.

use super::RayCounters;
use crate::geometry::{Vec3, offset_ray_origin};
use crate::light::{LightSample, coordinate_system};
use crate::render::material::SurfaceBsdf;
use crate::scene::{Interaction, RenderScene};

/// An orthonormal shading frame: `n` the shading normal, `s` and `t` tangents (`s` along `dp/du` when the
/// surface has one, as Mitsuba's `sh_frame`).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    s: Vec3,
    t: Vec3,
    n: Vec3,
}

impl Frame {
    /// The frame of an interaction.
    #[inline]
    pub fn of(si: &Interaction) -> Self {
        let n = si.ns;
        let s = si.dpdu - n * n.dot(si.dpdu);
        let len2 = s.length_squared();
        // `s` is kept unless it is degenerate, under 10⁻⁶ of dp/du's length (a tangent along the normal, or no
        // dp/du at all). Compared as `len2 · 10¹²` against a floor of 10⁻³⁰, not `len2` against `10⁻¹² · 10⁻³⁰`:
        // that product is subnormal, and x86 cores take a microcode assist of about a hundred cycles for each
        // operation on one, here on every hit of a surface without texture coordinates.
        if len2 * 1e12 > si.dpdu.length_squared().max(1e-30) && len2 > 0.0 {
            let s = s / len2.sqrt();
            return Frame { s, t: n.cross(s), n };
        }
        let (s, t) = coordinate_system(n);
        Frame { s, t, n }
    }

    /// The frame of unit normal `n` and unit tangent `s` perpendicular to it.
    #[inline]
    pub fn from_normal_and_tangent(n: Vec3, s: Vec3) -> Self {
        Frame { s, t: n.cross(s), n }
    }

    /// The normal.
    #[inline]
    pub fn normal(&self) -> Vec3 {
        self.n
    }

    /// World to local.
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    /// Local to world.
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// The power heuristic with β = 2 (Veach 1997), zero where it is not finite.
#[inline]
pub fn mis_weight(a: f32, b: f32) -> f32 {
    let (a, b) = (a * a, b * b);
    let w = a / (a + b);
    if w.is_finite() { w } else { 0.0 }
}

/// Radiance an area light emits towards `wo` (unit, pointing away from the surface): one-sided, on the side
/// of the shading normal (Mitsuba's `area`).
#[inline]
pub fn emitted(scene: &RenderScene, si: &Interaction, wo: Vec3) -> Vec3 {
    let m = &scene.materials[si.material as usize];
    match m.emission {
        Some(l) if si.ns.dot(wo) > 0.0 => match m.emission_texture.and_then(|t| scene.textures.get(t as usize)) {
            Some(t) => l * t.eval_rgb(si.tex_point()),
            None => l,
        },
        _ => Vec3::ZERO,
    }
}

/// Whether nothing blocks the light sample `ls` from shading point `si` (a shadow ray, early exit).
#[inline]
pub fn unoccluded(scene: &RenderScene, si: &Interaction, ls: &LightSample, c: &mut RayCounters) -> bool {
    c.shadow += 1;
    let origin = si.spawn_origin(ls.wi);
    match shadow_target(ls) {
        // Infinitely far: any hit along the direction occludes.
        None => {
            !scene.accel.any_hit(&scene.geometry, &si.ray_from(origin, ls.wi), 0.0, f32::INFINITY, &mut c.traversal)
        }
        // An unnormalised ray reaching the target at t = 1.
        Some(target) => {
            !scene.accel.any_hit(&scene.geometry, &si.ray_from(origin, target - origin), 0.0, 1.0, &mut c.traversal)
        }
    }
}

/// Where a shadow ray towards the light sample `ls` ends: its point moved off the light's surface towards the
/// shading point, so that the light's own primitive does not count; `None` for a light infinitely far away.
#[inline]
pub fn shadow_target(ls: &LightSample) -> Option<Vec3> {
    let q = ls.point?;
    if ls.normal == Vec3::ZERO {
        return Some(q);
    }
    let n = if ls.normal.dot(-ls.wi) >= 0.0 { ls.normal } else { -ls.normal };
    let err = 8.0 * f32::EPSILON * q.abs().max_element();
    Some(offset_ray_origin(q + n * err, n))
}

/// Next-event estimation at `si` for one light sample drawn from `u`: the light's contribution through the
/// BSDF (its value times the cosine) and the MIS weight against BSDF sampling, `mis(ls.pdf · fl, bsdf_pdf ·
/// fb)`, or without MIS for delta lights.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn sample_light(
    scene: &RenderScene,
    si: &Interaction,
    frame: &Frame,
    bsdf: &SurfaceBsdf,
    wi: Vec3,
    u: glam::Vec2,
    (frac_light, frac_bsdf): (f32, f32),
    c: &mut RayCounters,
) -> Vec3 {
    let Some(ls) = scene.lights.sample(si.p, u, &scene.textures) else { return Vec3::ZERO };
    if ls.pdf.is_nan() || ls.pdf <= 0.0 || ls.weight == Vec3::ZERO {
        return Vec3::ZERO;
    }
    let wo = frame.to_local(ls.wi);
    let (f, pdf) = bsdf.eval_pdf(wi, wo);
    if f == Vec3::ZERO || !unoccluded(scene, si, &ls, c) {
        return Vec3::ZERO;
    }
    let mis = if ls.delta { 1.0 } else { mis_weight(ls.pdf * frac_light, pdf * frac_bsdf) };
    f * ls.weight * mis
}

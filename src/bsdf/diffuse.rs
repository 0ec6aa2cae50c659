//! `diffuse`: the ideal Lambertian reflector (Mitsuba 3's `diffuse` plugin).
//!
//! | parameter | type | default | meaning |
//! |---|---|---|---|
//! | `reflectance` | spectrum or texture | 0.5 | albedo ρ |
//!
//! `f = ρ / π` on the front side, sampled by the cosine-weighted hemisphere.

use super::{BsdfSample, Lobes, square_to_cosine_hemisphere, square_to_cosine_hemisphere_pdf};
use crate::geometry::Vec3;
use glam::Vec2;
use std::f32::consts::FRAC_1_PI;

/// Lambertian reflection of albedo `reflectance`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diffuse {
    /// Albedo ρ per channel.
    pub reflectance: Vec3,
}

impl Diffuse {
    /// Its one lobe.
    pub fn lobes(&self) -> Lobes {
        Lobes::DIFFUSE_REFLECTION
    }

    /// `ρ/π · cos θo` when both directions are above the surface.
    #[inline]
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if wi.z > 0.0 && wo.z > 0.0 { self.reflectance * (FRAC_1_PI * wo.z) } else { Vec3::ZERO }
    }

    /// Cosine-weighted density.
    #[inline]
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        if wi.z > 0.0 { square_to_cosine_hemisphere_pdf(wo) } else { 0.0 }
    }

    /// Both at once.
    #[inline]
    pub fn eval_pdf(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        (self.eval(wi, wo), self.pdf(wi, wo))
    }

    /// A cosine-weighted direction; the weight is the albedo.
    #[inline]
    pub fn sample(&self, wi: Vec3, _u1: f32, u2: Vec2) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let wo = square_to_cosine_hemisphere(u2);
        let pdf = square_to_cosine_hemisphere_pdf(wo);
        (pdf > 0.0).then_some(BsdfSample {
            wo,
            pdf,
            eta: 1.0,
            lobe: Lobes::DIFFUSE_REFLECTION,
            weight: self.reflectance,
        })
    }
}

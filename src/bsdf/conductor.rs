//! `conductor`: a smooth metal, the ideal mirror with the conductor Fresnel reflectance (Mitsuba 3's
//! `conductor` plugin).
//!
//! | parameter | type | default | meaning |
//! |---|---|---|---|
//! | `material` | string | `"none"` | a named metal ([`super::conductor_ior`]); `"none"` is a perfect mirror (`eta = 0, k = 1`, so `F = 1`) |
//! | `eta`, `k` | spectrum or texture | 0, 1 | real and imaginary parts of the relative index (instead of `material`) |
//! | `specular_reflectance` | spectrum or texture | 1 | factor on the reflectance (not physical; for artistic control) |
//!
//! One-sided: it reflects light arriving from the front (`wi.z > 0`) into `(-wi.x, -wi.y, wi.z)` with weight
//! `specular_reflectance · F(cos θi)`, `F` the unpolarised reflectance of the complex index `eta + i·k`
//! (Möller, *Optics*, 1988). It has no density: `eval` and `pdf` are zero.

use super::fresnel::{fresnel_conductor, reflect};
use super::{BsdfSample, Lobes};
use crate::geometry::Vec3;
use glam::Vec2;

/// A smooth conductor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conductor {
    /// Real part of the relative complex index of refraction, per channel.
    pub eta: Vec3,
    /// Imaginary part (absorption), per channel.
    pub k: Vec3,
    /// Factor on the Fresnel reflectance.
    pub specular_reflectance: Vec3,
}

impl Default for Conductor {
    /// Mitsuba's defaults: `material = "none"` (a perfect mirror), `specular_reflectance = 1`.
    fn default() -> Self {
        Conductor { eta: Vec3::ZERO, k: Vec3::ONE, specular_reflectance: Vec3::ONE }
    }
}

impl Conductor {
    /// Its one lobe.
    pub fn lobes(&self) -> Lobes {
        Lobes::DELTA_REFLECTION
    }

    /// Zero: a mirror has no density.
    #[inline]
    pub fn eval(&self, _wi: Vec3, _wo: Vec3) -> Vec3 {
        Vec3::ZERO
    }

    /// Zero: a mirror has no density.
    #[inline]
    pub fn pdf(&self, _wi: Vec3, _wo: Vec3) -> f32 {
        0.0
    }

    /// Both at once (zero).
    #[inline]
    pub fn eval_pdf(&self, _wi: Vec3, _wo: Vec3) -> (Vec3, f32) {
        (Vec3::ZERO, 0.0)
    }

    /// The mirror direction, probability 1, weight `specular_reflectance · F`.
    #[inline]
    pub fn sample(&self, wi: Vec3, _u1: f32, _u2: Vec2) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let f = fresnel_conductor(wi.z, self.eta, self.k);
        Some(BsdfSample {
            wo: reflect(wi),
            pdf: 1.0,
            eta: 1.0,
            lobe: Lobes::DELTA_REFLECTION,
            weight: self.specular_reflectance * f,
        })
    }
}

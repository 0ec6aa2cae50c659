//! `dielectric`: a smooth interface between two dielectrics such as glass and air (Mitsuba 3's `dielectric`
//! plugin).
//!
//! | parameter | type | default | meaning |
//! |---|---|---|---|
//! | `int_ior` | float or name | `"bk7"` (1.5046) | index of refraction inside (below the surface) |
//! | `ext_ior` | float or name | `"air"` (1.000277) | index of refraction outside |
//! | `specular_reflectance` | spectrum or texture | 1 | factor on reflection (not physical) |
//! | `specular_transmittance` | spectrum or texture | 1 | factor on transmission (not physical) |
//!
//! The struct holds `eta = int_ior / ext_ior` ([`super::dielectric_ior`] maps the names). Both sides scatter:
//! `wi.z < 0` means light arrives from inside, where the relative index is `1/eta`. The reflected and the
//! refracted direction are chosen with the exact unpolarised Fresnel reflectance `F` as probability (so the
//! weight is the reflectance or transmittance factor alone); total internal reflection has `F = 1`.
//! Radiance carried across the interface is scaled by `1/eta_it²` (the squeezing of solid angle,
//! Veach 1997, 5.2), as Mitsuba does in radiance transport; importance transport is not provided.

use super::fresnel::{DEFAULT_GLASS_ETA, fresnel_dielectric, reflect, refract};
use super::{BsdfSample, Lobes};
use crate::geometry::Vec3;
use glam::Vec2;

/// A smooth dielectric interface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dielectric {
    /// Relative index of refraction `int_ior / ext_ior` (positive).
    pub eta: f32,
    /// Factor on the reflected light.
    pub specular_reflectance: Vec3,
    /// Factor on the transmitted light.
    pub specular_transmittance: Vec3,
}

impl Default for Dielectric {
    /// Mitsuba's defaults: BK7 glass in air, no tint.
    fn default() -> Self {
        Dielectric { eta: DEFAULT_GLASS_ETA, specular_reflectance: Vec3::ONE, specular_transmittance: Vec3::ONE }
    }
}

impl Dielectric {
    /// Delta reflection and delta transmission.
    pub fn lobes(&self) -> Lobes {
        Lobes::DELTA_REFLECTION | Lobes::DELTA_TRANSMISSION
    }

    /// Zero: no density.
    #[inline]
    pub fn eval(&self, _wi: Vec3, _wo: Vec3) -> Vec3 {
        Vec3::ZERO
    }

    /// Zero: no density.
    #[inline]
    pub fn pdf(&self, _wi: Vec3, _wo: Vec3) -> f32 {
        0.0
    }

    /// Both at once (zero).
    #[inline]
    pub fn eval_pdf(&self, _wi: Vec3, _wo: Vec3) -> (Vec3, f32) {
        (Vec3::ZERO, 0.0)
    }

    /// Reflection with probability `F`, else refraction; `pdf` is that probability.
    #[inline]
    pub fn sample(&self, wi: Vec3, u1: f32, _u2: Vec2) -> Option<BsdfSample> {
        let fr = fresnel_dielectric(wi.z, self.eta);
        // `r > 0` keeps a zero-probability reflection (index-matched, u1 = 0) from being drawn.
        if u1 <= fr.r && fr.r > 0.0 {
            Some(BsdfSample {
                wo: reflect(wi),
                pdf: fr.r,
                eta: 1.0,
                lobe: Lobes::DELTA_REFLECTION,
                weight: self.specular_reflectance,
            })
        } else {
            let t = 1.0 - fr.r;
            if t <= 0.0 {
                return None;
            }
            Some(BsdfSample {
                wo: refract(wi, fr.cos_theta_t, fr.eta_ti),
                pdf: t,
                eta: fr.eta_it,
                lobe: Lobes::DELTA_TRANSMISSION,
                weight: self.specular_transmittance * (fr.eta_ti * fr.eta_ti),
            })
        }
    }
}

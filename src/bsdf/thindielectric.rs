//! `thindielectric`: a thin dielectric slab such as a window pane, both interfaces at one surface (Mitsuba
//! 3's `thindielectric` plugin).
//!
//! | parameter | type | default | meaning |
//! |---|---|---|---|
//! | `int_ior` | float or name | `"bk7"` (1.5046) | index of refraction of the slab |
//! | `ext_ior` | float or name | `"air"` (1.000277) | index of refraction around it |
//! | `specular_reflectance` | spectrum or texture | 1 | factor on reflection (not physical) |
//! | `specular_transmittance` | spectrum or texture | 1 | factor on transmission (not physical) |
//!
//! The struct holds `eta = int_ior / ext_ior`. Light is reflected or passes straight through (`wo = -wi`, a
//! `Null` lobe: the refractions at the two faces cancel). Summing the internal bounces of a slab whose
//! interface reflects `R = F(|cos θi|)` gives `R' = R + T²R / (1 − R²) = 2R / (1 + R)` and `T' = 1 − R'`;
//! the lobe is chosen with these probabilities. Both sides behave alike.

use super::fresnel::{DEFAULT_GLASS_ETA, fresnel_dielectric, reflect};
use super::{BsdfSample, Lobes};
use crate::geometry::Vec3;
use glam::Vec2;

/// A thin dielectric slab.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThinDielectric {
    /// Relative index of refraction `int_ior / ext_ior` (positive).
    pub eta: f32,
    /// Factor on the reflected light.
    pub specular_reflectance: Vec3,
    /// Factor on the transmitted light.
    pub specular_transmittance: Vec3,
}

impl Default for ThinDielectric {
    /// Mitsuba's defaults: BK7 glass in air, no tint.
    fn default() -> Self {
        ThinDielectric { eta: DEFAULT_GLASS_ETA, specular_reflectance: Vec3::ONE, specular_transmittance: Vec3::ONE }
    }
}

impl ThinDielectric {
    /// Delta reflection and straight-through transmission.
    pub fn lobes(&self) -> Lobes {
        Lobes::DELTA_REFLECTION | Lobes::NULL
    }

    /// The slab's total reflectance `R' = 2R / (1 + R)` for the incidence cosine of `wi`.
    #[inline]
    pub fn reflectance(&self, wi: Vec3) -> f32 {
        let r = fresnel_dielectric(wi.z.abs(), self.eta).r;
        r * 2.0 / (1.0 + r)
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

    /// What passes straight through, `(1 − R') · specular_transmittance` (Mitsuba's
    /// `eval_null_transmission`).
    #[inline]
    pub fn eval_null_transmission(&self, wi: Vec3) -> Vec3 {
        self.specular_transmittance * (1.0 - self.reflectance(wi))
    }

    /// Reflection with probability `R'`, else straight through.
    #[inline]
    pub fn sample(&self, wi: Vec3, u1: f32, _u2: Vec2) -> Option<BsdfSample> {
        let r = self.reflectance(wi);
        if u1 <= r && r > 0.0 {
            Some(BsdfSample {
                wo: reflect(wi),
                pdf: r,
                eta: 1.0,
                lobe: Lobes::DELTA_REFLECTION,
                weight: self.specular_reflectance,
            })
        } else {
            let t = 1.0 - r;
            (t > 0.0).then_some(BsdfSample {
                wo: -wi,
                pdf: t,
                eta: 1.0,
                lobe: Lobes::NULL,
                weight: self.specular_transmittance,
            })
        }
    }
}

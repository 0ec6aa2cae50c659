//! `roughconductor`: a rough metal, the Torrance–Sparrow microfacet model with the conductor Fresnel
//! reflectance (Mitsuba 3's `roughconductor` plugin).
//!
//! | parameter | type | default | meaning |
//! |---|---|---|---|
//! | `material` | string | `"none"` | a named metal ([`super::conductor_ior`]); `"none"` is a perfect reflector (`eta = 0, k = 1`) |
//! | `eta`, `k` | spectrum or texture | 0, 1 | real and imaginary parts of the relative index (instead of `material`) |
//! | `distribution` | string | `"beckmann"` | `"beckmann"` or `"ggx"` |
//! | `alpha` | float or texture | 0.1 | isotropic roughness (the slopes' RMS for Beckmann); clamped to `>= 1e-4` |
//! | `alpha_u`, `alpha_v` | float or texture | — | anisotropic roughness along the local `x` and `y` axes (instead of `alpha`) |
//! | `sample_visible` | bool | true | sample visible normals (Heitz and d'Eon 2014) rather than `D(m) cos θm` |
//! | `specular_reflectance` | spectrum or texture | 1 | factor on the reflectance |
//!
//! `f(wi, wo) = F(wi·h) D(h) G(wi, wo, h) / (4 cos θi cos θo)` with `h` the half vector (Walter et al. 2007),
//! one-sided (zero unless both directions are above the surface), Smith's separable `G`. Sampling draws a
//! microfacet normal and mirrors `wi` about it; the half-vector Jacobian is `1 / (4 wo·h)`.

use super::fresnel::{fresnel_conductor, reflect_about};
use super::microfacet::{Microfacet, MicrofacetType};
use super::{BsdfSample, Lobes};
use crate::geometry::Vec3;
use glam::Vec2;

/// A rough conductor at one surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughConductor {
    /// The microfacet distribution.
    pub distribution: MicrofacetType,
    /// Roughness along the local `x` axis (`alpha` for an isotropic surface).
    pub alpha_u: f32,
    /// Roughness along the local `y` axis (`alpha` for an isotropic surface).
    pub alpha_v: f32,
    /// Sample visible normals.
    pub sample_visible: bool,
    /// Real part of the relative complex index of refraction, per channel.
    pub eta: Vec3,
    /// Imaginary part (absorption), per channel.
    pub k: Vec3,
    /// Factor on the reflectance.
    pub specular_reflectance: Vec3,
}

impl Default for RoughConductor {
    /// Mitsuba's defaults: Beckmann, `alpha = 0.1`, visible normals, `material = "none"`.
    fn default() -> Self {
        RoughConductor {
            distribution: MicrofacetType::Beckmann,
            alpha_u: 0.1,
            alpha_v: 0.1,
            sample_visible: true,
            eta: Vec3::ZERO,
            k: Vec3::ONE,
            specular_reflectance: Vec3::ONE,
        }
    }
}

impl RoughConductor {
    /// Its one lobe.
    pub fn lobes(&self) -> Lobes {
        Lobes::GLOSSY_REFLECTION
    }

    #[inline]
    fn microfacet(&self) -> Microfacet {
        Microfacet::new(self.distribution, self.alpha_u, self.alpha_v, self.sample_visible)
    }

    /// BSDF times `cos θo`: `F D G / (4 cos θi)`.
    #[inline]
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        self.eval_pdf(wi, wo).0
    }

    /// Density of [`RoughConductor::sample`]: the normal's density times `1 / (4 wo·h)`.
    #[inline]
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        self.eval_pdf(wi, wo).1
    }

    /// Both at once.
    pub fn eval_pdf(&self, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let h = (wi + wo).normalize_or_zero();
        let (wi_h, wo_h) = (wi.dot(h), wo.dot(h));
        // The micro- and macro-surface must agree on the side (smith_g1 enforces it for the value).
        if wi_h <= 0.0 || wo_h <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let distr = self.microfacet();
        let d = distr.d(h);
        if d == 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let g1_wi = distr.smith_g1(wi, h);
        let g = g1_wi * distr.smith_g1(wo, h);
        let value = fresnel_conductor(wi_h, self.eta, self.k) * self.specular_reflectance * (d * g / (4.0 * wi.z));
        let pdf = if self.sample_visible { d * g1_wi / (4.0 * wi.z) } else { distr.pdf(wi, h) / (4.0 * wo_h) };
        (value, pdf)
    }

    /// A microfacet normal from the distribution (or its visible part), `wi` mirrored about it.
    pub fn sample(&self, wi: Vec3, _u1: f32, u2: Vec2) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let distr = self.microfacet();
        let (m, pdf_m) = distr.sample(wi, u2);
        let wo = reflect_about(wi, m);
        let (wi_m, wo_m) = (wi.dot(m), wo.dot(m));
        if pdf_m <= 0.0 || wo.z <= 0.0 || wo_m <= 0.0 {
            return None;
        }
        let g = if self.sample_visible { distr.smith_g1(wo, m) } else { distr.g(wi, wo, m) * wi_m / (wi.z * m.z) };
        let pdf = pdf_m / (4.0 * wo_m);
        if g <= 0.0 || !pdf.is_finite() {
            return None;
        }
        let weight = fresnel_conductor(wi_m, self.eta, self.k) * self.specular_reflectance * g;
        Some(BsdfSample { wo, pdf, eta: 1.0, lobe: Lobes::GLOSSY_REFLECTION, weight })
    }
}
